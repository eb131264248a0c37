//! balbot's plant: the simulated robot (full nonholonomic model, zero-order
//! hold per control period), its drives, the process loop that runs it on a
//! fixed-rate clock against the controller, and the record of what it did.

pub mod app;
pub mod backend;
pub mod cli;
pub mod command;
pub mod counters;
pub mod drive;
pub mod estimator;
pub mod integrator;
pub mod motion_summary;
pub mod output;
pub mod process;
pub mod records;
pub mod sensors;
pub mod sim_backend;
pub mod simulator;
pub mod summary;
pub mod tick;
pub mod timeline;
pub mod trajectory;
pub mod watchdog;

pub use backend::{Backend, BackendError};
pub use drive::{Applied, Drive};
pub use sim_backend::SimBackend;
pub use simulator::Simulator;
pub use summary::Summary;
pub use trajectory::{ControlTrace, MotionTrace, TrajectoryRow};

// What an adapter implementing `Backend` names, from the versions this
// crate was built with: depend on balbot-plant alone.
pub use balbot_model::{nalgebra, RobotState, Scenario};
pub use balbot_wire as wire;
