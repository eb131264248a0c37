//! What the controller process leaves behind: its messages, printed by the
//! event writer as they happen; its histograms (`.hgrm` to read, `.hdr` to
//! merge), its counters as TOML and a latency table, written after the loop.

use crate::process::{ControllerEvent, ControllerLatency, ControllerStats, EVENT_RING_CAPACITY};
use balbot_runtime::latency::{table, write_after_loop, Latency, RunFiles, StatsFile};
use balbot_runtime::sink::{RecordSink, RecordWriter};
use std::io::{self, Write};
use std::path::Path;

pub const COMPUTE_HGRM: &str = "controller-compute.hgrm";
pub const RECEIVE_TO_PUBLISH_HGRM: &str = "controller-receive-to-publish.hgrm";
pub const TRANSPORT_HGRM: &str = "controller-transport.hgrm";
pub const STATS_TOML: &str = "controller-stats.toml";
pub const REPORT_TXT: &str = "controller-report.txt";

/// `controller-stats.toml`: counters, `compute`, `receive_to_publish` and
/// `transport` percentiles [ns], real-time set-up.
pub type ControllerStatsFile = StatsFile<ControllerStats>;

/// Each histogram's name in the stats file and its file.
pub const HISTOGRAM_FILES: [(&str, &str); 3] =
    [("compute", COMPUTE_HGRM), ("receive_to_publish", RECEIVE_TO_PUBLISH_HGRM), ("transport", TRANSPORT_HGRM)];

/// The histograms with their names and files, in [`HISTOGRAM_FILES`] order.
pub fn histograms(latency: &ControllerLatency) -> [(&'static str, &'static str, &Latency); 3] {
    let h = [&latency.compute, &latency.receive_to_publish, &latency.transport];
    [0, 1, 2].map(|i| (HISTOGRAM_FILES[i].0, HISTOGRAM_FILES[i].1, h[i]))
}

/// Prints the controller's messages on stderr, off the loop.
pub struct EventPrinter {
    pub program: String,
}

impl RecordWriter<ControllerEvent> for EventPrinter {
    fn write(&mut self, e: &ControllerEvent) -> io::Result<()> {
        if let Some(line) = e.describe() {
            balbot_runtime::tell!("{}: {line}", self.program);
        }
        Ok(())
    }

    fn flush(&mut self) -> io::Result<()> {
        io::stderr().flush()
    }
}

/// The event ring and its printer.
pub fn event_sink(program: &str) -> io::Result<RecordSink<ControllerEvent>> {
    RecordSink::spawn("balbot-messages", EVENT_RING_CAPACITY, EventPrinter { program: program.to_string() })
}

pub fn latency_table(latency: &ControllerLatency) -> String {
    table(&[
        ("controller compute (law step)", latency.compute.percentiles()),
        ("controller receive -> publish", latency.receive_to_publish.percentiles()),
        ("state transport (plant publish -> controller receive)", latency.transport.percentiles()),
    ])
}

pub fn write_all(dir: &Path, stats: &ControllerStats, latency: &ControllerLatency, rt: &str) -> io::Result<()> {
    let files = RunFiles { stats_toml: STATS_TOML, report_txt: REPORT_TXT };
    write_after_loop(dir, files, rt, stats.clone(), &histograms(latency), &latency_table(latency))
}
