//! How a harness reads a `balbot run`'s exit status (the statuses
//! themselves are [`Exit`], one enum for every binary).

pub use balbot_wire::exit::Exit;
use std::process::ExitStatus;

/// The run went to its end with both processes doing their job, whatever
/// the robot did (a benchmark's measurement stands: a 10 kHz cell on a busy
/// machine may end in safe mode, a frozen controller lets the robot fall, a
/// saturated bus faults the drives).
pub fn run_completed(status: &ExitStatus) -> bool {
    matches!(status.code().and_then(Exit::of), Some(Exit::Ok | Exit::Fell | Exit::EndedSafe | Exit::DriveFault))
}
