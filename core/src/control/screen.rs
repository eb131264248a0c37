//! The controller's rules for one incoming state, as pure functions: which
//! states reach the law, which are answered with zero torque and a flag,
//! which are ignored, and what a jump in seq means.

use balbot_wire::{drive_status, state_flags, StateSample, FUTURE_TOLERANCE_NS};

/// Shortest control period a state may claim [ns] (1 MHz).
pub const MIN_PERIOD_NS: u64 = 1_000;
/// Longest control period a state may claim [ns] (1 Hz).
pub const MAX_PERIOD_NS: u64 = 1_000_000_000;

/// What to do with one state.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Screening {
    /// seq not above the last one (repeated or backwards): not answered.
    Stale,
    /// A NaN or infinite value: zero torque, INPUT_REJECTED.
    NonFinite,
    /// Published after it was received (beyond the tolerance): zero torque, INPUT_REJECTED.
    FromFuture,
    /// A control period outside [MIN_PERIOD_NS, MAX_PERIOD_NS]: zero torque, INPUT_REJECTED.
    BadPeriod,
    /// The robot is down (FALLEN, |α| beyond the fall limit, or its drives
    /// report a FAULT): zero torque, STOOD_DOWN.
    Down,
    /// Run the law.
    Accept,
}

impl Screening {
    /// The sample's own fields can be trusted (time stamps, period).
    pub fn is_trusted(self) -> bool {
        matches!(self, Screening::Accept | Screening::Down)
    }
}

/// Screen `sample`, received at `receive_ns`, after the state with seq
/// `last_seq` (None: the first of a session).
pub fn screen(sample: &StateSample, receive_ns: u64, last_seq: Option<u64>, fall_limit_rad: f64) -> Screening {
    if last_seq.is_some_and(|last| sample.seq <= last) {
        return Screening::Stale;
    }
    if !sample.is_finite() {
        return Screening::NonFinite;
    }
    if sample.publish_time_ns > receive_ns.saturating_add(FUTURE_TOLERANCE_NS) {
        return Screening::FromFuture;
    }
    if !(MIN_PERIOD_NS..=MAX_PERIOD_NS).contains(&sample.period_ns) {
        return Screening::BadPeriod;
    }
    let drive_fault = sample.drive_status & drive_status::FAULT != 0;
    if sample.has(state_flags::FALLEN) || sample.alpha_rad().abs() > fall_limit_rad || drive_fault {
        return Screening::Down;
    }
    Screening::Accept
}

/// States between `last_seq` and `sample` that never came: (lost, skipped).
/// A gap the plant flagged SKIPPED was an overrun on its side, not a loss.
pub fn gap(sample: &StateSample, last_seq: Option<u64>) -> (u64, u64) {
    let missing = last_seq.map_or(0, |last| sample.seq.saturating_sub(last).saturating_sub(1));
    if sample.has(state_flags::SKIPPED) {
        (0, missing)
    } else {
        (missing, 0)
    }
}

/// When a spinning controller should start spinning for the next state:
/// `guard_frac` of a period after it took this one, measured on its own
/// clock (a peer's time stamp cannot stall it). None without a guard.
pub fn spin_resume_ns(receive_ns: u64, period_ns: u64, guard_frac: f64) -> Option<u64> {
    let trusted = (MIN_PERIOD_NS..=MAX_PERIOD_NS).contains(&period_ns);
    if !(trusted && guard_frac > 0.0 && guard_frac < 1.0) {
        return None;
    }
    receive_ns.checked_add((period_ns as f64 * guard_frac) as u64)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sample(seq: u64) -> StateSample {
        StateSample { seq, publish_time_ns: 1_000, period_ns: 1_000_000, ..Default::default() }
    }

    #[test]
    fn a_plain_state_is_accepted() {
        assert_eq!(screen(&sample(0), 2_000, None, 1.0), Screening::Accept);
        assert_eq!(screen(&sample(5), 2_000, Some(4), 1.0), Screening::Accept);
    }

    #[test]
    fn repeated_and_backwards_seqs_are_stale() {
        assert_eq!(screen(&sample(4), 2_000, Some(4), 1.0), Screening::Stale);
        assert_eq!(screen(&sample(3), 2_000, Some(4), 1.0), Screening::Stale);
    }

    #[test]
    fn corrupt_states_are_rejected_in_order_of_trust() {
        let mut s = sample(1);
        s.q[5] = f64::NAN;
        assert_eq!(screen(&s, 2_000, None, 1.0), Screening::NonFinite);
        let mut s = sample(1);
        s.publish_time_ns = 2_000 + FUTURE_TOLERANCE_NS + 1;
        assert_eq!(screen(&s, 2_000, None, 1.0), Screening::FromFuture);
        s.publish_time_ns = u64::MAX;
        assert_eq!(screen(&s, u64::MAX - 5, None, 1.0), Screening::Accept, "no overflow at the end of time");
        for period in [0, 999, MAX_PERIOD_NS + 1, u64::MAX] {
            let mut s = sample(1);
            s.period_ns = period;
            assert_eq!(screen(&s, 2_000, None, 1.0), Screening::BadPeriod, "{period}");
        }
    }

    #[test]
    fn a_fallen_robot_is_down() {
        let mut s = sample(1);
        s.q[5] = -1.2;
        assert_eq!(screen(&s, 2_000, None, 1.0), Screening::Down);
        let mut s = sample(1);
        s.flags = state_flags::FALLEN;
        assert_eq!(screen(&s, 2_000, None, 1.0), Screening::Down);
        let mut s = sample(1);
        s.drive_status = drive_status::FAULT;
        assert_eq!(screen(&s, 2_000, None, 1.0), Screening::Down, "a faulted drive delivers nothing");
        s.drive_status = drive_status::OVER_TEMPERATURE;
        assert_eq!(screen(&s, 2_000, None, 1.0), Screening::Accept, "a warning alone does not stop the law");
    }

    #[test]
    fn gaps_are_losses_unless_the_plant_skipped() {
        assert_eq!(gap(&sample(10), Some(6)), (3, 0));
        let mut s = sample(10);
        s.flags = state_flags::SKIPPED;
        assert_eq!(gap(&s, Some(6)), (0, 3));
        assert_eq!(gap(&sample(10), None), (0, 0));
        assert_eq!(gap(&sample(7), Some(6)), (0, 0));
    }

    #[test]
    fn the_spin_guard_runs_on_the_controllers_clock_and_is_bounded() {
        assert_eq!(spin_resume_ns(1_000_000, 1_000_000, 0.5), Some(1_500_000));
        assert_eq!(spin_resume_ns(1_000_000, 1_000_000, 0.0), None);
        assert_eq!(spin_resume_ns(1_000_000, u64::MAX, 0.5), None, "a claimed period beyond 1 s is not trusted");
        assert_eq!(spin_resume_ns(u64::MAX - 10, 1_000_000, 0.5), None, "no overflow");
    }
}
