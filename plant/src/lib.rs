//! The plant runtime: what every plant process is, whatever sits behind
//! it — the simulator (balbot-simulator) or a real drive's adapter. Around the
//! core's tick ([`balbot_core::plant::tick::PlantTick`]: pairing,
//! deadlines, watchdog, screening, every counter) it runs the process loop
//! (clock, iceoryx2 ports, [`process`]), its command line ([`cli`]) and
//! shell ([`app::main_with`]), and what the run leaves behind
//! ([`writers`], [`output`], [`timeline`]); [`estimator`] is the tilt
//! estimator an adapter with a raw IMU uses.
//!
//! No simulator, no file formats: an adapter on this crate links neither
//! the robot's physics integrator, nor csv, nor rand. It re-exports the
//! hardware interface, so an adapter depends on this crate alone.

pub mod app;
pub mod cli;
pub mod estimator;
pub mod output;
pub mod process;
pub mod timeline;
pub mod writers;

pub use balbot_hardware::{nalgebra, Applied, Backend, BackendError, RobotState, Scenario};
pub use writers::{LogRecorder, Recorder};

/// The wire, from the version this crate was built with.
pub use balbot_wire as wire;
