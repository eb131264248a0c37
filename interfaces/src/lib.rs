//! The contract both balbot processes share: robot parameters, the robot
//! model, scenarios, and (for the two-process loop) wire types and service names.

pub mod builtin;
pub mod config;
pub mod contact;
pub mod gains;
pub mod model;
pub mod params;
pub mod scenario;
pub mod state;
pub mod waveform;

pub use config::ConfigError;
pub use contact::{contact_forces, ContactForces};
pub use gains::Gains;
pub use model::{Actuation, Model, TorqueFreeRow};
pub use params::{DriveLimits, RobotParams};
pub use scenario::{ControlMode, RowChoice, Scenario};
pub use state::{Accel, RobotState};
pub use waveform::{WaveSample, Waveform};
