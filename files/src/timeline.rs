//! `plant-timeline.csv`, a run's timeline on disk (the cues of
//! [`balbot_plant::timeline`]): `#` header lines (format, scenario, the
//! rules as JSON), then one row per cue, closed by an `end` row.

use balbot_plant::timeline::{Cue, Header};
use balbot_runtime::sink::RecordWriter;
use serde::{Deserialize, Serialize};
use std::fs::File;
use std::io::{self, BufRead, BufReader, BufWriter, Write};
use std::path::Path;

pub const TIMELINE_CSV: &str = "plant-timeline.csv";
/// The first header line: the format and its version.
const FORMAT: &str = "# balbot plant timeline v1";

/// A cue as a CSV row.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
struct Row<'a> {
    cue: &'a str,
    now_ns: u64,
    seq: u64,
    publish_time_ns: u64,
    receive_time_ns: u64,
    flags: u32,
}

/// A cue's row (none for `Nothing`).
fn row_of(cue: &Cue) -> Option<Row<'static>> {
    let r = |cue, now_ns| Row { cue, now_ns, ..Row::default() };
    Some(match *cue {
        Cue::Nothing => return None,
        Cue::Start { now_ns } => r("start", now_ns),
        Cue::TickDue { now_ns, stop } => Row { flags: u32::from(stop), ..r("tick", now_ns) },
        Cue::Torque { now_ns, seq, publish_time_ns, receive_time_ns, flags } => {
            Row { cue: "torque", now_ns, seq, publish_time_ns, receive_time_ns, flags }
        }
        Cue::Published { now_ns } => r("published", now_ns),
        // The intruder's pid in the seq column.
        Cue::Intruder { pid } => Row { seq: u64::try_from(pid).unwrap_or(0), ..r("intruder", 0) },
        Cue::Decide { now_ns } => r("decide", now_ns),
        Cue::Rearm => r("rearm", 0),
        Cue::Finish { now_ns } => r("finish", now_ns),
        Cue::End => r("end", 0),
    })
}

/// The cue a row names (none for an unknown one).
fn cue_of(row: &Row) -> Option<Cue> {
    let now_ns = row.now_ns;
    Some(match row.cue {
        "start" => Cue::Start { now_ns },
        "tick" => Cue::TickDue { now_ns, stop: row.flags != 0 },
        "torque" => Cue::Torque {
            now_ns,
            seq: row.seq,
            publish_time_ns: row.publish_time_ns,
            receive_time_ns: row.receive_time_ns,
            flags: row.flags,
        },
        "published" => Cue::Published { now_ns },
        "intruder" => Cue::Intruder { pid: i32::try_from(row.seq).unwrap_or(0) },
        "decide" => Cue::Decide { now_ns },
        "rearm" => Cue::Rearm,
        "finish" => Cue::Finish { now_ns },
        "end" => Cue::End,
        _ => return None,
    })
}

/// Writes cues to `plant-timeline.csv` (the record writer thread).
pub struct TimelineWriter {
    csv: csv::Writer<BufWriter<File>>,
}

impl TimelineWriter {
    pub fn create(path: &Path, header: &Header) -> io::Result<Self> {
        let mut file = BufWriter::new(
            File::create(path).map_err(|e| io::Error::new(e.kind(), format!("{}: {e}", path.display())))?,
        );
        writeln!(file, "{FORMAT}")?;
        writeln!(file, "# {}", serde_json::to_string(header).map_err(io::Error::other)?)?;
        Ok(Self { csv: csv::Writer::from_writer(file) })
    }
}

impl RecordWriter<Cue> for TimelineWriter {
    fn write(&mut self, cue: &Cue) -> io::Result<()> {
        match row_of(cue) {
            Some(row) => self.csv.serialize(row).map_err(io::Error::other),
            None => Ok(()),
        }
    }

    fn flush(&mut self) -> io::Result<()> {
        self.csv.flush()
    }
}

/// Why a timeline cannot be replayed.
#[derive(Debug, thiserror::Error)]
pub enum TimelineError {
    #[error("{path}: {source}")]
    Io { path: String, source: io::Error },
    #[error("{path}: not a balbot plant timeline (its first line is not `{FORMAT}`)")]
    Format { path: String },
    #[error("{path}: line {line}: {reason}")]
    Row { path: String, line: u64, reason: String },
    #[error("{path}: truncated: no `end` row (the run died, or its writer dropped cues)")]
    Truncated { path: String },
}

/// A timeline read back whole.
#[derive(Debug, Clone)]
pub struct Timeline {
    pub header: Header,
    pub cues: Vec<Cue>,
}

/// Read `path`; a file without its `end` row is refused.
pub fn read(path: &Path) -> Result<Timeline, TimelineError> {
    let name = path.display().to_string();
    let io_err = |source| TimelineError::Io { path: name.clone(), source };
    let mut reader = BufReader::new(File::open(path).map_err(io_err)?);
    let mut line = String::new();
    reader.read_line(&mut line).map_err(io_err)?;
    if line.trim_end() != FORMAT {
        return Err(TimelineError::Format { path: name });
    }
    line.clear();
    reader.read_line(&mut line).map_err(io_err)?;
    let header: Header =
        line.strip_prefix("# ").ok_or_else(|| TimelineError::Format { path: name.clone() }).and_then(|json| {
            serde_json::from_str(json.trim_end()).map_err(|e| TimelineError::Row {
                path: name.clone(),
                line: 2,
                reason: format!("header: {e}"),
            })
        })?;
    let mut csv = csv::ReaderBuilder::new().flexible(true).from_reader(reader);
    let mut cues = Vec::new();
    let mut records = csv.records().enumerate().peekable();
    while let Some((i, record)) = records.next() {
        let line = i as u64 + 4;
        let parsed = record.map_err(|e| e.to_string()).and_then(|r| {
            let row: Row = r.deserialize(None).map_err(|e| e.to_string())?;
            cue_of(&row).ok_or_else(|| format!("unknown cue `{}`", row.cue))
        });
        match parsed {
            Ok(cue) => cues.push(cue),
            // A row cut short at the end of the file: the file is.
            Err(_) if records.peek().is_none() => return Err(TimelineError::Truncated { path: name }),
            Err(reason) => return Err(TimelineError::Row { path: name.clone(), line, reason }),
        }
    }
    if cues.last() != Some(&Cue::End) {
        return Err(TimelineError::Truncated { path: name });
    }
    cues.pop();
    Ok(Timeline { header, cues })
}

#[cfg(test)]
mod tests {
    use super::*;
    use balbot_core::plant::tick::TickConfig;
    use balbot_model::ApplyMode;

    fn header() -> Header {
        let tick = TickConfig {
            period_ns: 1_000_000,
            ticks: Some(10),
            apply: ApplyMode::NextTick,
            deadline_ns: 500_000,
            apply_margin_ns: 20_000,
            lockstep: false,
            fall_limit_rad: 1.5,
            watchdog: Default::default(),
            command_limit_nm: Some(0.38),
        };
        Header { scenario: "s".into(), period_ns: 1_000_000, tick }
    }

    #[test]
    fn cues_round_trip_and_a_file_without_its_end_is_truncated() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join(TIMELINE_CSV);
        let cues = [
            Cue::Start { now_ns: 5 },
            Cue::TickDue { now_ns: 7, stop: true },
            Cue::Torque { now_ns: 9, seq: 3, publish_time_ns: 8, receive_time_ns: 6, flags: 0x10 },
            Cue::Published { now_ns: 11 },
            Cue::Decide { now_ns: 12 },
            Cue::Rearm,
            Cue::Intruder { pid: 4242 },
            Cue::Finish { now_ns: 13 },
        ];
        let mut w = TimelineWriter::create(&path, &header()).unwrap();
        for c in cues {
            w.write(&c).unwrap();
        }
        w.flush().unwrap();
        assert!(matches!(read(&path), Err(TimelineError::Truncated { .. })));
        w.write(&Cue::End).unwrap();
        w.flush().unwrap();
        let t = read(&path).unwrap();
        assert_eq!(t.header, header());
        assert_eq!(t.cues, cues);
        std::fs::write(&path, "x\n").unwrap();
        assert!(matches!(read(&path), Err(TimelineError::Format { .. })));
    }
}
