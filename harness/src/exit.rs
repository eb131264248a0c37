//! `balbot run`'s exit statuses, defined once for the launcher and for the
//! tools that run it (benchmarks, tests): beyond success, whether the
//! processes did their job and what the robot went through.

use std::process::ExitStatus;

/// The run and the robot went well.
pub const OK: i32 = 0;
/// The supervisor gave up: a child died and the respawn budget was spent.
pub const GAVE_UP: i32 = 1;
/// Bad input or setup (a configuration, a service that is not balbot's).
pub const BAD_INPUT: i32 = 2;
/// A process balbot did not start published torques (never applied).
pub const INTRUDER: i32 = 3;
/// The robot fell (|α| beyond the fall limit at some tick).
pub const FELL: i32 = 4;
/// The run ended with the drives in safe mode.
pub const ENDED_SAFE: i32 = 5;
/// The drives reported a fault (`drive_status` FAULT: no torque) and the
/// robot did not fall: it stood on its stand, or the run ended first.
pub const DRIVE_FAULT: i32 = 7;
/// A plant or controller found its publisher slot held by another process
/// (its message names it); `balbot run` retries such a child with back-off.
pub const SLOT_HELD: i32 = balbot_wire::ports::SLOT_HELD_EXIT as i32;

/// The run went to its end with both processes doing their job, whatever
/// the robot did (a benchmark's measurement stands: a 10 kHz cell on a busy
/// machine may end in safe mode, a frozen controller lets the robot fall, a
/// saturated bus faults the drives).
pub fn run_completed(status: &ExitStatus) -> bool {
    matches!(status.code(), Some(OK | FELL | ENDED_SAFE | DRIVE_FAULT))
}
