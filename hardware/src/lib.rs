//! balbot's hardware-facing interface: what a plant process is, whatever
//! sits behind it. A [`Backend`] (ros2_control's hardware interface:
//! configure → activate → read/write per tick → deactivate) is all an
//! adapter writes; [`app::main_with`] runs the rest — the tick core
//! ([`tick::PlantTick`]: pairing, deadlines, watchdog, screening, every
//! counter), the process loop around it (clock, iceoryx2 ports), the
//! command line, and what the run leaves behind.
//!
//! No simulator, no file formats: an adapter built on this crate and
//! balbot-wire alone links neither the robot's physics integrator, nor csv,
//! nor rand. The simulator plant (balbot-plant) is one backend among others.

pub mod app;
pub mod backend;
pub mod cli;
pub mod estimator;
pub mod output;
pub mod process;
pub mod recorder;
pub mod timeline;

pub use backend::{Applied, Backend, BackendError};
pub use recorder::{LogRecorder, Recorder};

// What an adapter implementing `Backend` names, from the versions this
// crate was built with: depend on balbot-hardware alone.
pub use balbot_model::{nalgebra, RobotState, Scenario};
pub use balbot_wire as wire;
