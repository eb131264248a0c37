//! The plant's backend: what sits behind the state the plant publishes and
//! the torque it applies. Shaped like ros2_control's hardware interface
//! (configure → activate → read/write per tick → deactivate), so the loop —
//! clock, IPC, histograms — is the same for the simulator and for a real
//! drive.

use balbot_model::nalgebra::Vector2;
use balbot_model::RobotState;

/// Torque a drive actually delivers.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Applied {
    pub tau_nm: Vector2<f64>,
    /// A limit changed the command.
    pub saturated: bool,
}

/// A backend failure, named by the backend: in words, or with the
/// adapter's own error as its source (its chain kept, for the message and
/// for a caller that downcasts it). Set-up and fault paths only: a tick's
/// hot path reports a fault as data (`drive_status`), not as an error.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum BackendError {
    /// What went wrong, said by the backend.
    #[error("backend {backend}: {reason}")]
    Failed { backend: &'static str, reason: String },
    /// `what` failed, because of `source` (the device's, the bus's, the
    /// OS's own error).
    #[error("backend {backend}: {what}")]
    Device {
        backend: &'static str,
        what: String,
        #[source]
        source: Box<dyn std::error::Error + Send + Sync + 'static>,
    },
}

impl BackendError {
    /// A failure in words.
    pub fn failed(backend: &'static str, reason: impl Into<String>) -> Self {
        BackendError::Failed { backend, reason: reason.into() }
    }

    /// `what` failed because of `source`.
    pub fn device(
        backend: &'static str,
        what: impl Into<String>,
        source: impl std::error::Error + Send + Sync + 'static,
    ) -> Self {
        BackendError::Device { backend, what: what.into(), source: Box::new(source) }
    }

    /// The backend that failed.
    pub fn backend(&self) -> &'static str {
        match self {
            BackendError::Failed { backend, .. } | BackendError::Device { backend, .. } => backend,
        }
    }
}

pub trait Backend {
    /// Short name for messages and reports.
    fn name(&self) -> &'static str;

    /// Once, before any shared memory traffic: open devices, check parameters.
    fn configure(&mut self, period_ns: u64) -> Result<(), BackendError>;

    /// The controller answered: enable the drives (torque flows from here on).
    fn activate(&mut self) -> Result<(), BackendError>;

    /// The state at the start of tick `tick` (plant time `tick` × period).
    /// Ticks come in order but may skip after an overrun: a real robot has
    /// moved on by itself; a simulator must advance over the skipped periods
    /// under the command it holds. Hot path: no allocation, no blocking beyond
    /// the device read itself.
    fn read(&mut self, tick: u64) -> Result<RobotState, BackendError>;

    /// Command `tau_nm` for the coming period; returns what the drives apply.
    /// Hot path.
    fn write(&mut self, tau_nm: &Vector2<f64>) -> Result<Applied, BackendError>;

    /// Disable the drives (zero torque); called on every exit path.
    fn deactivate(&mut self);

    /// The true state behind the last `read`, where the backend knows it (a
    /// simulator); recorded in the trajectory instead of the measurement.
    fn ground_truth(&self) -> Option<RobotState> {
        None
    }

    /// The drives' status word as of the last `read` (`balbot_wire::drive_status`
    /// bits: fault, over-current, encoder error, ...); 0 when all is well.
    fn drive_status(&self) -> u32 {
        0
    }
}
