//! The plant's backend: what sits behind the state the plant publishes and
//! the torque it applies. Shaped like ros2_control's hardware interface
//! (configure → activate → read/write per tick → deactivate), so the loop —
//! clock, IPC, histograms — is the same for the simulator and for a real
//! drive.

use balbot_model::nalgebra::Vector2;
use balbot_model::RobotState;

/// What the drives delivered: the tick core's word for it, which a
/// backend returns.
pub use balbot_core::plant::Applied;

/// A backend failure, named by the backend.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("backend {backend}: {reason}")]
pub struct BackendError {
    pub backend: &'static str,
    pub reason: String,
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
