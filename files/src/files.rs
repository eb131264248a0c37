//! The files a plant streams during its run, through the record writers:
//! `trajectory.csv`, `plant-events.csv` and `plant-timeline.csv`.

use crate::timeline::{TimelineWriter, TIMELINE_CSV};
use crate::trajectory;
use balbot_core::plant::log::{PlantEvent, TickRecord};
use balbot_model::{Actuation, Model, Push};
use balbot_plant::process::{PlantSinks, EVENT_RING_CAPACITY, TICK_RING_CAPACITY};
use balbot_plant::writers::{EventTeller, Recorder, RunInfo};
use balbot_runtime::sink::{RecordSink, RecordWriter};
use std::fs::File;
use std::io::{self, BufWriter};
use std::path::Path;

/// Timeline cues the ring holds: about five per tick, as many ticks as the tick ring.
const TIMELINE_RING_CAPACITY: usize = 4 * TICK_RING_CAPACITY;

pub const TRAJECTORY_CSV: &str = "trajectory.csv";
pub const EVENTS_CSV: &str = "plant-events.csv";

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
        self.csv.serialize(trajectory::row(r, &self.model, self.form, self.push)).map_err(io::Error::other)
    }

    fn flush(&mut self) -> io::Result<()> {
        self.csv.flush()
    }
}

/// Streams events to `plant-events.csv` and tells them on stderr.
pub struct EventWriter {
    teller: EventTeller,
    period_ns: u64,
    csv: csv::Writer<BufWriter<File>>,
}

impl RecordWriter<PlantEvent> for EventWriter {
    fn write(&mut self, e: &PlantEvent) -> io::Result<()> {
        let Some(row) = e.row(self.period_ns) else { return Ok(()) };
        self.teller.tell(e);
        self.csv.serialize(row).map_err(io::Error::other)
    }

    fn flush(&mut self) -> io::Result<()> {
        self.csv.flush()?;
        self.teller.flush()
    }
}

/// Writes what the simulator plant writes: `trajectory.csv` (with the
/// contact forces the applied torque implies, from the scenario's model),
/// `plant-events.csv` and `plant-timeline.csv` (without the per-tick files
/// when the run does not want them).
#[derive(Debug, Clone, Copy, Default)]
pub struct CsvRecorder;

impl Recorder for CsvRecorder {
    fn sinks(&self, run: &RunInfo, dir: &Path) -> io::Result<PlantSinks> {
        let period_ns = run.timeline.period_ns;
        std::fs::create_dir_all(dir)?;
        let events = EventWriter {
            teller: EventTeller::new(run.program, period_ns),
            period_ns,
            csv: csv_writer(&dir.join(EVENTS_CSV))?,
        };
        let mut sinks = PlantSinks {
            events: RecordSink::spawn("balbot-events", EVENT_RING_CAPACITY, events)?,
            ..PlantSinks::discard()?
        };
        if run.per_tick {
            let s = run.scenario;
            let writer = TrajectoryWriter {
                model: Model::new(s.robot),
                form: s.actuation(),
                push: s.spec.push,
                csv: csv_writer(&dir.join(TRAJECTORY_CSV))?,
            };
            sinks.ticks = RecordSink::spawn("balbot-trajectory", TICK_RING_CAPACITY, writer)?;
            let writer = TimelineWriter::create(&dir.join(TIMELINE_CSV), &run.timeline)?;
            sinks.timeline = RecordSink::spawn("balbot-timeline", TIMELINE_RING_CAPACITY, writer)?;
        }
        Ok(sinks)
    }
}

/// `plant-events.csv` read back.
pub fn read_events(path: &Path) -> Result<Vec<balbot_core::plant::log::EventRow>, csv::Error> {
    csv::Reader::from_path(path)?.deserialize().collect()
}

// The files every plant writes after its loop (balbot-hardware's), so a
// tool that reads a plant's directory finds all its names here.
pub use balbot_plant::output::{
    PlantStatsFile, HISTOGRAM_FILES, JITTER_HGRM, OVERSHOOT_HGRM, REPORT_TXT, ROUND_TRIP_HGRM, STATS_TOML,
};
