//! balbot's plant: the simulated robot (full nonholonomic model, zero-order
//! hold per control period), its drives, and the record of what it did.

pub mod drive;
pub mod integrator;
pub mod simulator;
pub mod summary;
pub mod trajectory;

pub use drive::{Applied, Drive};
pub use simulator::Simulator;
pub use summary::Summary;
pub use trajectory::{ControlTrace, TrajectoryRow};
