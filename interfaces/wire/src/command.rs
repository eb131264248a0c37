//! Motion commands: what a commander (`balbot drive`, a teleop node, a
//! bridge) asks of the robot's outer loops, on `balbot/<instance>/command`.
//!
//! One commander at a time (the service has one publisher). The controller
//! takes every new command at its next tick, without blocking; a command
//! that is not finite, not a known mode, beyond the robot's limits or stamped
//! from the future is rejected and counted (`TorqueCommand::rejected_commands`)
//! and the previous goal kept. Commands keep the robot moving only while they
//! keep coming: after `--command-timeout` (0.5 s by default) of plant time
//! without one the controller stops the robot and holds where it stopped.
//! Layout in `docs/wire.md`, pinned below and by `tests/c_header.rs`.

#[cfg(feature = "ipc")]
use iceoryx2::prelude::ZeroCopySend;

/// Commands a subscriber (the controller) may queue between two of its
/// ticks, and what a controller that starts late still gets: a script's
/// whole look-ahead (the controller's goal queue holds as many).
pub const COMMAND_BUFFER: usize = 64;

/// iceoryx2 type name of [`MotionCommand`]; versioned apart from the
/// plant's wire (a commander is not an adapter).
pub const COMMAND_TYPE_NAME: &str = "balbot::MotionCommand::v1";

/// [`MotionCommand::mode`] values.
pub mod motion_mode {
    /// Stop (shaped) and hold the position where the robot stops.
    pub const HOLD: u32 = 0;
    /// Drive at `v_m_s` forward and turn at `omega_rad_s`.
    pub const VELOCITY: u32 = 1;
    /// Go to (`x_m`, `y_m`) and face `theta_rad`: turn, drive, turn.
    pub const POSE: u32 = 2;
}

/// Bits of [`MotionCommand::flags`]: none are defined in v1; a command with
/// any set is rejected (so a v2 meaning is never silently ignored).
pub mod command_flags {
    /// Every bit defined in this version.
    pub const DEFINED: u32 = 0;
}

/// One motion command, commander → controller. 72 bytes, no padding.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Default, bytemuck::Pod, bytemuck::Zeroable)]
#[cfg_attr(feature = "ipc", derive(ZeroCopySend), type_name("balbot::MotionCommand::v1"))]
pub struct MotionCommand {
    /// Increases with every command the commander sends (keep-alives too).
    pub seq: u64,
    /// CLOCK_MONOTONIC when the commander published it [ns]; more than
    /// `FUTURE_TOLERANCE_NS` ahead of the controller's clock is rejected.
    pub publish_time_ns: u64,
    /// Plant time from which the goal holds [ns]; 0 (or a time already
    /// passed): at once. Goals with a start wait in order (a script's
    /// look-ahead); one before a waiting goal's start is rejected.
    pub start_plant_time_ns: u64,
    /// [`motion_mode`].
    pub mode: u32,
    /// [`command_flags`].
    pub flags: u32,
    /// Forward speed [m/s] (VELOCITY).
    pub v_m_s: f64,
    /// Yaw rate [rad/s], counter-clockwise positive (VELOCITY).
    pub omega_rad_s: f64,
    /// Goal position [m] and heading [rad] in the plant's frame (POSE).
    pub x_m: f64,
    /// See `x_m`.
    pub y_m: f64,
    /// See `x_m`.
    pub theta_rad: f64,
}

impl MotionCommand {
    /// Every float is finite.
    pub fn is_finite(&self) -> bool {
        [self.v_m_s, self.omega_rad_s, self.x_m, self.y_m, self.theta_rad].iter().all(|v| v.is_finite())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use core::mem::{offset_of, size_of};

    #[test]
    fn motion_command_layout_is_pinned() {
        assert_eq!(size_of::<MotionCommand>(), 72);
        assert_eq!(offset_of!(MotionCommand, seq), 0);
        assert_eq!(offset_of!(MotionCommand, publish_time_ns), 8);
        assert_eq!(offset_of!(MotionCommand, start_plant_time_ns), 16);
        assert_eq!(offset_of!(MotionCommand, mode), 24);
        assert_eq!(offset_of!(MotionCommand, flags), 28);
        assert_eq!(offset_of!(MotionCommand, v_m_s), 32);
        assert_eq!(offset_of!(MotionCommand, omega_rad_s), 40);
        assert_eq!(offset_of!(MotionCommand, x_m), 48);
        assert_eq!(offset_of!(MotionCommand, y_m), 56);
        assert_eq!(offset_of!(MotionCommand, theta_rad), 64);
        // SAFETY: type_name only reads the attribute's constant.
        assert_eq!(unsafe { <MotionCommand as ZeroCopySend>::type_name() }, COMMAND_TYPE_NAME);
    }
}
