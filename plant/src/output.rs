//! What every plant process leaves behind after its loop: its histograms
//! (`.hgrm` to read, `.hdr` to merge), its counters as TOML and a latency
//! table. The streamed records (trajectory, events, timeline) are the
//! [`crate::writers::Recorder`]'s.

use crate::process::{PlantLatency, PlantStats};
use balbot_runtime::latency::{table, write_after_loop, Latency, RunFiles, StatsFile};
use std::io;
use std::path::Path;

/// File names, one per histogram, saying which process and which quantity.
pub const ROUND_TRIP_HGRM: &str = "plant-round-trip.hgrm";
pub const JITTER_HGRM: &str = "plant-jitter.hgrm";
pub const OVERSHOOT_HGRM: &str = "plant-deadline-overshoot.hgrm";
pub const STATS_TOML: &str = "plant-stats.toml";
pub const REPORT_TXT: &str = "plant-report.txt";

/// `plant-stats.toml`: counters, `round_trip`, `jitter` and
/// `deadline_overshoot` percentiles [ns], real-time set-up.
pub type PlantStatsFile = StatsFile<PlantStats>;

/// Each histogram's name in the stats file and its file.
pub const HISTOGRAM_FILES: [(&str, &str); 3] =
    [("round_trip", ROUND_TRIP_HGRM), ("jitter", JITTER_HGRM), ("deadline_overshoot", OVERSHOOT_HGRM)];

/// The histograms with their names and files, in [`HISTOGRAM_FILES`] order.
pub fn histograms(latency: &PlantLatency) -> [(&'static str, &'static str, &Latency); 3] {
    let h = [&latency.round_trip, &latency.jitter, &latency.deadline_overshoot];
    [0, 1, 2].map(|i| (HISTOGRAM_FILES[i].0, HISTOGRAM_FILES[i].1, h[i]))
}

pub fn latency_table(latency: &PlantLatency) -> String {
    table(&[
        ("plant round trip (state publish -> torque receive)", latency.round_trip.percentiles()),
        ("plant period jitter (wake - scheduled)", latency.jitter.percentiles()),
        ("plant deadline overshoot (wake - unanswered deadline)", latency.deadline_overshoot.percentiles()),
    ])
}

/// Histograms, counters and the latency table, after the loop.
pub fn write_all(dir: &Path, stats: &PlantStats, latency: &PlantLatency, rt: &str) -> io::Result<()> {
    let files = RunFiles { stats_toml: STATS_TOML, report_txt: REPORT_TXT };
    write_after_loop(dir, files, rt, stats.clone(), &histograms(latency), &latency_table(latency))
}
