//! Where a plant's records go. The loop only pushes plain records into
//! lock-free rings ([`PlantSinks`]); a [`Recorder`] decides which writer
//! threads empty them. That choice is the adapter's: this crate tells the
//! events on stderr and keeps nothing else on disk ([`LogRecorder`]), so an
//! adapter built on it alone needs no file formats; balbot-files'
//! `CsvRecorder` writes `trajectory.csv`, `plant-events.csv` and
//! `plant-timeline.csv`, as the simulator does. Either way the wire can be
//! recorded whole with `balbot record` (MCAP).

use crate::process::{PlantSinks, EVENT_RING_CAPACITY};
use crate::timeline::Header;
use balbot_core::plant::log::PlantEvent;
use balbot_runtime::sink::{RecordSink, RecordWriter};
use std::io::{self, Write};
use std::path::Path;

/// What a recorder knows of the run it records.
#[derive(Debug, Clone)]
pub struct RunInfo<'a> {
    /// The process's name, for messages.
    pub program: &'a str,
    pub scenario: &'a balbot_model::Scenario,
    /// The rules the run's tick core runs under, for its timeline.
    pub timeline: Header,
    /// Whether the per-tick records (trajectory, timeline) are wanted: false
    /// for a service that runs for days (`--no-trajectory`).
    pub per_tick: bool,
}

pub trait Recorder {
    /// The record rings of one run, their writers writing into `dir`.
    fn sinks(&self, run: &RunInfo, dir: &Path) -> io::Result<PlantSinks>;
}

/// Events of a kind told on stderr one by one; after these, every hundredth,
/// so a flapping loop cannot flood a log.
const TOLD_EVENTS: u64 = 10;

/// Tells events on stderr: the first [`TOLD_EVENTS`] of each kind, then
/// every hundredth.
#[derive(Debug, Clone)]
pub struct EventTeller {
    program: String,
    period_ns: u64,
    /// Events seen per kind: overruns, safe-mode transitions.
    seen: [u64; 2],
}

impl EventTeller {
    pub fn new(program: &str, period_ns: u64) -> Self {
        Self { program: program.to_string(), period_ns, seen: [0; 2] }
    }

    /// Tell `e` if it is one to tell.
    pub fn tell(&mut self, e: &PlantEvent) {
        let kind = match e {
            PlantEvent::ClockStarted { .. } | PlantEvent::Nothing => return,
            PlantEvent::Overrun { .. } => 0,
            PlantEvent::SafeModeEntered { .. } | PlantEvent::SafeModeLeft { .. } | PlantEvent::Intruder { .. } => 1,
        };
        self.seen[kind] += 1;
        if self.seen[kind] <= TOLD_EVENTS || self.seen[kind].is_multiple_of(100) {
            if let Some(row) = e.row(self.period_ns) {
                balbot_runtime::tell!("{}: {}", self.program, row.describe());
            }
        }
    }
}

impl RecordWriter<PlantEvent> for EventTeller {
    fn write(&mut self, e: &PlantEvent) -> io::Result<()> {
        self.tell(e);
        Ok(())
    }

    fn flush(&mut self) -> io::Result<()> {
        io::stderr().flush()
    }
}

/// Events on stderr; per-tick records and the timeline are not kept.
#[derive(Debug, Clone, Copy, Default)]
pub struct LogRecorder;

impl Recorder for LogRecorder {
    fn sinks(&self, run: &RunInfo, _dir: &Path) -> io::Result<PlantSinks> {
        let teller = EventTeller::new(run.program, run.timeline.period_ns);
        Ok(PlantSinks {
            events: RecordSink::spawn("balbot-events", EVENT_RING_CAPACITY, teller)?,
            ..PlantSinks::discard()?
        })
    }
}
