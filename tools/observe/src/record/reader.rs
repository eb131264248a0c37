//! Reading a balbot recording back: its metadata and its samples, in file
//! order, streaming (64 KiB reads; one chunk in memory at a time). A file
//! cut short (a recorder killed mid-run) reads up to its last complete
//! chunk when asked to be lenient, and is refused otherwise. A damaged file
//! is refused always, naming the offset: every length is checked against
//! the file before anything is allocated for it, a chunk's decompressed
//! size against its header and the largest a balbot chunk can be, and its
//! CRC against its bytes (`mcap`'s own chunk reader trusts the header's
//! sizes, and a chunk that claims 2^40 bytes hung it).

use super::{schema, COMMAND_TOPIC, RUN_METADATA, STATE_TOPIC, TORQUE_TOPIC};
use balbot_wire::{StateSample, TorqueCommand};
use mcap::records::{ChunkHeader, MessageHeader, Record};
use mcap::sans_io::{LinearReadEvent, LinearReader, LinearReaderOptions};
use mcap::McapError;
use std::borrow::Cow;
use std::collections::{BTreeMap, HashMap};
use std::io::Read;
use std::path::{Path, PathBuf};

/// The largest record a balbot recording holds, compressed or not: a chunk
/// is [`super::CHUNK_BYTES`] plus at most one message. A length above this
/// is damage, not data.
pub const MAX_RECORD_BYTES: u64 = 64 << 20;
/// Bytes asked of the file at a time.
const READ_BYTES: usize = 64 << 10;
/// The MCAP magic and the record header (opcode, length) [bytes].
const MAGIC_BYTES: u64 = 8;
const RECORD_HEADER_BYTES: u64 = 9;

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
    #[error("{0}: damaged at byte {1}: {2}")]
    Corrupt(PathBuf, u64, String),
    #[error(
        "{0}: its chunks are compressed with `{1}`; this build reads lz4 or uncompressed recordings \
         (what `balbot record` writes): re-write it with lz4 chunks (the `mcap` CLI can)"
    )]
    Compression(PathBuf, String),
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

/// Read `path`; `lenient` accepts a file cut short.
pub fn read(path: &Path, lenient: bool) -> Result<Recording, ReadError> {
    let io = |e| ReadError::Io(path.to_path_buf(), e);
    let mut file = std::fs::File::open(path).map_err(io)?;
    let file_len = file.metadata().map_err(io)?.len();
    let limit = file_len.min(MAX_RECORD_BYTES) as usize;
    let mut reader = LinearReader::new_with_options(
        LinearReaderOptions::default().with_emit_chunks(true).with_record_length_limit(limit),
    );
    let mut visit = Visitor { path, rec: Recording::default(), topics: HashMap::new(), messages: 0, footer: false };
    let mut offset = 0u64;
    while let Some(event) = reader.next_event() {
        match event {
            Ok(LinearReadEvent::ReadRequest(need)) => {
                let buf = reader.insert(need.max(READ_BYTES));
                let got = read_some(&mut file, buf).map_err(io)?;
                reader.notify_read(got);
            }
            Ok(LinearReadEvent::Record { opcode, data }) => {
                let at = offset.max(MAGIC_BYTES);
                offset = at + RECORD_HEADER_BYTES + data.len() as u64;
                let record = mcap::read::parse_record(opcode, data).map_err(|e| visit.corrupt(at, e.to_string()))?;
                visit.record(record, at)?;
            }
            Err(McapError::UnexpectedEof) => return visit.cut_short(lenient, "it ends inside a record"),
            Err(McapError::BadMagic) if offset == 0 => {
                return Err(ReadError::NotMcap(path.to_path_buf(), "no MCAP magic at its start".to_string()));
            }
            // The writer streams a chunk under a placeholder length and writes
            // the real one when it closes the chunk: a recorder killed meanwhile.
            Err(McapError::RecordTooLarge { len: u64::MAX, .. }) => {
                return visit.cut_short(lenient, "its last chunk was never closed");
            }
            Err(McapError::RecordTooLarge { len, .. }) if len <= MAX_RECORD_BYTES => {
                return visit.cut_short(lenient, "its last record runs past the end of the file");
            }
            Err(McapError::RecordTooLarge { len, .. }) => {
                let reason =
                    format!("a record claims {len} bytes, more than the file ({file_len}) or any balbot record");
                return Err(visit.corrupt(offset.max(MAGIC_BYTES), reason));
            }
            Err(e) => return Err(visit.corrupt(offset.max(MAGIC_BYTES), e.to_string())),
        }
    }
    if !visit.footer {
        return visit.cut_short(lenient, "no footer");
    }
    visit.finish()
}

/// `read` into `buf` until it is full or the file ends; 0 only at the end.
fn read_some(file: &mut std::fs::File, buf: &mut [u8]) -> std::io::Result<usize> {
    loop {
        match file.read(buf) {
            Err(e) if e.kind() == std::io::ErrorKind::Interrupted => continue,
            other => return other,
        }
    }
}

/// What the records built so far.
struct Visitor<'p> {
    path: &'p Path,
    rec: Recording,
    topics: HashMap<u16, String>,
    messages: usize,
    footer: bool,
}

impl Visitor<'_> {
    fn corrupt(&self, at: u64, reason: String) -> ReadError {
        ReadError::Corrupt(self.path.to_path_buf(), at, reason)
    }

    /// One record of the file (a chunk's are visited in turn).
    fn record(&mut self, record: Record<'_>, at: u64) -> Result<(), ReadError> {
        match record {
            Record::Metadata(m) if m.name == RUN_METADATA => self.metadata(m.metadata),
            Record::Channel(c) => {
                self.topics.insert(c.id, c.topic);
                Ok(())
            }
            Record::Message { header, data } => self.message(&header, &data),
            Record::Chunk { header, data } => {
                let content = decompress(&header, &data).map_err(|e| match e {
                    Damage::Compression(name) => ReadError::Compression(self.path.to_path_buf(), name),
                    Damage::Corrupt(reason) => self.corrupt(at, reason),
                })?;
                for inner in mcap::read::LinearReader::sans_magic(&content) {
                    let inner = inner.map_err(|e| self.corrupt(at, format!("inside a chunk: {e}")))?;
                    if matches!(inner, Record::Chunk { .. }) {
                        return Err(self.corrupt(at, "a chunk inside a chunk".to_string()));
                    }
                    self.record(inner, at)?;
                }
                Ok(())
            }
            Record::Footer(_) => {
                self.footer = true;
                Ok(())
            }
            _ => Ok(()),
        }
    }

    /// The run's metadata: written first, so a recording of another wire
    /// version is refused before any message is decoded.
    fn metadata(&mut self, meta: BTreeMap<String, String>) -> Result<(), ReadError> {
        let ours = balbot_wire::WIRE_VERSION;
        match meta.get("wire_version") {
            Some(v) if *v == ours.to_string() => {}
            other => {
                return Err(ReadError::WireVersion(
                    self.path.to_path_buf(),
                    other.cloned().unwrap_or("?".into()),
                    ours,
                ));
            }
        }
        self.rec.metadata = meta;
        Ok(())
    }

    fn message(&mut self, header: &MessageHeader, data: &[u8]) -> Result<(), ReadError> {
        let i = self.messages;
        self.messages += 1;
        if self.rec.metadata.is_empty() {
            return Err(ReadError::NotBalbot(self.path.to_path_buf()));
        }
        let topic = self.topics.get(&header.channel_id).map_or("", String::as_str);
        let bad = |e: String| ReadError::BadMessage(self.path.to_path_buf(), i, topic.to_string(), e);
        match topic {
            STATE_TOPIC => {
                let state = schema::state_from_json(&json(data).map_err(bad)?).map_err(|e| bad(e.to_string()))?;
                self.rec.states.push(state);
            }
            TORQUE_TOPIC => {
                let torque = schema::torque_from_json(&json(data).map_err(bad)?).map_err(|e| bad(e.to_string()))?;
                self.rec.torques.push(torque);
            }
            COMMAND_TOPIC => self.rec.commands += 1,
            _ => {}
        }
        Ok(())
    }

    fn cut_short(mut self, lenient: bool, why: &str) -> Result<Recording, ReadError> {
        if !lenient {
            return Err(ReadError::Truncated(self.path.to_path_buf(), self.messages, why.to_string()));
        }
        self.rec.truncated = true;
        self.finish()
    }

    fn finish(self) -> Result<Recording, ReadError> {
        if self.rec.metadata.is_empty() {
            return Err(ReadError::NotBalbot(self.path.to_path_buf()));
        }
        Ok(self.rec)
    }
}

fn json(data: &[u8]) -> Result<serde_json::Value, String> {
    serde_json::from_slice(data).map_err(|e| e.to_string())
}

/// Why a chunk cannot be read.
enum Damage {
    Compression(String),
    Corrupt(String),
}

/// A chunk's records, decompressed: never more than its header claims, the
/// claim never more than [`MAX_RECORD_BYTES`], and the CRC checked.
fn decompress<'a>(header: &ChunkHeader, data: &'a [u8]) -> Result<Cow<'a, [u8]>, Damage> {
    let size = header.uncompressed_size;
    if size > MAX_RECORD_BYTES {
        return Err(Damage::Corrupt(format!("a chunk claims {size} bytes uncompressed, more than any balbot chunk")));
    }
    let content: Cow<[u8]> = match header.compression.as_str() {
        "" => Cow::Borrowed(data),
        "lz4" => {
            let mut out = Vec::with_capacity(size as usize);
            let decoder = lz4::Decoder::new(data).map_err(|e| Damage::Corrupt(format!("lz4: {e}")))?;
            decoder.take(size + 1).read_to_end(&mut out).map_err(|e| Damage::Corrupt(format!("lz4: {e}")))?;
            Cow::Owned(out)
        }
        other => return Err(Damage::Compression(other.to_string())),
    };
    if content.len() as u64 != size {
        return Err(Damage::Corrupt(format!("a chunk holds {} bytes, its header says {size}", content.len())));
    }
    if header.uncompressed_crc != 0 && crc32fast::hash(&content) != header.uncompressed_crc {
        return Err(Damage::Corrupt("a chunk's CRC does not match its bytes".to_string()));
    }
    Ok(content)
}

impl Recording {
    /// The recording as trajectory rows (what the wire carried: the
    /// measured state, the controller's report of each state's answer), for
    /// plots. Contact forces are not recorded and stay zero.
    pub fn rows(&self) -> Vec<balbot_files::TrajectoryRow> {
        use balbot_wire::torque_flags;
        let answers: std::collections::HashMap<u64, &TorqueCommand> = self.torques.iter().map(|t| (t.seq, t)).collect();
        self.states
            .iter()
            .map(|s| {
                let t = answers.get(&s.seq);
                let motion = t.filter(|t| t.has(torque_flags::MOTION));
                balbot_files::TrajectoryRow {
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
