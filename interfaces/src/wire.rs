//! The samples the plant and the controller exchange through iceoryx2 shared
//! memory. Fixed size, `#[repr(C)]`, no pointers: a peer in C, C++ or Python
//! maps the same bytes (layout in `docs/wire.md`, pinned by tests).
//!
//! The type names are explicit and versioned: iceoryx2 refuses to connect
//! ports whose type names differ, so a peer built against another wire
//! version gets `IncompatibleTypes` instead of misread bytes. Bump the
//! version with any layout change.

use crate::state::RobotState;
use iceoryx2::prelude::ZeroCopySend;
use nalgebra::{Vector2, Vector6};

/// Wire version carried in both type names.
pub const WIRE_VERSION: u32 = 1;
pub const STATE_TYPE_NAME: &str = "balbot::StateSample::v1";
pub const TORQUE_TYPE_NAME: &str = "balbot::TorqueCommand::v1";

/// Bits of [`StateSample::flags`].
pub mod state_flags {
    /// The plant's watchdog holds the drives in safe mode.
    pub const SAFE_MODE: u32 = 1 << 0;
    /// A drive limit changed the last command.
    pub const SATURATED: u32 = 1 << 1;
    /// |α| beyond the fall limit: the robot is on the ground.
    pub const FALLEN: u32 = 1 << 2;
    /// The answer to the previous state missed its deadline (torque held).
    pub const DEADLINE_MISSED: u32 = 1 << 3;
    /// The plant runs in lockstep (waits for every answer, no clock).
    pub const LOCKSTEP: u32 = 1 << 4;
    /// The last sample of the run: the plant stops after it.
    pub const FINAL: u32 = 1 << 5;
    /// The plant woke one or more whole periods late and skipped the ticks
    /// between the previous state's seq and this one's (an overrun): a seq
    /// gap with this flag is a skip, one without it a lost sample.
    pub const SKIPPED: u32 = 1 << 6;
}

/// Bits of [`TorqueCommand::flags`].
pub mod torque_flags {
    /// The law's row lost authority over α: torque is zero.
    pub const SINGULAR: u32 = 1 << 0;
    /// The state sample was rejected (non-finite, stale seq, ...): torque is zero.
    pub const INPUT_REJECTED: u32 = 1 << 1;
    /// The law overflowed: torque is zero.
    pub const OUTPUT_INVALID: u32 = 1 << 2;
    /// η_r was (re-)initialised from this state.
    pub const REINITIALISED: u32 = 1 << 3;
    /// The robot is down (FALLEN, or |α| beyond the controller's fall
    /// limit): torque is zero until it is upright again.
    pub const STOOD_DOWN: u32 = 1 << 4;
    /// Torque is zero for any of these.
    pub const ZERO_TORQUE: u32 = SINGULAR | INPUT_REJECTED | OUTPUT_INVALID | STOOD_DOWN;
}

/// A time stamp this far past the receiver's clock is from the future
/// (both sides read one CLOCK_MONOTONIC) and marks a corrupt sample [ns].
pub const FUTURE_TOLERANCE_NS: u64 = 1_000_000;

/// Plant → controller, once per tick. 112 bytes.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Default, ZeroCopySend)]
#[type_name("balbot::StateSample::v1")]
pub struct StateSample {
    /// Tick number, strictly increasing from 0.
    pub seq: u64,
    /// Plant time of this state, seq × period [ns].
    pub plant_time_ns: u64,
    /// CLOCK_MONOTONIC when the sample was published [ns].
    pub publish_time_ns: u64,
    /// q = (x [m], y [m], θ, φ1, φ2, α [rad]).
    pub q: [f64; 6],
    /// η = (φ̇1, φ̇2) [rad/s].
    pub eta: [f64; 2],
    /// α̇ [rad/s].
    pub alpha_dot: f64,
    /// Control period the plant runs at [ns].
    pub period_ns: u64,
    /// [`state_flags`].
    pub flags: u32,
    pub reserved: u32,
}

/// Controller → plant, once per state. 80 bytes.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Default, ZeroCopySend)]
#[type_name("balbot::TorqueCommand::v1")]
pub struct TorqueCommand {
    /// `seq` of the state this answers.
    pub seq: u64,
    /// Wheel torques (right, left) [N·m]. Always finite.
    pub tau_nm: [f64; 2],
    /// CLOCK_MONOTONIC when the controller took the state [ns].
    pub receive_time_ns: u64,
    /// CLOCK_MONOTONIC when this command was published [ns].
    pub publish_time_ns: u64,
    /// α_d [rad] the law tracked (diagnostics for the trajectory record).
    pub alpha_d_rad: f64,
    /// α − α_d [rad].
    pub e_alpha_rad: f64,
    /// η − η_r [rad/s].
    pub e_eta_rad_s: [f64; 2],
    /// [`torque_flags`].
    pub flags: u32,
    pub reserved: u32,
}

impl StateSample {
    pub fn state(&self) -> RobotState {
        RobotState { q: Vector6::from(self.q), eta: Vector2::from(self.eta), alpha_dot: self.alpha_dot }
    }

    pub fn plant_time_s(&self) -> f64 {
        ns_to_s(self.plant_time_ns)
    }

    /// Every float is finite.
    pub fn is_finite(&self) -> bool {
        self.q.iter().chain(self.eta.iter()).all(|v| v.is_finite()) && self.alpha_dot.is_finite()
    }

    pub fn has(&self, flag: u32) -> bool {
        self.flags & flag != 0
    }
}

impl TorqueCommand {
    pub fn tau(&self) -> Vector2<f64> {
        Vector2::from(self.tau_nm)
    }

    pub fn has(&self, flag: u32) -> bool {
        self.flags & flag != 0
    }
}

/// Plant time of tick `seq` at `period_ns` [ns].
pub fn plant_time_ns(seq: u64, period_ns: u64) -> u64 {
    seq.saturating_mul(period_ns)
}

/// Nanoseconds to seconds, the one conversion both sides use.
pub fn ns_to_s(ns: u64) -> f64 {
    ns as f64 * 1e-9
}

#[cfg(test)]
mod tests {
    use super::*;
    use core::mem::{align_of, offset_of, size_of};
    use iceoryx2::prelude::ZeroCopySend;

    /// The byte layout documented for other languages (docs/wire.md).
    #[test]
    fn state_sample_layout_is_pinned() {
        assert_eq!(size_of::<StateSample>(), 112);
        assert_eq!(align_of::<StateSample>(), 8);
        assert_eq!(offset_of!(StateSample, seq), 0);
        assert_eq!(offset_of!(StateSample, plant_time_ns), 8);
        assert_eq!(offset_of!(StateSample, publish_time_ns), 16);
        assert_eq!(offset_of!(StateSample, q), 24);
        assert_eq!(offset_of!(StateSample, eta), 72);
        assert_eq!(offset_of!(StateSample, alpha_dot), 88);
        assert_eq!(offset_of!(StateSample, period_ns), 96);
        assert_eq!(offset_of!(StateSample, flags), 104);
        assert_eq!(offset_of!(StateSample, reserved), 108);
    }

    #[test]
    fn torque_command_layout_is_pinned() {
        assert_eq!(size_of::<TorqueCommand>(), 80);
        assert_eq!(align_of::<TorqueCommand>(), 8);
        assert_eq!(offset_of!(TorqueCommand, seq), 0);
        assert_eq!(offset_of!(TorqueCommand, tau_nm), 8);
        assert_eq!(offset_of!(TorqueCommand, receive_time_ns), 24);
        assert_eq!(offset_of!(TorqueCommand, publish_time_ns), 32);
        assert_eq!(offset_of!(TorqueCommand, alpha_d_rad), 40);
        assert_eq!(offset_of!(TorqueCommand, e_alpha_rad), 48);
        assert_eq!(offset_of!(TorqueCommand, e_eta_rad_s), 56);
        assert_eq!(offset_of!(TorqueCommand, flags), 72);
        assert_eq!(offset_of!(TorqueCommand, reserved), 76);
    }

    #[test]
    fn type_names_are_explicit_and_versioned() {
        unsafe {
            assert_eq!(<StateSample as ZeroCopySend>::type_name(), STATE_TYPE_NAME);
            assert_eq!(<TorqueCommand as ZeroCopySend>::type_name(), TORQUE_TYPE_NAME);
        }
        let v = format!("::v{WIRE_VERSION}");
        assert!(STATE_TYPE_NAME.ends_with(&v) && TORQUE_TYPE_NAME.ends_with(&v));
    }

    #[test]
    fn state_round_trips() {
        let s =
            RobotState { q: Vector6::new(1.0, 2.0, 3.0, 4.0, 5.0, 0.1), eta: Vector2::new(-1.0, 2.5), alpha_dot: 0.25 };
        let sample = StateSample { q: s.q.into(), eta: s.eta.into(), alpha_dot: s.alpha_dot, ..Default::default() };
        assert_eq!(sample.state(), s);
    }
}
