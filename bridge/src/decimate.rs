//! Telemetry at a rate a network and a dashboard want (50 Hz by default),
//! not the loop's: a state every `period_ns` of plant time, the answer to
//! each state sent, and at once any state whose flags or drive status
//! changed (a fall, safe mode, the run's end are never decimated away).

use balbot_wire::{state_flags, StateSample, TorqueCommand};

/// Flags whose change is sent at once.
const EVENTS: u32 = state_flags::SAFE_MODE | state_flags::FALLEN | state_flags::FINAL;

/// Which samples go out.
#[derive(Debug, Clone, Default)]
pub struct Decimator {
    period_ns: u64,
    /// Plant time of the next state due, and the last state sent.
    next_ns: u64,
    last: Option<StateSample>,
}

impl Decimator {
    /// One state every `1 / rate_hz` of plant time; 0 Hz: every state.
    pub fn new(rate_hz: u32) -> Self {
        let period_ns = if rate_hz == 0 { 0 } else { 1_000_000_000 / u64::from(rate_hz) };
        Self { period_ns, ..Default::default() }
    }

    /// Send state `s`?
    pub fn state(&mut self, s: &StateSample) -> bool {
        let due = match &self.last {
            None => true,
            // A plant started again (its clock went back) starts the rate again.
            Some(last) => {
                s.plant_time_ns >= self.next_ns
                    || s.plant_time_ns < last.plant_time_ns
                    || (s.flags ^ last.flags) & EVENTS != 0
                    || s.drive_status != last.drive_status
            }
        };
        if due {
            self.next_ns = s.plant_time_ns.saturating_add(self.period_ns);
            self.last = Some(*s);
        }
        due
    }

    /// Send answer `t`? Those of the states sent.
    pub fn torque(&self, t: &TorqueCommand) -> bool {
        self.last.is_some_and(|s| s.seq == t.seq)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn state(seq: u64, flags: u32) -> StateSample {
        StateSample { seq, plant_time_ns: seq * 1_000_000, flags, ..Default::default() }
    }

    #[test]
    fn one_kilohertz_goes_out_at_fifty_hertz_with_its_answers_and_every_event() {
        let mut d = Decimator::new(50);
        let mut sent = Vec::new();
        for seq in 0..1000 {
            let flags =
                if seq == 333 { state_flags::FALLEN } else { 0 } | if seq == 999 { state_flags::FINAL } else { 0 };
            if d.state(&state(seq, flags)) {
                sent.push(seq);
                assert!(d.torque(&TorqueCommand { seq, ..Default::default() }));
            }
            assert!(!d.torque(&TorqueCommand { seq: seq + 1, ..Default::default() }));
        }
        assert_eq!(&sent[..3], [0, 20, 40]);
        assert!(sent.contains(&333) && sent.contains(&334), "the fall and the getting up: {sent:?}");
        assert_eq!(sent.last(), Some(&999), "the final state");
        assert!((52..=56).contains(&sent.len()), "{}", sent.len());
    }

    #[test]
    fn zero_hertz_sends_every_state_and_a_restarted_plant_is_followed() {
        let mut d = Decimator::new(0);
        assert!((0..10).all(|s| d.state(&state(s, 0))));
        let mut d = Decimator::new(10);
        assert!(d.state(&state(5000, 0)));
        assert!(!d.state(&state(5001, 0)));
        assert!(d.state(&state(0, 0)), "a new plant's first state");
    }
}
