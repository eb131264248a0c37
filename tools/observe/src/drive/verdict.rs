//! What the controller made of the commands: every torque carries its
//! running counts of motion goals capped to the robot's envelope and of
//! commands rejected (non-finite, out of range, from the future, unknown
//! mode or flags). A commander reads them off the answers it already sees
//! and tells its operator each change, not only "sent". One commander holds
//! a robot's command slot, so a change after this commander connected is
//! its own doing.

use balbot_wire::TorqueCommand;

/// The counts when this commander first saw an answer, and since.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct Verdicts {
    /// Subtracted from an answer's counts to give this commander's (i64: a
    /// restarted controller's counts start below what was counted before).
    base: Option<(i64, i64)>,
    /// Goals capped and commands rejected since this commander connected.
    pub capped: u32,
    pub rejected: u32,
}

/// A change the operator is told of.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Change {
    /// `n` more goals capped to the robot's envelope.
    Capped(u32),
    /// `n` more commands rejected (the previous goal kept).
    Rejected(u32),
}

impl Verdicts {
    /// This commander sends its first command: the counts of `latest`, the
    /// newest answer seen (none: a controller that has counted nothing yet
    /// or is still to come), are not its own.
    pub fn sending(&mut self, latest: Option<&TorqueCommand>) {
        self.base.get_or_insert(latest.map_or((0, 0), |t| (t.capped_commands.into(), t.rejected_commands.into())));
    }

    /// Take `answer`'s counts; returns what changed since the last answer
    /// (nothing before the first command).
    pub fn observe(&mut self, answer: &TorqueCommand) -> [Option<Change>; 2] {
        let now: (i64, i64) = (answer.capped_commands.into(), answer.rejected_commands.into());
        let Some(base) = self.base else {
            return [None, None];
        };
        let counted: (i64, i64) = (self.capped.into(), self.rejected.into());
        // A restarted controller counts from 0 again: what it counts from here on is ours.
        if now.0 - base.0 < counted.0 || now.1 - base.1 < counted.1 {
            self.base = Some((now.0 - counted.0, now.1 - counted.1));
            return [None, None];
        }
        let capped = u32::try_from(now.0 - base.0).unwrap_or(u32::MAX);
        let rejected = u32::try_from(now.1 - base.1).unwrap_or(u32::MAX);
        let change = [
            (capped > self.capped).then(|| Change::Capped(capped - self.capped)),
            (rejected > self.rejected).then(|| Change::Rejected(rejected - self.rejected)),
        ];
        (self.capped, self.rejected) = (capped, rejected);
        change
    }
}

impl std::fmt::Display for Change {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match *self {
            Change::Capped(n) => write!(f, "the controller capped {n} goal(s) to the robot's envelope (speed, lean)"),
            Change::Rejected(n) => write!(
                f,
                "the controller rejected {n} command(s) (beyond the scenario's [motion.limits], non-finite, stale, \
                 repeated, out of order, from the future or an unknown mode); it keeps the previous goal"
            ),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn answer(capped: u32, rejected: u32) -> TorqueCommand {
        TorqueCommand { capped_commands: capped, rejected_commands: rejected, ..Default::default() }
    }

    #[test]
    fn changes_after_the_first_answer_are_told_and_counted() {
        let mut v = Verdicts::default();
        assert_eq!(v.observe(&answer(3, 1)), [None, None], "nothing sent yet");
        v.sending(Some(&answer(3, 1)));
        v.sending(Some(&answer(9, 9)));
        assert_eq!(v.observe(&answer(3, 1)), [None, None], "earlier commanders' counts are not ours");
        assert_eq!(v.observe(&answer(5, 1)), [Some(Change::Capped(2)), None]);
        assert_eq!(v.observe(&answer(5, 2)), [None, Some(Change::Rejected(1))]);
        assert_eq!((v.capped, v.rejected), (2, 1));
    }

    #[test]
    fn a_restarted_controller_counting_from_zero_is_no_change() {
        let mut v = Verdicts::default();
        v.sending(Some(&answer(3, 1)));
        v.observe(&answer(4, 1));
        assert_eq!(v.observe(&answer(0, 0)), [None, None]);
        assert_eq!(v.observe(&answer(1, 0)), [Some(Change::Capped(1)), None]);
        assert_eq!((v.capped, v.rejected), (2, 0));
    }

    #[test]
    fn a_controller_that_comes_later_counts_from_zero() {
        let mut v = Verdicts::default();
        v.sending(None);
        assert_eq!(v.observe(&answer(1, 0)), [Some(Change::Capped(1)), None]);
    }
}
