//! The controller's own inputs, beside the plant's timeline: each motion
//! command, each operator's stop and each intrusion its driver gave the
//! tick core, with the state it came before. The plant's timeline holds
//! the states and their times; this holds what only the controller saw, so `balbot sim
//! --timeline` re-runs a run that was driven live and stopped by an
//! operator exactly. Written as `controller-timeline.csv` by a writer
//! thread (the loop only pushes to a ring), closed by an `end` row.

use balbot_runtime::sink::{RecordSink, RecordWriter};
use balbot_wire::MotionCommand;
use std::fs::File;
use std::io::{self, BufRead, BufReader, BufWriter, Write};
use std::path::Path;

pub const TIMELINE_CSV: &str = "controller-timeline.csv";
/// The first line: the format and its version.
const FORMAT: &str = "# balbot controller timeline v2";
const COLUMNS: &str =
    "cue,before_seq,origin,seq,publish_time_ns,start_plant_time_ns,mode,flags,v_m_s,omega_rad_s,x_m,y_m,theta_rad,pid,count";

/// One input to the controller's tick core, given before it took the
/// state `before_seq`.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub enum ControllerCue {
    #[default]
    Nothing,
    /// A motion command from publisher `origin`.
    Command { before_seq: u64, origin: u128, command: MotionCommand },
    /// The operator's stop; `commander` the command publisher it revoked.
    Stop { before_seq: u64, commander: Option<u128> },
    /// `count` states from publishers the pairing rule refused, the first
    /// from process `pid` (0 unknown); `before_seq` u64::MAX: after the
    /// last state.
    Intruders { before_seq: u64, pid: i32, count: u64 },
    /// The run ended and every cue before it was written.
    End,
}

impl ControllerCue {
    /// The state this cue came before (None for `Nothing` and `End`).
    pub fn before_seq(&self) -> Option<u64> {
        match *self {
            ControllerCue::Command { before_seq, .. }
            | ControllerCue::Stop { before_seq, .. }
            | ControllerCue::Intruders { before_seq, .. } => Some(before_seq),
            ControllerCue::Nothing | ControllerCue::End => None,
        }
    }
}

/// Start the writer thread of `path`; call before the loop's real-time
/// set-up (the thread must not inherit it).
pub fn sink(path: &Path) -> io::Result<RecordSink<ControllerCue>> {
    RecordSink::spawn("ctl-timeline", CAPACITY, TimelineWriter::create(path)?)
}

/// Cues the ring holds between two drains: commands come at most a few
/// hundred a second.
const CAPACITY: usize = 4096;

/// Writes cues as CSV rows (the record writer thread).
pub struct TimelineWriter {
    file: BufWriter<File>,
}

impl TimelineWriter {
    pub fn create(path: &Path) -> io::Result<Self> {
        let mut file = BufWriter::new(
            File::create(path).map_err(|e| io::Error::new(e.kind(), format!("{}: {e}", path.display())))?,
        );
        writeln!(file, "{FORMAT}")?;
        writeln!(file, "{COLUMNS}")?;
        Ok(Self { file })
    }
}

impl RecordWriter<ControllerCue> for TimelineWriter {
    fn write(&mut self, cue: &ControllerCue) -> io::Result<()> {
        // f64's Display is the shortest text that reads back to the same bits.
        match *cue {
            ControllerCue::Nothing => Ok(()),
            ControllerCue::Command { before_seq, origin, command: c } => writeln!(
                self.file,
                "command,{before_seq},{origin},{},{},{},{},{},{},{},{},{},{},,",
                c.seq,
                c.publish_time_ns,
                c.start_plant_time_ns,
                c.mode,
                c.flags,
                c.v_m_s,
                c.omega_rad_s,
                c.x_m,
                c.y_m,
                c.theta_rad
            ),
            ControllerCue::Stop { before_seq, commander } => {
                let commander = commander.map_or(String::new(), |c| c.to_string());
                writeln!(self.file, "stop,{before_seq},{commander},,,,,,,,,,,,")
            }
            ControllerCue::Intruders { before_seq, pid, count } => {
                writeln!(self.file, "intruders,{before_seq},,,,,,,,,,,,{pid},{count}")
            }
            ControllerCue::End => writeln!(self.file, "end,,,,,,,,,,,,,,"),
        }
    }

    fn flush(&mut self) -> io::Result<()> {
        self.file.flush()
    }
}

/// Why a controller timeline cannot be read.
#[derive(Debug, thiserror::Error)]
pub enum TimelineError {
    #[error("{path}: {source}")]
    Io { path: String, source: io::Error },
    #[error("{path}: not a balbot controller timeline (its first line is not `{FORMAT}`)")]
    Format { path: String },
    #[error("{path}: line {line}: {reason}")]
    Row { path: String, line: usize, reason: String },
    #[error("{path}: truncated: no `end` row (the controller died, or its writer dropped cues)")]
    Truncated { path: String },
}

/// Read `path` whole; a file without its `end` row is refused.
pub fn read(path: &Path) -> Result<Vec<ControllerCue>, TimelineError> {
    let name = path.display().to_string();
    let file = File::open(path).map_err(|source| TimelineError::Io { path: name.clone(), source })?;
    let mut cues = Vec::new();
    for (i, line) in BufReader::new(file).lines().enumerate() {
        let line = line.map_err(|source| TimelineError::Io { path: name.clone(), source })?;
        match i {
            0 if line == FORMAT => {}
            1 if line == COLUMNS => {}
            0 | 1 => return Err(TimelineError::Format { path: name }),
            _ => match parse(&line) {
                Ok(ControllerCue::End) => return Ok(cues),
                Ok(cue) => cues.push(cue),
                Err(reason) => return Err(TimelineError::Row { path: name, line: i + 1, reason }),
            },
        }
    }
    Err(TimelineError::Truncated { path: name })
}

/// One row's cue, or what is wrong with it.
fn parse(line: &str) -> Result<ControllerCue, String> {
    let f: Vec<&str> = line.split(',').collect();
    if f.len() != COLUMNS.split(',').count() {
        return Err(format!("{} fields, not {}", f.len(), COLUMNS.split(',').count()));
    }
    fn num<T: std::str::FromStr>(f: &[&str], i: usize) -> Result<T, String> {
        let name = COLUMNS.split(',').nth(i).unwrap_or("?");
        f[i].parse().map_err(|_| format!("{name} `{}` is not a number", f[i]))
    }
    match f[0] {
        "command" => Ok(ControllerCue::Command {
            before_seq: num(&f, 1)?,
            origin: num(&f, 2)?,
            command: MotionCommand {
                seq: num(&f, 3)?,
                publish_time_ns: num(&f, 4)?,
                start_plant_time_ns: num(&f, 5)?,
                mode: num(&f, 6)?,
                flags: num(&f, 7)?,
                v_m_s: num(&f, 8)?,
                omega_rad_s: num(&f, 9)?,
                x_m: num(&f, 10)?,
                y_m: num(&f, 11)?,
                theta_rad: num(&f, 12)?,
            },
        }),
        "stop" => Ok(ControllerCue::Stop {
            before_seq: num(&f, 1)?,
            commander: if f[2].is_empty() { None } else { Some(num(&f, 2)?) },
        }),
        "intruders" => Ok(ControllerCue::Intruders { before_seq: num(&f, 1)?, pid: num(&f, 13)?, count: num(&f, 14)? }),
        "end" => Ok(ControllerCue::End),
        other => Err(format!("unknown cue `{other}`")),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cues_read_back_to_the_bit() {
        let dir = std::env::temp_dir().join(format!("ctl-timeline-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join(TIMELINE_CSV);
        let command = MotionCommand {
            seq: 7,
            publish_time_ns: 123_456_789,
            start_plant_time_ns: 0,
            mode: 1,
            flags: 2,
            v_m_s: 0.1 + 0.2,
            omega_rad_s: -1.0 / 3.0,
            x_m: f64::MIN_POSITIVE,
            y_m: 1e300,
            theta_rad: -0.0,
        };
        let cues = [
            ControllerCue::Command { before_seq: 10, origin: u128::MAX - 1, command },
            ControllerCue::Stop { before_seq: 11, commander: Some(42) },
            ControllerCue::Stop { before_seq: 12, commander: None },
            ControllerCue::Intruders { before_seq: 13, pid: 4321, count: 60 },
            ControllerCue::Intruders { before_seq: u64::MAX, pid: 0, count: 1 },
        ];
        let mut w = TimelineWriter::create(&path).unwrap();
        for c in cues.iter().chain([&ControllerCue::End]) {
            w.write(c).unwrap();
        }
        w.flush().unwrap();
        let back = read(&path).unwrap();
        assert_eq!(back, cues);
        let ControllerCue::Command { command: c, .. } = back[0] else { panic!("{back:?}") };
        assert_eq!(c.v_m_s.to_bits(), command.v_m_s.to_bits());
        assert_eq!(c.theta_rad.to_bits(), (-0.0f64).to_bits());
        // Without its end row the file is refused as truncated.
        let text = std::fs::read_to_string(&path).unwrap();
        std::fs::write(&path, text.trim_end().rsplit_once('\n').unwrap().0).unwrap();
        assert!(matches!(read(&path), Err(TimelineError::Truncated { .. })));
        std::fs::write(&path, "command,1\n").unwrap();
        assert!(matches!(read(&path), Err(TimelineError::Format { .. })));
        let _ = std::fs::remove_dir_all(&dir);
    }
}
