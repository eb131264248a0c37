//! The CAN bus between the host's dongle and the simulated ODrives, with
//! the bus's own timing: a frame occupies the wire for its bits at the
//! bitrate ([`balbot_odrive::bus_timing`]); frames wait while the bus is busy; when
//! it frees, the waiting frame with the lowest identifier wins arbitration
//! (as on a real bus, where a dominant bit overrides); a frame is delivered
//! to the other side when its last bit has passed. Pure: time is an argument.

use balbot_odrive::bus_timing::frame_time_ns;
use balbot_odrive::frame::CanFrame;

/// Which end put a frame on the bus.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Side {
    /// The host's dongle (the adapter).
    Host,
    /// The drives.
    Drives,
}

/// Frames the bus can hold waiting (a dongle's and two ODrives' queues).
pub const QUEUE: usize = 64;

#[derive(Debug, Clone, Copy)]
struct Waiting {
    frame: CanFrame,
    from: Side,
    since_ns: u64,
}

/// The bus and what waits for it.
#[derive(Debug, Clone)]
pub struct SimBus {
    bitrate_bps: u32,
    waiting: [Option<Waiting>; QUEUE],
    /// The frame on the wire and when its last bit passes.
    on_wire: Option<(Waiting, u64)>,
    /// When the bus is free again [ns].
    free_at_ns: u64,
    /// What the bus has carried so far.
    pub counts: BusCounts,
}

/// What a bus carried: sums since it started, and the longest waits.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct BusCounts {
    /// Frames dropped because every queue slot was taken.
    pub dropped: u64,
    /// Time the bus carried frames [ns] (for its load).
    pub busy_ns: u64,
    /// Frames carried.
    pub carried: u64,
    /// The longest a frame waited for the bus, queued to its first bit [ns].
    pub max_wait_ns: u64,
    /// Queued to delivered, the host's frames ([0]) and the drives' ([1]).
    pub delivery: [Delivery; 2],
}

impl BusCounts {
    /// What was carried after `earlier` (the longest waits are kept: the
    /// bus is quiet before the host starts).
    pub fn since(&self, earlier: &BusCounts) -> BusCounts {
        let d = |now: Delivery, then: Delivery| Delivery {
            frames: now.frames - then.frames,
            total_ns: now.total_ns - then.total_ns,
            max_ns: now.max_ns,
        };
        BusCounts {
            dropped: self.dropped - earlier.dropped,
            busy_ns: self.busy_ns - earlier.busy_ns,
            carried: self.carried - earlier.carried,
            max_wait_ns: self.max_wait_ns,
            delivery: [d(self.delivery[0], earlier.delivery[0]), d(self.delivery[1], earlier.delivery[1])],
        }
    }
}

/// How long one side's frames took, queued to delivered.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct Delivery {
    pub frames: u64,
    pub total_ns: u64,
    pub max_ns: u64,
}

impl Delivery {
    fn record(&mut self, ns: u64) {
        self.frames += 1;
        self.total_ns += ns;
        self.max_ns = self.max_ns.max(ns);
    }

    /// The mean [ns] (0 with no frames).
    pub fn mean_ns(&self) -> u64 {
        self.total_ns / self.frames.max(1)
    }
}

impl SimBus {
    pub fn new(bitrate_bps: u32) -> Self {
        Self { bitrate_bps, waiting: [None; QUEUE], on_wire: None, free_at_ns: 0, counts: BusCounts::default() }
    }

    /// `from` queues `frame` at `now_ns`; false when every slot is taken
    /// (the frame is dropped: a dongle answers that with an error).
    pub fn submit(&mut self, frame: CanFrame, from: Side, now_ns: u64) -> bool {
        match self.waiting.iter_mut().find(|w| w.is_none()) {
            Some(slot) => {
                *slot = Some(Waiting { frame, from, since_ns: now_ns });
                true
            }
            None => {
                self.counts.dropped += 1;
                false
            }
        }
    }

    /// Run the bus to `now_ns`: every frame whose last bit passed by then
    /// goes to `deliver(from, frame, at_ns)` in bus order.
    pub fn advance(&mut self, now_ns: u64, mut deliver: impl FnMut(Side, CanFrame, u64)) {
        loop {
            if let Some((w, done_ns)) = self.on_wire {
                if done_ns > now_ns {
                    return;
                }
                self.on_wire = None;
                self.counts.delivery[usize::from(w.from == Side::Drives)].record(done_ns - w.since_ns);
                deliver(w.from, w.frame, done_ns);
            }
            // Arbitration among the frames queued by the time the bus frees.
            let start_ns = self.free_at_ns;
            let winner = self
                .waiting
                .iter()
                .enumerate()
                .filter_map(|(i, w)| w.map(|w| (i, w)))
                .filter(|(_, w)| w.since_ns <= now_ns)
                .min_by_key(|(_, w)| (w.since_ns.max(start_ns), w.frame.id));
            let Some((i, w)) = winner else { return };
            self.waiting[i] = None;
            let start = w.since_ns.max(start_ns);
            let took = frame_time_ns(&w.frame, self.bitrate_bps);
            self.counts.busy_ns += took;
            self.counts.carried += 1;
            self.counts.max_wait_ns = self.counts.max_wait_ns.max(start - w.since_ns);
            self.free_at_ns = start + took;
            self.on_wire = Some((w, self.free_at_ns));
        }
    }

    /// When the frame on the wire (if any) arrives: the next time `advance` has work.
    pub fn next_event_ns(&self) -> Option<u64> {
        self.on_wire.map(|(_, done)| done)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use balbot_odrive::bus_timing::frame_bits;
    use balbot_odrive::cansimple;

    #[test]
    fn frames_take_their_time_and_wait_for_a_busy_bus() {
        let mut bus = SimBus::new(1_000_000);
        let frames: Vec<CanFrame> = (0..8).map(|n| cansimple::encoder_estimates(n, n as f32, 0.0)).collect();
        for f in &frames {
            bus.submit(*f, Side::Drives, 0);
        }
        let mut got = Vec::new();
        bus.advance(10_000_000, |_, f, at| got.push((f, at)));
        assert_eq!(got.len(), 8);
        let total_us: u64 = frames.iter().map(|f| u64::from(frame_bits(f))).sum();
        assert_eq!(got.last().unwrap().1, total_us * 1000, "back to back: the sum of their times");
        assert!((800..=1100).contains(&total_us), "eight 8-byte frames fill most of a 1 ms tick: {total_us} µs");
        assert!(got.windows(2).all(|w| w[0].0.id < w[1].0.id), "the lowest identifier wins each arbitration");
        assert_eq!((bus.counts.carried, bus.counts.busy_ns), (8, total_us * 1000));
        let last = u64::from(frame_bits(frames.last().unwrap()));
        assert_eq!(bus.counts.max_wait_ns, (total_us - last) * 1000, "the last waited for the seven before it");
    }

    #[test]
    fn nothing_arrives_before_its_last_bit_and_a_full_queue_drops() {
        let mut bus = SimBus::new(500_000);
        let t = cansimple::set_input_torque(1, 0.1);
        bus.submit(t, Side::Host, 1_000);
        let mut got = Vec::new();
        let done = 1_000 + u64::from(frame_bits(&t)) * 2_000;
        bus.advance(done - 1, |s, f, at| got.push((s, f, at)));
        assert!(got.is_empty() && bus.next_event_ns() == Some(done));
        bus.advance(done, |s, f, at| got.push((s, f, at)));
        assert_eq!(got, vec![(Side::Host, t, done)]);
        assert_eq!(bus.counts.delivery[0], Delivery { frames: 1, total_ns: done - 1_000, max_ns: done - 1_000 });
        let accepted = (0..QUEUE + 3).filter(|_| bus.submit(t, Side::Host, done)).count();
        assert_eq!((accepted, bus.counts.dropped), (QUEUE, 3));
    }
}
