//! What the simulated bus carried over a run (`--summary FILE`, TOML): the
//! figures `balbot bench`'s bus budget reads. Every count is over the time
//! the host drove the bus (its first frame to its last): the drives' frames
//! before and after (heartbeats while the adapter starts and after it
//! went) are not its load.

use crate::serve::ServeStats;
use serde::{Deserialize, Serialize};

/// One run's bus, as the simulator saw it.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct BusSummary {
    pub bitrate_bps: u32,
    pub frames_from_host: u64,
    pub frames_to_host: u64,
    /// Host lines the dongle refused (not slcan, or its queue full).
    pub refused: u64,
    /// Frames the bus dropped (every queue slot taken).
    pub dropped: u64,
    /// Frames the bus carried, and for how long [ns].
    pub carried: u64,
    pub busy_ns: u64,
    /// The longest a frame waited for the bus [ns].
    pub max_wait_ns: u64,
    /// The host's frames (torque commands, requests), queued at the dongle
    /// to delivered at a drive: mean and longest [ns].
    pub host_delivery_mean_ns: u64,
    pub host_delivery_max_ns: u64,
    /// The drives' frames (encoder estimates, heartbeats, answers), queued
    /// at the drive to delivered at the dongle [ns].
    pub drive_delivery_mean_ns: u64,
    pub drive_delivery_max_ns: u64,
    /// From the host's first frame to its last [ns].
    pub window_ns: u64,
    /// The simulated robot: physics steps it ran (0: the drives were never
    /// armed), its largest |α| [rad] and how far it got from where it
    /// started [m].
    #[serde(default)]
    pub robot: RobotSummary,
}

/// What the simulated robot did.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct RobotSummary {
    pub physics_steps: u64,
    pub max_abs_alpha_rad: f64,
    pub max_offset_m: f64,
}

impl RobotSummary {
    /// From the trajectory the rig kept.
    pub fn of(rows: &[balbot_files::TrajectoryRow], physics_steps: u64, max_abs_alpha_rad: f64) -> Self {
        let start = rows.first().map_or((0.0, 0.0), |r| (r.x, r.y));
        let max_offset_m = rows.iter().map(|r| (r.x - start.0).hypot(r.y - start.1)).fold(0.0, f64::max);
        Self { physics_steps, max_abs_alpha_rad, max_offset_m }
    }
}

impl BusSummary {
    /// The host's traffic: what the dongle counted and the bus carried from
    /// the host's first frame to its last (all zero when it sent none).
    pub fn of(bitrate_bps: u32, dongle: &ServeStats) -> Self {
        let (Some(first), Some(last)) = (dongle.first_from_host, dongle.last_from_host) else {
            return Self { bitrate_bps, ..Self::default() };
        };
        let c = last.bus.since(&first.bus);
        Self {
            bitrate_bps,
            frames_from_host: dongle.frames_from_host,
            frames_to_host: last.frames_to_host - first.frames_to_host,
            refused: dongle.refused,
            dropped: c.dropped,
            carried: c.carried,
            busy_ns: c.busy_ns,
            max_wait_ns: c.max_wait_ns,
            host_delivery_mean_ns: c.delivery[0].mean_ns(),
            host_delivery_max_ns: c.delivery[0].max_ns,
            drive_delivery_mean_ns: c.delivery[1].mean_ns(),
            drive_delivery_max_ns: c.delivery[1].max_ns,
            window_ns: last.at_ns.saturating_sub(first.at_ns),
            robot: RobotSummary::default(),
        }
    }

    /// The share of the window the bus was busy.
    pub fn load(&self) -> f64 {
        self.busy_ns as f64 / self.window_ns.max(1) as f64
    }

    /// Read a summary the simulator wrote.
    pub fn read(path: &std::path::Path) -> anyhow::Result<Self> {
        use anyhow::Context;
        let text = std::fs::read_to_string(path).with_context(|| format!("reading {}", path.display()))?;
        toml::from_str(&text).with_context(|| format!("{}", path.display()))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_load_is_over_the_window() {
        let s = BusSummary { carried: 4000, busy_ns: 500_000_000, window_ns: 1_000_000_000, ..Default::default() };
        assert_eq!(s.load(), 0.5);
        let back: BusSummary = toml::from_str(&toml::to_string(&s).unwrap()).unwrap();
        assert_eq!(back, s);
    }
}
