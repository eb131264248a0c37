//! Reading a balbot recording back: its metadata and its samples, in file
//! order. A file cut short (a recorder killed mid-run) reads up to its
//! last complete chunk when asked to be lenient, and is refused otherwise.

use super::{schema, COMMAND_TOPIC, RUN_METADATA, STATE_TOPIC, TORQUE_TOPIC};
use balbot_wire::{StateSample, TorqueCommand};
use mcap::read::{LinearReader, MessageStream, Options};
use mcap::records::Record;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

#[derive(Debug, thiserror::Error)]
pub enum ReadError {
    #[error("{0}: {1}")]
    Io(PathBuf, std::io::Error),
    #[error("{0}: not an MCAP file ({1})")]
    NotMcap(PathBuf, String),
    #[error(
        "{0}: truncated after {1} message(s) ({2}): the recorder did not close it (killed?); \
         `balbot replay --lenient` reads it up to its last complete chunk"
    )]
    Truncated(PathBuf, usize, String),
    #[error("{0}: recorded with balbot wire {1}, this build speaks wire {2}: replay it with a matching build")]
    WireVersion(PathBuf, String, u32),
    #[error("{0}: no `{RUN_METADATA}` metadata: not a balbot recording")]
    NotBalbot(PathBuf),
    #[error("{0}: message {1} on {2}: {3}")]
    BadMessage(PathBuf, usize, String, String),
}

/// A recording's content.
#[derive(Debug, Clone, Default)]
pub struct Recording {
    pub metadata: BTreeMap<String, String>,
    pub states: Vec<StateSample>,
    pub torques: Vec<TorqueCommand>,
    pub commands: usize,
    /// The file ended before its summary (read leniently up to there).
    pub truncated: bool,
}

fn metadata(path: &Path, buf: &[u8]) -> Result<BTreeMap<String, String>, ReadError> {
    let reader = LinearReader::new_with_options(buf, Options::IgnoreEndMagic.into())
        .map_err(|e| ReadError::NotMcap(path.to_path_buf(), e.to_string()))?;
    for record in reader {
        match record {
            Ok(Record::Metadata(m)) if m.name == RUN_METADATA => return Ok(m.metadata),
            Ok(_) => {}
            Err(_) => break,
        }
    }
    Err(ReadError::NotBalbot(path.to_path_buf()))
}

/// Read `path`; `lenient` accepts a file cut short.
pub fn read(path: &Path, lenient: bool) -> Result<Recording, ReadError> {
    let buf = std::fs::read(path).map_err(|e| ReadError::Io(path.to_path_buf(), e))?;
    if !buf.starts_with(mcap::MAGIC) {
        return Err(ReadError::NotMcap(path.to_path_buf(), "no MCAP magic at its start".to_string()));
    }
    let meta = metadata(path, &buf)?;
    let ours = balbot_wire::WIRE_VERSION;
    match meta.get("wire_version") {
        Some(v) if *v == ours.to_string() => {}
        other => {
            return Err(ReadError::WireVersion(path.to_path_buf(), other.cloned().unwrap_or("?".into()), ours));
        }
    }
    let stream = MessageStream::new_with_options(&buf, Options::IgnoreEndMagic.into())
        .map_err(|e| ReadError::NotMcap(path.to_path_buf(), e.to_string()))?;
    let mut rec = Recording { metadata: meta, ..Recording::default() };
    let complete = buf.ends_with(mcap::MAGIC);
    for (i, message) in stream.enumerate() {
        let m = match message {
            Ok(m) => m,
            Err(e) if lenient => {
                rec.truncated = true;
                let _ = e;
                break;
            }
            Err(e) => return Err(ReadError::Truncated(path.to_path_buf(), i, e.to_string())),
        };
        let topic = m.channel.topic.clone();
        let bad = |e: String| ReadError::BadMessage(path.to_path_buf(), i, topic.clone(), e);
        let json: serde_json::Value = serde_json::from_slice(&m.data).map_err(|e| bad(e.to_string()))?;
        match topic.as_str() {
            STATE_TOPIC => rec.states.push(schema::state_from_json(&json).map_err(|e| bad(e.to_string()))?),
            TORQUE_TOPIC => rec.torques.push(schema::torque_from_json(&json).map_err(|e| bad(e.to_string()))?),
            COMMAND_TOPIC => rec.commands += 1,
            _ => {}
        }
    }
    if !complete {
        if !lenient {
            return Err(ReadError::Truncated(
                path.to_path_buf(),
                rec.states.len() + rec.torques.len(),
                "no footer".into(),
            ));
        }
        rec.truncated = true;
    }
    Ok(rec)
}
