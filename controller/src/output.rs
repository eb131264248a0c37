//! What the controller process leaves behind: its histograms as `.hgrm`, its
//! counters as TOML and a latency table. Written after the loop.

use crate::process::{ControllerLatency, ControllerStats};
use balbot_interfaces::latency::{table, StatsFile};
use std::io;
use std::path::Path;

pub const COMPUTE_HGRM: &str = "controller-compute.hgrm";
pub const RECEIVE_TO_PUBLISH_HGRM: &str = "controller-receive-to-publish.hgrm";
pub const TRANSPORT_HGRM: &str = "controller-transport.hgrm";
pub const STATS_TOML: &str = "controller-stats.toml";
pub const REPORT_TXT: &str = "controller-report.txt";

/// `controller-stats.toml`: counters, `compute`, `receive_to_publish` and
/// `transport` percentiles [ns], real-time set-up.
pub type ControllerStatsFile = StatsFile<ControllerStats>;

pub fn latency_table(latency: &ControllerLatency) -> String {
    table(&[
        ("controller compute (law step)", latency.compute.percentiles()),
        ("controller receive -> publish", latency.receive_to_publish.percentiles()),
        ("state transport (plant publish -> controller receive)", latency.transport.percentiles()),
    ])
}

pub fn write_all(dir: &Path, stats: &ControllerStats, latency: &ControllerLatency, rt: &str) -> io::Result<()> {
    std::fs::create_dir_all(dir)?;
    latency.compute.write_hgrm(&dir.join(COMPUTE_HGRM))?;
    latency.receive_to_publish.write_hgrm(&dir.join(RECEIVE_TO_PUBLISH_HGRM))?;
    latency.transport.write_hgrm(&dir.join(TRANSPORT_HGRM))?;
    ControllerStatsFile::new(
        rt,
        stats.clone(),
        &[
            ("compute", &latency.compute),
            ("receive_to_publish", &latency.receive_to_publish),
            ("transport", &latency.transport),
        ],
    )
    .write(&dir.join(STATS_TOML))?;
    std::fs::write(dir.join(REPORT_TXT), latency_table(latency))?;
    Ok(())
}
