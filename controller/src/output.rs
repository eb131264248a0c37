//! What the controller process leaves behind: its histograms as `.hgrm`, its
//! counters as TOML and a latency table. Written after the loop.

use crate::process::{ControllerLatency, ControllerStats};
use balbot_interfaces::latency::{table, Percentiles};
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::io;
use std::path::Path;

pub const COMPUTE_HGRM: &str = "controller-compute.hgrm";
pub const RECEIVE_TO_PUBLISH_HGRM: &str = "controller-receive-to-publish.hgrm";
pub const TRANSPORT_HGRM: &str = "controller-transport.hgrm";
pub const STATS_TOML: &str = "controller-stats.toml";
pub const REPORT_TXT: &str = "controller-report.txt";

/// `controller-stats.toml`: counters, percentiles [ns] and the real-time set-up.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ControllerStatsFile {
    pub realtime: String,
    pub stats: ControllerStats,
    /// `compute`, `receive_to_publish`, `transport`.
    pub latency: BTreeMap<String, Percentiles>,
}

impl ControllerStatsFile {
    pub fn read(path: &Path) -> io::Result<Self> {
        toml::from_str(&std::fs::read_to_string(path)?).map_err(io::Error::other)
    }
}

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
    let file = ControllerStatsFile {
        realtime: rt.to_string(),
        stats: stats.clone(),
        latency: BTreeMap::from([
            ("compute".to_string(), latency.compute.percentiles()),
            ("receive_to_publish".to_string(), latency.receive_to_publish.percentiles()),
            ("transport".to_string(), latency.transport.percentiles()),
        ]),
    };
    std::fs::write(dir.join(STATS_TOML), toml::to_string(&file).map_err(io::Error::other)?)?;
    std::fs::write(dir.join(REPORT_TXT), latency_table(latency))?;
    Ok(())
}
