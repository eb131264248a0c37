//! Waiting for the peer's wake-up event, with a deadline that holds.
//!
//! iceoryx2 0.10's `Listener::timed_wait` turns its timeout into
//! SO_RCVTIMEO on the listener's Unix datagram socket, which the kernel keeps
//! in whole jiffies: a 1 µs–2 ms wait with no notification returns after
//! ~8 ms at HZ 250, and a timeout below 1 µs (a zero `timeval`) blocks
//! forever. A drive's clock cannot wait on that. `ppoll(2)` on the
//! listener's file descriptor ends at a nanosecond deadline (an hrtimer, with
//! the thread's timer slack, 1 ns after the real-time set-up) — but every
//! such wait programs the timer hardware, and on a virtual machine that is a
//! trap to the hypervisor twice per wait (arm, then cancel when the peer
//! answers first): on this project's VMs it tripled a 10 kHz round trip.
//!
//! So a far deadline is waited for in two parts: the blocking, jiffy-timed
//! wait while the deadline is more than two of its granularities away (no
//! timer hardware touched; the peer's notification ends it at once), then
//! `ppoll` for the rest. The granularity is measured once ([`EventWait::calibrated`]).
//! Deadlines within a few jiffies — every answer deadline at a kHz rate — are
//! waited for with `ppoll` alone.

use crate::clock::{monotonic_ns, sleep_until_ns};
use iceoryx2::port::listener::Listener;
use iceoryx2::prelude::*;

/// How a wait ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Wake {
    /// A notification arrived (and was consumed): look for the sample.
    Notified,
    /// The deadline passed first.
    Deadline,
    /// Returned before the deadline without a notification (a signal, the
    /// end of the coarse part): check, then wait again.
    Early,
}

/// Calibration waits: the longest of these is the granularity.
const CALIBRATION_WAITS: usize = 3;

/// How a process waits on one listener.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct EventWait {
    /// How late iceoryx2's timed wait may return [ns]; 0: never use it.
    coarse_granularity_ns: u64,
}

impl EventWait {
    /// Every wait through `ppoll`: exact, one timer programming per wait.
    pub const PRECISE: Self = Self { coarse_granularity_ns: 0 };

    /// Measure how late a 1 µs receive timeout on a Unix datagram socket
    /// returns on this kernel — the kernel path under iceoryx2's
    /// `timed_wait` — on a private socket pair no peer can notify, and wait
    /// coarsely where that lateness cannot reach the deadline. Takes a few
    /// jiffies, once, at set-up; where it cannot be measured, every wait is
    /// precise.
    pub fn calibrated() -> Self {
        let measure = || -> std::io::Result<u64> {
            let (_keep, socket) = std::os::unix::net::UnixDatagram::pair()?;
            socket.set_read_timeout(Some(core::time::Duration::from_micros(1)))?;
            let mut worst = 0;
            for _ in 0..CALIBRATION_WAITS {
                let start = monotonic_ns();
                let _ = socket.recv(&mut [0u8; 1]);
                worst = worst.max(monotonic_ns() - start);
            }
            Ok(worst)
        };
        Self { coarse_granularity_ns: measure().unwrap_or(0) }
    }

    /// The measured lateness of the coarse wait [ns] (0: not used).
    pub fn granularity_ns(&self) -> u64 {
        self.coarse_granularity_ns
    }

    /// Wait on `listener` until a notification arrives or CLOCK_MONOTONIC
    /// reaches `deadline_ns`; returns at once for a past deadline. An
    /// unanswered wait ends within the OS timer's own lateness of the deadline.
    #[inline]
    pub fn until(&self, listener: &Listener<ipc::Service>, deadline_ns: u64) -> Wake {
        let now = monotonic_ns();
        if now >= deadline_ns {
            return Wake::Deadline;
        }
        let remaining = deadline_ns - now;
        let g = self.coarse_granularity_ns;
        if g > 0 && remaining > 2 * g {
            // Returns by `remaining − g/2` at the latest: the fine part follows.
            let coarse = core::time::Duration::from_nanos(remaining - g - g / 2);
            return match listener.timed_wait(|_| {}, coarse) {
                Ok(n) if n > 0 => Wake::Notified,
                _ => Wake::Early,
            };
        }
        precise_wait(listener, remaining)
    }
}

/// `ppoll` on the listener's descriptor for `remaining_ns`, then iceoryx2's
/// non-blocking drain (`try_wait`: a `recvfrom` or two) if it became readable.
fn precise_wait(listener: &Listener<ipc::Service>, remaining_ns: u64) -> Wake {
    let timeout = libc::timespec {
        tv_sec: (remaining_ns / 1_000_000_000) as libc::time_t,
        tv_nsec: (remaining_ns % 1_000_000_000) as libc::c_long,
    };
    // SAFETY: the descriptor belongs to `listener`, which outlives this call;
    // reading its number does not transfer or close it.
    let fd = unsafe { listener.file_descriptor().native_handle() };
    let mut poll = libc::pollfd { fd, events: libc::POLLIN, revents: 0 };
    // SAFETY: one valid pollfd, a valid timespec, no signal mask.
    let rc = unsafe { libc::ppoll(&mut poll, 1, &timeout, core::ptr::null()) };
    match rc {
        0 => Wake::Deadline,
        n if n > 0 => {
            // Drain the socket, or it stays readable and the next wait spins.
            let _ = listener.try_wait(|_| {});
            Wake::Notified
        }
        _ => Wake::Early,
    }
}

/// Notified wakes in a row that found no sample before a wait stops
/// trusting its listener (the peer's one notification per sample, plus one
/// left pending when the sample was taken before the wait, stay well below).
pub const SPURIOUS_WAKE_BUDGET: u32 = 4;

/// A flooded wait that missed the sample's expected time sleeps slices of
/// a period over this: a late sample is taken at most period/16 late (62 µs
/// at 1 kHz).
pub const FLOOD_SLICES_PER_PERIOD: u64 = 16;
/// Samples a flooded wait keeps sleeping before it listens again to see
/// whether the flood is over (a probe costs [`SPURIOUS_WAKE_BUDGET`] wakes).
pub const FLOOD_HOLD_SAMPLES: u32 = 64;

/// A wait a notification flood cannot turn into a spin. Any process of the
/// same user may take a free notifier slot (or write to the listener's
/// socket) and notify without pause; each notification would end the wait
/// at once, and the loop would spin at the flood's rate. While
/// notifications keep bringing samples the guard waits on the listener as
/// [`EventWait::until`] does. After [`SPURIOUS_WAKE_BUDGET`] wakes in a row
/// brought none it stops listening for the next [`FLOOD_HOLD_SAMPLES`]
/// samples: it sleeps to the time the caller expects the next sample
/// (one wake per sample, since every wake costs a context switch), then in
/// slices to the deadline. The deadline stays the caller's clock's, and a
/// wait costs at most 1 + deadline/slice wakes, whatever the flood's rate.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct FloodGuard {
    spurious: u32,
    /// Samples left to sleep through before listening again.
    hold: u32,
    flooded_waits: u64,
}

impl FloodGuard {
    /// Wait until a notification, `deadline_ns`, or — flooded — until
    /// `expected_ns` (when the caller expects the sample) or, past that, the
    /// end of a slice of `slice_ns`: then [`Wake::Early`], look for the sample.
    #[inline]
    pub fn until(
        &mut self,
        wait: &EventWait,
        listener: &Listener<ipc::Service>,
        deadline_ns: u64,
        expected_ns: u64,
        slice_ns: u64,
    ) -> Wake {
        if self.hold == 0 {
            let wake = wait.until(listener, deadline_ns);
            if wake == Wake::Notified {
                self.spurious += 1;
                if self.spurious >= SPURIOUS_WAKE_BUDGET {
                    self.hold = FLOOD_HOLD_SAMPLES;
                }
            }
            return wake;
        }
        self.flooded_waits += 1;
        let now = monotonic_ns();
        if now >= deadline_ns {
            return Wake::Deadline;
        }
        let target = if now < expected_ns { expected_ns } else { now.saturating_add(slice_ns.max(1)) };
        let end = deadline_ns.min(target);
        sleep_until_ns(end);
        if end == deadline_ns {
            Wake::Deadline
        } else {
            Wake::Early
        }
    }

    /// A sample from the peer arrived: its notification was not spurious.
    #[inline]
    pub fn sample_arrived(&mut self) {
        self.spurious = 0;
        self.hold = self.hold.saturating_sub(1);
    }

    /// The guard is sleeping instead of listening.
    pub fn flooded(&self) -> bool {
        self.hold > 0
    }

    /// Waits spent sleeping instead of listening (0 unless flooded).
    pub fn flooded_waits(&self) -> u64 {
        self.flooded_waits
    }
}

/// Consume every notification already queued (before a loop starts, so a
/// stale one does not end its first wait).
pub fn drain_events(listener: &Listener<ipc::Service>) {
    let _ = listener.try_wait(|_| {});
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::services::{create_node, event_service, ServiceNames};

    fn until_not_early(wait: &EventWait, listener: &Listener<ipc::Service>, deadline: u64) -> Wake {
        loop {
            match wait.until(listener, deadline) {
                Wake::Early => continue,
                other => return other,
            }
        }
    }

    /// An unanswered wait ends at its deadline (not at the next jiffy, not
    /// never), for deadlines from the past to tens of milliseconds out, both
    /// precise and with the coarse part; a notification ends it at once.
    /// Lateness bounds are loose (a loaded host wakes late); the figures come
    /// from `balbot bench`.
    #[test]
    fn a_wait_ends_at_its_deadline_or_at_the_notification() {
        let names = ServiceNames::new(&format!("deadline-{}", std::process::id())).unwrap();
        let node = create_node("deadline", &names).unwrap();
        let event = event_service(&node, &names.state_ready).unwrap();
        let listener = event.listener_builder().create().unwrap();
        let notifier = event.notifier_builder().create().unwrap();
        let calibrated = EventWait::calibrated();
        assert!(calibrated.granularity_ns() > 0);
        println!("iceoryx2 timed-wait granularity here: {:.3} ms", calibrated.granularity_ns() as f64 / 1e6);
        for wait in [EventWait::PRECISE, calibrated] {
            for wait_ns in [0u64, 1, 500, 999, 1_000, 20_000, 2_000_000, 50_000_000] {
                let deadline = monotonic_ns() + wait_ns;
                assert_eq!(until_not_early(&wait, &listener, deadline), Wake::Deadline, "{wait_ns} ns");
                let now = monotonic_ns();
                assert!(now >= deadline, "{wait_ns} ns: woke before the deadline");
                assert!(now - deadline < 1_000_000_000, "{wait_ns} ns: woke {} ns late", now - deadline);
            }
            notifier.notify().unwrap();
            let start = monotonic_ns();
            assert_eq!(until_not_early(&wait, &listener, start + 10_000_000_000), Wake::Notified);
            assert!(monotonic_ns() - start < 5_000_000_000, "a notification ends the wait");
            // Drained: the next wait runs to its deadline again.
            assert_eq!(until_not_early(&wait, &listener, monotonic_ns() + 1_000_000), Wake::Deadline);
        }
    }

    /// A flood of notifications with no sample: after the budget the guard
    /// sleeps slices (a 20 ms wait flooded from another thread takes about
    /// 20 ms / slice wakes, not one per notification), still ends at its
    /// deadline, sleeps to an expected sample in one wake, and listens
    /// again after its hold.
    #[test]
    fn a_flood_costs_slices_not_a_wake_per_notification() {
        let names = ServiceNames::new(&format!("flood-{}", std::process::id())).unwrap();
        let node = create_node("flood", &names).unwrap();
        let event = event_service(&node, &names.state_ready).unwrap();
        let listener = event.listener_builder().create().unwrap();
        let stop = std::sync::Arc::new(std::sync::atomic::AtomicBool::new(false));
        let sent = std::sync::Arc::new(std::sync::atomic::AtomicU64::new(0));
        let flooder = {
            let (stop, sent, names) = (stop.clone(), sent.clone(), names.clone());
            std::thread::spawn(move || {
                let node = create_node("flooder", &names).unwrap();
                let notifier = event_service(&node, &names.state_ready).unwrap().notifier_builder().create().unwrap();
                while !stop.load(std::sync::atomic::Ordering::Relaxed) {
                    let _ = notifier.notify();
                    sent.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
                }
            })
        };
        let mut guard = FloodGuard::default();
        let (slice_ns, wait_ns) = (1_000_000, 20_000_000);
        let most = u64::from(SPURIOUS_WAKE_BUDGET) + wait_ns / slice_ns + 1;
        // 20 ms waits, each bounded in wakes whatever the load (a busy
        // machine only makes fewer), until the flooder has had the CPU to
        // flood one (at most 10 s).
        let started = monotonic_ns();
        let mut windows = 0u64;
        let sent_before = loop {
            let before = sent.load(std::sync::atomic::Ordering::Relaxed);
            let deadline = monotonic_ns() + wait_ns;
            let mut wakes = 0u64;
            while guard.until(&EventWait::PRECISE, &listener, deadline, 0, slice_ns) != Wake::Deadline {
                wakes += 1;
            }
            assert!(monotonic_ns() >= deadline, "ends at its deadline, not before");
            assert!(wakes <= most, "{wakes} wakes for a {wait_ns} ns wait, more than {most}");
            windows += 1;
            let in_window = sent.load(std::sync::atomic::Ordering::Relaxed) - before;
            if (in_window > most * 10 && guard.flooded_waits() > 0) || monotonic_ns() - started > 10_000_000_000 {
                break in_window;
            }
        };
        stop.store(true, std::sync::atomic::Ordering::Relaxed);
        flooder.join().unwrap();
        println!("{sent_before} notifications in the last of {windows} waits ({} flooded)", guard.flooded_waits());
        assert!(sent_before > most * 10, "the flood ran ({sent_before} notifications)");
        assert!(guard.flooded_waits() > 0);
        // Flooded, it sleeps to the expected time in one wake.
        let (expected, deadline) = (monotonic_ns() + 2_000_000, monotonic_ns() + 10_000_000);
        assert_eq!(guard.until(&EventWait::PRECISE, &listener, deadline, expected, slice_ns), Wake::Early);
        assert!(monotonic_ns() >= expected);
        // It listens again after FLOOD_HOLD_SAMPLES samples.
        for _ in 0..FLOOD_HOLD_SAMPLES {
            assert!(guard.flooded());
            guard.sample_arrived();
        }
        assert!(!guard.flooded());
        drain_events(&listener);
        let before = guard.flooded_waits();
        assert_eq!(
            guard.until(&EventWait::PRECISE, &listener, monotonic_ns() + 1_000_000, 0, slice_ns),
            Wake::Deadline
        );
        assert_eq!(guard.flooded_waits(), before, "listening again, not sleeping");
    }
}
