//! The samples the plant and the controller exchange through iceoryx2 shared
//! memory. Fixed size, `#[repr(C)]`, no pointers, no padding: a peer in C,
//! C++ or Python maps the same bytes (layout in `docs/wire.md`, pinned by
//! the tests below and by `tests/c_header.rs`).
//!
//! The type names are explicit and versioned: iceoryx2 refuses to connect
//! ports whose type names differ, so a peer built against another wire
//! version gets `IncompatibleTypes` instead of misread bytes. Bump the
//! version with any layout or meaning change.

#[cfg(feature = "ipc")]
use iceoryx2::prelude::ZeroCopySend;

/// Wire version carried in both type names.
pub const WIRE_VERSION: u32 = 3;
/// iceoryx2 type name of [`StateSample`].
pub const STATE_TYPE_NAME: &str = "balbot::StateSample::v3";
/// iceoryx2 type name of [`TorqueCommand`].
pub const TORQUE_TYPE_NAME: &str = "balbot::TorqueCommand::v3";

/// [`StateSample::applied_seq`] before any command was applied (and while
/// the watchdog holds the drives in safe mode).
pub const NO_COMMAND: u64 = u64::MAX;

/// Bits of [`StateSample::flags`].
pub mod state_flags {
    /// The plant's watchdog holds the drives in safe mode.
    pub const SAFE_MODE: u32 = 1 << 0;
    /// A drive limit changed the command applied over the last period
    /// (peak torque, speed limit): `delivered_tau_nm` is what it left.
    pub const SATURATED: u32 = 1 << 1;
    /// |α| beyond the plant's fall limit: the robot is on the ground.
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
    /// Every bit defined in this version; the others are reserved, zero.
    pub const DEFINED: u32 = SAFE_MODE | SATURATED | FALLEN | DEADLINE_MISSED | LOCKSTEP | FINAL | SKIPPED;
}

/// Bits of [`StateSample::drive_status`]: what the drives report of
/// themselves, as a servo drive's status word does.
pub mod drive_status {
    /// The drives are in a fault state and deliver no torque.
    pub const FAULT: u32 = 1 << 0;
    /// A current limit tripped.
    pub const OVER_CURRENT: u32 = 1 << 1;
    /// An encoder reports an error: wheel angles and speeds are not to be trusted.
    pub const ENCODER_ERROR: u32 = 1 << 2;
    /// A drive or motor is too hot.
    pub const OVER_TEMPERATURE: u32 = 1 << 3;
    /// The supply voltage is too low for the torque asked.
    pub const UNDER_VOLTAGE: u32 = 1 << 4;
    /// Every bit defined in this version; the others are reserved, zero.
    pub const DEFINED: u32 = FAULT | OVER_CURRENT | ENCODER_ERROR | OVER_TEMPERATURE | UNDER_VOLTAGE;
}

/// Bits of [`TorqueCommand::flags`].
pub mod torque_flags {
    /// The law's row lost authority over α: torque is zero.
    pub const SINGULAR: u32 = 1 << 0;
    /// The state sample was rejected (non-finite, from the future, a period
    /// out of range): torque is zero.
    pub const INPUT_REJECTED: u32 = 1 << 1;
    /// The law overflowed: torque is zero.
    pub const OUTPUT_INVALID: u32 = 1 << 2;
    /// The controller's reference η_r was (re-)initialised from this state.
    pub const REINITIALISED: u32 = 1 << 3;
    /// The robot is down (FALLEN, |α| beyond the controller's fall limit,
    /// or a drive FAULT): torque is zero until it is upright again.
    pub const STOOD_DOWN: u32 = 1 << 4;
    /// The outer loops run: the `*_ref` fields hold their reference.
    pub const MOTION: u32 = 1 << 5;
    /// Torque is zero for any of these.
    pub const ZERO_TORQUE: u32 = SINGULAR | INPUT_REJECTED | OUTPUT_INVALID | STOOD_DOWN;
    /// Every bit defined in this version; the others are reserved, zero.
    pub const DEFINED: u32 = ZERO_TORQUE | REINITIALISED | MOTION;
}

/// A time stamp this far past the receiver's clock is from the future
/// (both sides read one CLOCK_MONOTONIC) and marks a corrupt sample [ns].
pub const FUTURE_TOLERANCE_NS: u64 = 1_000_000;

/// Plant → controller, once per tick: the robot's state and what its drives
/// did over the last period. 136 bytes, alignment 8.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Default, bytemuck::Pod, bytemuck::Zeroable)]
#[cfg_attr(feature = "ipc", derive(ZeroCopySend), type_name("balbot::StateSample::v3"))]
pub struct StateSample {
    /// Tick number from 0, increasing by one (more only where `SKIPPED`).
    pub seq: u64,
    /// Plant time of this state, seq × period [ns].
    pub plant_time_ns: u64,
    /// CLOCK_MONOTONIC when the sample was published [ns].
    pub publish_time_ns: u64,
    /// q = (x [m], y [m], θ, φ1, φ2, α [rad]); φ absolute, α = 0 upright,
    /// > 0 leaning forward, wheel 1 the right one.
    pub q: [f64; 6],
    /// η = (φ̇1, φ̇2) [rad/s].
    pub eta: [f64; 2],
    /// α̇ [rad/s].
    pub alpha_dot: f64,
    /// Control period the plant runs at [ns].
    pub period_ns: u64,
    /// `seq` of the state whose answer the drives applied over the period
    /// that ended at this tick; [`NO_COMMAND`] before the first and in safe mode.
    pub applied_seq: u64,
    /// Torque the drives delivered over that period (after clamping, limits
    /// and their response; the safe torque in safe mode) [N·m].
    pub delivered_tau_nm: [f64; 2],
    /// [`state_flags`].
    pub flags: u32,
    /// [`drive_status`].
    pub drive_status: u32,
}

/// Controller → plant, once per state. 128 bytes, alignment 8: the v2
/// prefix (80 bytes) and the outer loops' reference.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Default, bytemuck::Pod, bytemuck::Zeroable)]
#[cfg_attr(feature = "ipc", derive(ZeroCopySend), type_name("balbot::TorqueCommand::v3"))]
pub struct TorqueCommand {
    /// `seq` of the state this answers.
    pub seq: u64,
    /// Wheel torques (right, left) [N·m]. Always finite.
    pub tau_nm: [f64; 2],
    /// CLOCK_MONOTONIC when the controller took the state [ns].
    pub receive_time_ns: u64,
    /// CLOCK_MONOTONIC when this command was published [ns].
    pub publish_time_ns: u64,
    /// α_d [rad] the law tracked (diagnostics for the records).
    pub alpha_d_rad: f64,
    /// α − α_d [rad].
    pub e_alpha_rad: f64,
    /// η − η_r [rad/s].
    pub e_eta_rad_s: [f64; 2],
    /// [`torque_flags`].
    pub flags: u32,
    /// Motion goals capped to the robot's envelope so far (speeds beyond
    /// what its drives, friction and lean limit allow).
    pub capped_commands: u32,
    /// The outer loops' reference pose and speeds (valid with
    /// [`torque_flags::MOTION`], zero otherwise) [m, m, rad, m/s, rad/s].
    pub x_ref_m: f64,
    /// See `x_ref_m`.
    pub y_ref_m: f64,
    /// See `x_ref_m`.
    pub theta_ref_rad: f64,
    /// See `x_ref_m`.
    pub v_ref_m_s: f64,
    /// See `x_ref_m`.
    pub omega_ref_rad_s: f64,
    /// Commands on `balbot/<instance>/command` rejected so far (non-finite,
    /// out of range, from the future, unknown mode or flags).
    pub rejected_commands: u32,
    /// Zero.
    pub reserved: u32,
}

impl StateSample {
    /// Plant time [s].
    pub fn plant_time_s(&self) -> f64 {
        ns_to_s(self.plant_time_ns)
    }

    /// Every float is finite.
    pub fn is_finite(&self) -> bool {
        self.q.iter().chain(&self.eta).chain(&self.delivered_tau_nm).all(|v| v.is_finite())
            && self.alpha_dot.is_finite()
    }

    /// The bit `flag` of [`state_flags`] is set.
    pub fn has(&self, flag: u32) -> bool {
        self.flags & flag != 0
    }

    /// α [rad].
    pub fn alpha_rad(&self) -> f64 {
        self.q[5]
    }
}

impl TorqueCommand {
    /// The bit `flag` of [`torque_flags`] is set.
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

    /// The byte layout documented for other languages (docs/wire.md).
    #[test]
    fn state_sample_layout_is_pinned() {
        assert_eq!(size_of::<StateSample>(), 136);
        assert_eq!(align_of::<StateSample>(), 8);
        assert_eq!(offset_of!(StateSample, seq), 0);
        assert_eq!(offset_of!(StateSample, plant_time_ns), 8);
        assert_eq!(offset_of!(StateSample, publish_time_ns), 16);
        assert_eq!(offset_of!(StateSample, q), 24);
        assert_eq!(offset_of!(StateSample, eta), 72);
        assert_eq!(offset_of!(StateSample, alpha_dot), 88);
        assert_eq!(offset_of!(StateSample, period_ns), 96);
        assert_eq!(offset_of!(StateSample, applied_seq), 104);
        assert_eq!(offset_of!(StateSample, delivered_tau_nm), 112);
        assert_eq!(offset_of!(StateSample, flags), 128);
        assert_eq!(offset_of!(StateSample, drive_status), 132);
    }

    #[test]
    fn torque_command_layout_is_pinned() {
        assert_eq!(size_of::<TorqueCommand>(), 128);
        assert_eq!(align_of::<TorqueCommand>(), 8);
        assert_eq!(offset_of!(TorqueCommand, seq), 0);
        assert_eq!(offset_of!(TorqueCommand, tau_nm), 8);
        assert_eq!(offset_of!(TorqueCommand, receive_time_ns), 24);
        assert_eq!(offset_of!(TorqueCommand, publish_time_ns), 32);
        assert_eq!(offset_of!(TorqueCommand, alpha_d_rad), 40);
        assert_eq!(offset_of!(TorqueCommand, e_alpha_rad), 48);
        assert_eq!(offset_of!(TorqueCommand, e_eta_rad_s), 56);
        assert_eq!(offset_of!(TorqueCommand, flags), 72);
        assert_eq!(offset_of!(TorqueCommand, capped_commands), 76);
        assert_eq!(offset_of!(TorqueCommand, x_ref_m), 80);
        assert_eq!(offset_of!(TorqueCommand, y_ref_m), 88);
        assert_eq!(offset_of!(TorqueCommand, theta_ref_rad), 96);
        assert_eq!(offset_of!(TorqueCommand, v_ref_m_s), 104);
        assert_eq!(offset_of!(TorqueCommand, omega_ref_rad_s), 112);
        assert_eq!(offset_of!(TorqueCommand, rejected_commands), 120);
        assert_eq!(offset_of!(TorqueCommand, reserved), 124);
    }

    #[test]
    fn type_names_are_explicit_and_versioned() {
        // SAFETY: type_name only reads the name the derive attached.
        let (state, torque) =
            unsafe { (<StateSample as ZeroCopySend>::type_name(), <TorqueCommand as ZeroCopySend>::type_name()) };
        assert_eq!(state, STATE_TYPE_NAME);
        assert_eq!(torque, TORQUE_TYPE_NAME);
        let v = format!("::v{WIRE_VERSION}");
        assert!(STATE_TYPE_NAME.ends_with(&v) && TORQUE_TYPE_NAME.ends_with(&v));
    }

    /// The samples are plain bytes both ways (what a socket or a file carries).
    #[test]
    fn samples_are_plain_bytes() {
        let s =
            StateSample { seq: 7, q: [1.0, 2.0, 3.0, 4.0, 5.0, 0.1], applied_seq: NO_COMMAND, ..Default::default() };
        let bytes = bytemuck::bytes_of(&s);
        assert_eq!(bytes.len(), 136);
        assert_eq!(bytemuck::pod_read_unaligned::<StateSample>(bytes), s);
        assert!(s.is_finite() && s.alpha_rad() == 0.1);
        let defined = state_flags::DEFINED | drive_status::DEFINED | torque_flags::DEFINED;
        assert_eq!(defined & !0x7f, 0, "no defined bit beyond bit 6");
    }
}
