//! What the plant makes of one torque command, as pure functions: whether
//! it may be applied at all, and what the drive's peak torque leaves of it.
//! The loop adds the watchdog and the hold on top.

use balbot_wire::{TorqueCommand, FUTURE_TOLERANCE_NS};
use nalgebra::Vector2;

/// The plant's verdict on a command that answered its tick in time.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Verdict {
    /// Apply this torque [N·m]; `clamped` when the peak torque cut it.
    Apply { tau_nm: Vector2<f64>, clamped: bool },
    /// A NaN or infinite torque: refused, the previous torque is held.
    NonFinite,
    /// Published after it was received (beyond the tolerance): a corrupt
    /// sample, refused.
    FromFuture,
}

impl Verdict {
    pub fn is_valid(&self) -> bool {
        matches!(self, Verdict::Apply { .. })
    }
}

/// Judge `command`, received at `receive_ns`, against the drive's peak
/// torque `limit_nm` (None: no limit). Total: a limit that is no torque
/// (NaN) allows none, and a negative one is read as its size, so no
/// configuration can make the check panic (`f64::clamp` would).
pub fn judge(command: &TorqueCommand, receive_ns: u64, limit_nm: Option<f64>) -> Verdict {
    if !command.tau_nm.iter().all(|v| v.is_finite()) {
        return Verdict::NonFinite;
    }
    if command.publish_time_ns > receive_ns.saturating_add(FUTURE_TOLERANCE_NS) {
        return Verdict::FromFuture;
    }
    let tau = Vector2::from(command.tau_nm);
    match limit_nm {
        Some(limit) => {
            let limit = if limit.is_nan() { 0.0 } else { limit.abs() };
            let clamped = tau.map(|t| t.clamp(-limit, limit));
            Verdict::Apply { tau_nm: clamped, clamped: clamped != tau }
        }
        None => Verdict::Apply { tau_nm: tau, clamped: false },
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn command(tau: [f64; 2], publish_ns: u64) -> TorqueCommand {
        TorqueCommand { tau_nm: tau, publish_time_ns: publish_ns, ..Default::default() }
    }

    #[test]
    fn a_nonsense_limit_never_panics_and_never_widens() {
        let v = judge(&command([0.1, -0.2], 10), 20, Some(f64::NAN));
        assert_eq!(v, Verdict::Apply { tau_nm: Vector2::new(0.0, 0.0), clamped: true });
        let v = judge(&command([0.5, -0.5], 10), 20, Some(-0.3));
        assert_eq!(v, Verdict::Apply { tau_nm: Vector2::new(0.3, -0.3), clamped: true });
    }

    #[test]
    fn finite_torques_within_the_limit_pass_unchanged() {
        let v = judge(&command([0.1, -0.2], 10), 20, Some(0.38));
        assert_eq!(v, Verdict::Apply { tau_nm: Vector2::new(0.1, -0.2), clamped: false });
        assert!(judge(&command([5.0, 5.0], 10), 20, None).is_valid());
    }

    #[test]
    fn torques_beyond_the_peak_are_clamped_and_say_so() {
        let v = judge(&command([1e6, -0.1], 10), 20, Some(0.38));
        assert_eq!(v, Verdict::Apply { tau_nm: Vector2::new(0.38, -0.1), clamped: true });
    }

    #[test]
    fn non_finite_and_future_commands_are_refused() {
        for bad in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
            assert_eq!(judge(&command([0.0, bad], 10), 20, Some(1.0)), Verdict::NonFinite);
        }
        let now = 5_000_000_000;
        assert_eq!(judge(&command([0.0, 0.0], now + FUTURE_TOLERANCE_NS + 1), now, None), Verdict::FromFuture);
        assert!(judge(&command([0.0, 0.0], now + FUTURE_TOLERANCE_NS), now, None).is_valid(), "within tolerance");
        assert!(judge(&command([0.0, 0.0], u64::MAX), u64::MAX, None).is_valid(), "no overflow");
    }
}
