//! Every balbot binary's exit status, defined once: the launcher reads a
//! plant's or controller's (a held slot is retried, bad input is not), the
//! benchmarks and tests read the launcher's, and an adapter in another
//! language returns the same numbers (docs/wire.md).

/// What a balbot process's exit status says.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[repr(u8)]
pub enum Exit {
    /// The run and the robot went well.
    Ok = 0,
    /// `balbot run`: the supervisor gave up (a child died and the respawn
    /// budget was spent). `balbot sim --timeline`, `balbot replay`: the
    /// replay differs from the run.
    Failed = 1,
    /// Bad input or set-up: a configuration, a service that is not
    /// balbot's, a tool's error. Not retried.
    BadInput = 2,
    /// A process balbot did not start published samples (never used).
    Intruder = 3,
    /// The robot fell (|α| beyond the fall limit at some tick).
    Fell = 4,
    /// The run ended with the drives in safe mode.
    EndedSafe = 5,
    /// A plant or controller found its publisher slot held by another
    /// process (its message names it); `balbot run` retries it with back-off.
    SlotHeld = 6,
    /// The drives reported a fault (`drive_status` FAULT: no torque) and
    /// the robot did not fall.
    DriveFault = 7,
}

impl Exit {
    /// The status as a process returns it.
    pub const fn code(self) -> i32 {
        self as i32
    }

    /// The status `code` names (None: not one of balbot's, e.g. a crash's 101).
    pub fn of(code: i32) -> Option<Self> {
        [
            Exit::Ok,
            Exit::Failed,
            Exit::BadInput,
            Exit::Intruder,
            Exit::Fell,
            Exit::EndedSafe,
            Exit::SlotHeld,
            Exit::DriveFault,
        ]
        .into_iter()
        .find(|e| e.code() == code)
    }
}

impl From<Exit> for std::process::ExitCode {
    fn from(e: Exit) -> Self {
        std::process::ExitCode::from(e as u8)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_status_reads_back_and_others_are_no_status() {
        for code in 0..=7 {
            assert_eq!(Exit::of(code).map(Exit::code), Some(code));
        }
        assert_eq!(Exit::of(101), None);
        assert_eq!(Exit::of(-1), None);
    }
}
