//! The contract both balbot processes share: robot parameters, the robot
//! model, scenarios, wire types and service names — and the runtime pieces
//! both processes need alike (the clock, latency histograms, real-time set-up).

pub mod alloc_audit;
pub mod binaries;
pub mod builtin;
pub mod child;
pub mod clock;
pub mod config;
pub mod contact;
pub mod cpu;
pub mod gains;
pub mod latency;
pub mod model;
pub mod params;
pub mod probe;
pub mod realtime;
pub mod record;
pub mod scenario;
pub mod services;
pub mod state;
pub mod wait;
pub mod waveform;
pub mod wire;

pub use config::ConfigError;
pub use contact::{contact_forces, ContactForces};
pub use gains::Gains;
pub use model::{Actuation, Model, TorqueFreeRow};
pub use params::{DriveLimits, RobotParams, SensorModel};
pub use scenario::{ApplyMode, ControlMode, RowChoice, Scenario};
pub use state::{Accel, RobotState};
pub use waveform::{WaveSample, Waveform};
