//! balbot's plant: the simulated robot (full nonholonomic model, zero-order
//! hold per control period, its drives, sensors and estimator) as a
//! [`balbot_hardware::Backend`], so the simulator runs in the same process
//! loop and tick core as any hardware adapter; and the summaries of what a
//! run did.

pub mod drive;
pub mod integrator;
pub mod motion_summary;
pub mod sensors;
pub mod sim_backend;
pub mod simulator;
pub mod summary;

pub use drive::Drive;
pub use sim_backend::SimBackend;
pub use simulator::Simulator;
pub use summary::Summary;
