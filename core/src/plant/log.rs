//! What the plant loop hands to its record writers, per tick and per event.
//! Plain `Copy` data: it travels through a lock-free ring, and the writer
//! thread turns it into files (contact forces included) off the tick.
//! A tick's `trajectory.csv` row is balbot-files'.

use crate::plant::trace::ControlTrace;
use balbot_model::RobotState;
use nalgebra::Vector2;
use serde::{Deserialize, Serialize};

/// What one tick did (contact forces are computed by the writer).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct TickRecord {
    pub t_s: f64,
    /// The true state where the backend knows it, else the measured one.
    pub state: RobotState,
    /// Torque the drives delivered over the period from `t_s` [N·m].
    pub tau_nm: Vector2<f64>,
    /// What the controller reported with the answer to this tick's state.
    pub trace: Option<ControlTrace>,
    /// α as the wire carried it (sensors, or the estimator) [rad].
    pub alpha_measured_rad: f64,
}

/// Something that happened at a tick, worth a line in the log.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum PlantEvent {
    #[default]
    Nothing,
    /// Tick 0 is scheduled at CLOCK_MONOTONIC `clock_start_ns` (what puts the
    /// session's plant time on the host's clock, even if the process dies).
    ClockStarted { clock_start_ns: u64 },
    /// The watchdog put the drives in safe mode at `tick`; the last valid
    /// command answered `last_valid_tick`.
    SafeModeEntered { tick: u64, last_valid_tick: Option<u64> },
    /// Safe mode ended at `tick`; valid commands came back from `first_valid_tick`.
    SafeModeLeft { tick: u64, first_valid_tick: u64 },
    /// A torque sample came from a publisher the plant is not paired with
    /// (its process `pid`, where iceoryx2 knows it): the first of an
    /// intrusion, at `tick`; the samples were counted, never applied.
    Intruder { tick: u64, pid: i32 },
    /// The plant woke `skipped` whole periods late: ticks `tick − skipped`
    /// to `tick − 1` were not run (the robot moved on under the held torque).
    Overrun { tick: u64, skipped: u64 },
}

impl PlantEvent {
    /// The row `plant-events.csv` stores, at `period_ns` per tick.
    pub fn row(&self, period_ns: u64) -> Option<EventRow> {
        let t = |tick: u64| balbot_wire::ns_to_s(tick.saturating_mul(period_ns));
        let (tick, event, related_tick, count) = match *self {
            PlantEvent::Nothing => return None,
            PlantEvent::ClockStarted { clock_start_ns } => (0, "clock-started", None, Some(clock_start_ns)),
            PlantEvent::SafeModeEntered { tick, last_valid_tick } => (tick, "safe-mode-entered", last_valid_tick, None),
            PlantEvent::SafeModeLeft { tick, first_valid_tick } => {
                (tick, "safe-mode-left", Some(first_valid_tick), None)
            }
            PlantEvent::Overrun { tick, skipped } => (tick, "overrun", None, Some(skipped)),
            PlantEvent::Intruder { tick, pid } => (tick, "intruder", None, u64::try_from(pid).ok()),
        };
        Some(EventRow { tick, t_s: t(tick), event: event.to_string(), related_tick, count, session: 0 })
    }
}

/// One line of `plant-events.csv`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct EventRow {
    pub tick: u64,
    /// Plant time of the tick [s].
    pub t_s: f64,
    /// `safe-mode-entered`, `safe-mode-left`, `overrun`, `intruder` or `clock-started`.
    pub event: String,
    /// The last valid command's tick (entered) or the first valid one's (left).
    pub related_tick: Option<u64>,
    /// Ticks skipped (overrun); CLOCK_MONOTONIC of tick 0 [ns] (clock-started);
    /// the intruder's pid (intruder).
    pub count: Option<u64>,
    /// The plant session (0, then 1, 2, ... after restarts; set when merged).
    #[serde(default)]
    pub session: u32,
}

impl EventRow {
    /// The line a person reads (stderr, reports).
    pub fn describe(&self) -> String {
        match (self.event.as_str(), self.related_tick, self.count) {
            ("safe-mode-entered", Some(last), _) => {
                format!("tick {}: safe mode (no valid torque since tick {last})", self.tick)
            }
            ("safe-mode-entered", None, _) => format!("tick {}: safe mode", self.tick),
            ("safe-mode-left", Some(first), _) => {
                format!("tick {}: safe mode ended (valid torques again from tick {first})", self.tick)
            }
            ("overrun", _, Some(n)) => {
                format!(
                    "tick {}: woke {n} period(s) late, skipped ticks {} to {}",
                    self.tick,
                    self.tick - n,
                    self.tick - 1
                )
            }
            ("clock-started", _, _) => "clock started at tick 0".to_string(),
            ("intruder", _, Some(pid)) => {
                format!("tick {}: torque samples from a foreign publisher (pid {pid}): not applied", self.tick)
            }
            ("intruder", _, None) => {
                format!("tick {}: torque samples from a foreign publisher: not applied", self.tick)
            }
            (other, _, _) => format!("tick {}: {other}", self.tick),
        }
    }
}
