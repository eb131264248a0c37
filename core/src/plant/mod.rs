//! The plant's rules: its tick core ([`tick::PlantTick`]) and what it
//! decides with — the per-command rules, the watchdog — and leaves behind.

pub mod command;
pub mod counters;
pub mod records;
pub mod tick;
pub mod trace;
pub mod watchdog;

use nalgebra::Vector2;

/// Torque a drive actually delivers.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Applied {
    pub tau_nm: Vector2<f64>,
    /// A limit changed the command.
    pub saturated: bool,
}
