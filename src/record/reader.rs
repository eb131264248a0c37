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

impl Recording {
    /// The recording as trajectory rows (what the wire carried: the
    /// measured state, the controller's report of each state's answer), for
    /// plots. Contact forces are not recorded and stay zero.
    pub fn rows(&self) -> Vec<balbot_records::TrajectoryRow> {
        use balbot_wire::torque_flags;
        let answers: std::collections::HashMap<u64, &TorqueCommand> = self.torques.iter().map(|t| (t.seq, t)).collect();
        self.states
            .iter()
            .map(|s| {
                let t = answers.get(&s.seq);
                let motion = t.filter(|t| t.has(torque_flags::MOTION));
                balbot_records::TrajectoryRow {
                    t: s.plant_time_s(),
                    x: s.q[0],
                    y: s.q[1],
                    theta: s.q[2],
                    phi1: s.q[3],
                    phi2: s.q[4],
                    alpha: s.q[5],
                    eta1: s.eta[0],
                    eta2: s.eta[1],
                    alpha_dot: s.alpha_dot,
                    tau1: s.delivered_tau_nm[0],
                    tau2: s.delivered_tau_nm[1],
                    alpha_d: t.map(|t| t.alpha_d_rad),
                    e_alpha: t.map(|t| t.e_alpha_rad),
                    e_eta1: t.map(|t| t.e_eta_rad_s[0]),
                    e_eta2: t.map(|t| t.e_eta_rad_s[1]),
                    x_ref: motion.map(|t| t.x_ref_m),
                    y_ref: motion.map(|t| t.y_ref_m),
                    theta_ref: motion.map(|t| t.theta_ref_rad),
                    v_ref: motion.map(|t| t.v_ref_m_s),
                    omega_ref: motion.map(|t| t.omega_ref_rad_s),
                    alpha_est: s.q[5],
                    ..Default::default()
                }
            })
            .collect()
    }
}
