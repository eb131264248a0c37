//! The plant's rules: its tick core ([`tick::PlantTick`]) and what it
//! decides with — the per-command rules, the watchdog — and leaves behind.

pub mod command;
pub mod counters;
pub mod log;
pub mod tick;
pub mod trace;
pub mod watchdog;

/// What the drives delivered, as the hardware interface's backend returns it.
pub use balbot_hardware::Applied;
