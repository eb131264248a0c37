//! Telemetry at a rate a network and a dashboard want (50 Hz by default),
//! not the loop's: a state every `period_ns` of plant time, the answer to
//! each state sent (an answer may come a drain or more after its state),
//! and at once any state whose flags or drive status changed (a fall,
//! safe mode, the run's end are never decimated away).

use balbot_wire::{state_flags, StateSample, TorqueCommand};

/// Flags whose change is sent at once.
const EVENTS: u32 = state_flags::SAFE_MODE | state_flags::FALLEN | state_flags::FINAL;

/// The states sent whose answers are still awaited: room for the
/// subscriber's whole buffer of states between two drains.
const AWAITED: usize = balbot_wire::services::SUBSCRIBER_BUFFER;

/// Which samples go out.
#[derive(Debug, Clone)]
pub struct Decimator {
    period_ns: u64,
    /// Plant time of the next state due, and the last state sent.
    next_ns: u64,
    last: Option<StateSample>,
    /// Seqs of the newest states sent (a ring).
    sent: [u64; AWAITED],
    sent_len: usize,
    sent_next: usize,
}

impl Decimator {
    /// One state every `1 / rate_hz` of plant time; 0 Hz: every state.
    pub fn new(rate_hz: u32) -> Self {
        let period_ns = if rate_hz == 0 { 0 } else { 1_000_000_000 / u64::from(rate_hz) };
        Self { period_ns, next_ns: 0, last: None, sent: [0; AWAITED], sent_len: 0, sent_next: 0 }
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
            self.sent[self.sent_next] = s.seq;
            self.sent_next = (self.sent_next + 1) % AWAITED;
            self.sent_len = (self.sent_len + 1).min(AWAITED);
        }
        due
    }

    /// Send answer `t`? Those of the states sent (each once).
    pub fn torque(&mut self, t: &TorqueCommand) -> bool {
        let Some(i) = self.sent[..self.sent_len].iter().position(|&seq| seq == t.seq) else { return false };
        // Answered: a repeat of the seq (a new plant's) is not this one's.
        self.sent[i] = u64::MAX;
        true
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
    fn answers_that_come_after_later_states_are_still_sent() {
        let mut d = Decimator::new(0);
        for seq in 0..5 {
            assert!(d.state(&state(seq, 0)));
        }
        // All five states in one drain, then their answers.
        for seq in 0..5 {
            assert!(d.torque(&TorqueCommand { seq, ..Default::default() }), "answer {seq}");
        }
        assert!(!d.torque(&TorqueCommand { seq: 3, ..Default::default() }), "once");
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
