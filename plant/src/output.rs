//! What the plant process leaves behind: `trajectory.csv` and
//! `plant-events.csv`, streamed during the run by the record writers; its
//! histograms (`.hgrm` to read, `.hdr` to merge), its counters as TOML and a
//! latency table, written after the loop.

use crate::process::{PlantLatency, PlantSinks, PlantStats, EVENT_RING_CAPACITY, TICK_RING_CAPACITY};
use crate::records::{PlantEvent, TickRecord};
use crate::timeline::{Header, TimelineWriter, TIMELINE_CSV};
use balbot_model::{Actuation, Model, Push};
use balbot_runtime::latency::{table, Latency, StatsFile};
use balbot_runtime::record::{RecordSink, RecordWriter};
use std::fs::File;
use std::io::{self, BufWriter, Write};
use std::path::Path;

/// Timeline cues the ring holds: about five per tick, as many ticks as the tick ring.
const TIMELINE_RING_CAPACITY: usize = 4 * TICK_RING_CAPACITY;

/// File names, one per histogram, saying which process and which quantity.
pub const ROUND_TRIP_HGRM: &str = "plant-round-trip.hgrm";
pub const JITTER_HGRM: &str = "plant-jitter.hgrm";
pub const OVERSHOOT_HGRM: &str = "plant-deadline-overshoot.hgrm";
pub const STATS_TOML: &str = "plant-stats.toml";
pub const REPORT_TXT: &str = "plant-report.txt";
pub const TRAJECTORY_CSV: &str = "trajectory.csv";
pub const EVENTS_CSV: &str = "plant-events.csv";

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

fn csv_writer(path: &Path) -> io::Result<csv::Writer<BufWriter<File>>> {
    let file = File::create(path).map_err(|e| io::Error::new(e.kind(), format!("{}: {e}", path.display())))?;
    Ok(csv::Writer::from_writer(BufWriter::new(file)))
}

/// Streams tick records to `trajectory.csv`, with the contact forces the
/// applied torque implies (computed here, off the tick).
pub struct TrajectoryWriter {
    model: Model,
    form: Actuation,
    push: Option<Push>,
    csv: csv::Writer<BufWriter<File>>,
}

impl RecordWriter<TickRecord> for TrajectoryWriter {
    fn write(&mut self, r: &TickRecord) -> io::Result<()> {
        self.csv.serialize(r.row(&self.model, self.form, self.push)).map_err(io::Error::other)
    }

    fn flush(&mut self) -> io::Result<()> {
        self.csv.flush()
    }
}

/// Events of a kind told on stderr one by one; after these, every hundredth
/// (the file lists them all), so a flapping loop cannot flood a log.
const TOLD_EVENTS: u64 = 10;

/// Streams events to `plant-events.csv` and tells them on stderr.
pub struct EventWriter {
    program: String,
    period_ns: u64,
    csv: csv::Writer<BufWriter<File>>,
    /// Events seen per kind: overruns, safe-mode transitions.
    seen: [u64; 2],
}

impl RecordWriter<PlantEvent> for EventWriter {
    fn write(&mut self, e: &PlantEvent) -> io::Result<()> {
        let Some(row) = e.row(self.period_ns) else { return Ok(()) };
        let kind = match e {
            PlantEvent::ClockStarted { .. } | PlantEvent::Nothing => None,
            PlantEvent::Overrun { .. } => Some(0),
            PlantEvent::SafeModeEntered { .. } | PlantEvent::SafeModeLeft { .. } => Some(1),
        };
        let tell = kind.is_some_and(|k| {
            self.seen[k] += 1;
            self.seen[k] <= TOLD_EVENTS || self.seen[k].is_multiple_of(100)
        });
        if tell {
            eprintln!("{}: {}", self.program, row.describe());
        }
        self.csv.serialize(row).map_err(io::Error::other)
    }

    fn flush(&mut self) -> io::Result<()> {
        self.csv.flush()?;
        io::stderr().flush()
    }
}

/// Record rings whose writers stream into `dir` (without `trajectory.csv`
/// when `trajectory` is false).
pub fn sinks_to_dir(
    dir: &Path,
    model: Model,
    form: Actuation,
    push: Option<Push>,
    program: &str,
    timeline: &Header,
    trajectory: bool,
) -> io::Result<PlantSinks> {
    let period_ns = timeline.period_ns;
    std::fs::create_dir_all(dir)?;
    let events =
        EventWriter { program: program.to_string(), period_ns, csv: csv_writer(&dir.join(EVENTS_CSV))?, seen: [0; 2] };
    let ticks = if trajectory {
        let writer = TrajectoryWriter { model, form, push, csv: csv_writer(&dir.join(TRAJECTORY_CSV))? };
        RecordSink::spawn("balbot-trajectory", TICK_RING_CAPACITY, writer)?
    } else {
        RecordSink::discard(TICK_RING_CAPACITY)?
    };
    Ok(PlantSinks {
        ticks,
        events: RecordSink::spawn("balbot-events", EVENT_RING_CAPACITY, events)?,
        stats: RecordSink::discard(64)?,
        timeline: if trajectory {
            let writer = TimelineWriter::create(&dir.join(TIMELINE_CSV), timeline)?;
            RecordSink::spawn("balbot-timeline", TIMELINE_RING_CAPACITY, writer)?
        } else {
            RecordSink::discard(64)?
        },
    })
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
    std::fs::create_dir_all(dir)?;
    let hists = histograms(latency);
    for (_, file, hist) in &hists {
        hist.write_hgrm(&dir.join(file))?;
        hist.write_hdr(&dir.join(file).with_extension("hdr"))?;
    }
    let named: Vec<(&str, &Latency)> = hists.iter().map(|(n, _, h)| (*n, *h)).collect();
    PlantStatsFile::new(rt, stats.clone(), &named).write(&dir.join(STATS_TOML))?;
    std::fs::write(dir.join(REPORT_TXT), latency_table(latency))?;
    Ok(())
}

/// `plant-events.csv` read back.
pub fn read_events(path: &Path) -> Result<Vec<crate::records::EventRow>, csv::Error> {
    csv::Reader::from_path(path)?.deserialize().collect()
}
