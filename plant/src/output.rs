//! What the plant process leaves behind: trajectory.csv, its histograms as
//! `.hgrm`, its counters as TOML and a latency table. Written after the loop.

use crate::process::{PlantLatency, PlantStats, TickRecord};
use crate::trajectory::{write_csv, TrajectoryRow};
use balbot_interfaces::latency::{table, StatsFile};
use balbot_interfaces::{Actuation, Model};
use nalgebra::Vector2;
use std::io;
use std::path::Path;

/// File names, one per histogram, saying which process and which quantity.
pub const ROUND_TRIP_HGRM: &str = "plant-round-trip.hgrm";
pub const JITTER_HGRM: &str = "plant-jitter.hgrm";
pub const STATS_TOML: &str = "plant-stats.toml";
pub const REPORT_TXT: &str = "plant-report.txt";
pub const TRAJECTORY_CSV: &str = "trajectory.csv";

/// Rows with contact forces, from the tick records.
pub fn trajectory(model: &Model, form: Actuation, records: &[TickRecord]) -> Vec<TrajectoryRow> {
    records
        .iter()
        .map(|r| TrajectoryRow::new(model, form, r.t_s, &r.state, &Vector2::from(r.tau_nm), r.trace))
        .collect()
}

/// `plant-stats.toml`: counters, `round_trip` and `jitter` percentiles [ns], real-time set-up.
pub type PlantStatsFile = StatsFile<PlantStats>;

pub fn latency_table(latency: &PlantLatency) -> String {
    table(&[
        ("plant round trip (state publish -> torque receive)", latency.round_trip.percentiles()),
        ("plant period jitter (wake - scheduled)", latency.jitter.percentiles()),
    ])
}

pub fn write_all(
    dir: &Path,
    rows: &[TrajectoryRow],
    stats: &PlantStats,
    latency: &PlantLatency,
    rt: &str,
) -> io::Result<()> {
    std::fs::create_dir_all(dir)?;
    write_csv(&dir.join(TRAJECTORY_CSV), rows).map_err(io::Error::other)?;
    latency.round_trip.write_hgrm(&dir.join(ROUND_TRIP_HGRM))?;
    latency.jitter.write_hgrm(&dir.join(JITTER_HGRM))?;
    PlantStatsFile::new(rt, stats.clone(), &[("round_trip", &latency.round_trip), ("jitter", &latency.jitter)])
        .write(&dir.join(STATS_TOML))?;
    std::fs::write(dir.join(REPORT_TXT), latency_table(latency))?;
    Ok(())
}
