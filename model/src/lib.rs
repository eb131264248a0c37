//! The balancing robot's model (Mazur & Kędzierski; model document §1–§6):
//! its parameters and the published presets, the reduced nonholonomic
//! dynamics M*(α) ν̇ + F* = B* τ in both actuation forms and their
//! torque-free rows, energy and contact forces, and the scenarios that put
//! a robot, a controller and a timing together (TOML, validated, with
//! errors that name file and key).

pub mod builtin;
pub mod config;
pub mod contact;
pub mod gains;
pub mod lqr_weights;
pub mod mismatch;
pub mod model;
pub mod motion;
pub mod params;
pub mod scenario;
pub mod state;
pub mod waveform;

pub use config::ConfigError;
pub use contact::{contact_forces, ContactForces};
pub use gains::Gains;
pub use lqr_weights::LqrWeights;
pub use model::{Actuation, Model, TorqueFreeRow};
pub use motion::{Goal, MotionSpec};
pub use nalgebra;
pub use params::{DriveLimits, RawImu, RobotParams, SensorModel};
pub use scenario::{ApplyMode, ControlMode, ControllerKind, Push, RowChoice, Scenario};
pub use state::{Accel, RobotState};
pub use waveform::{WaveSample, Waveform};

/// |α| beyond which the robot is down, unless told otherwise: the body
/// horizontal [rad]. One definition for the plant, the controller, the
/// simulator and the checker.
pub const DEFAULT_FALL_LIMIT_RAD: f64 = std::f64::consts::FRAC_PI_2;
