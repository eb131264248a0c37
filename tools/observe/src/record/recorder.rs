//! `balbot record`: attach to a robot's services and write what passes to
//! an MCAP file, chunked and indexed at close. A subscriber like any
//! monitor: iceoryx2's safe overflow drops its oldest samples if it falls
//! behind, so the loop never waits for it; the recorder counts what it lost
//! (gaps in the state seq the plant did not flag SKIPPED).

use super::{schema, CHUNK_BYTES, COMMAND_TOPIC, RUN_METADATA, STATE_TOPIC, STATS_TOPIC, TORQUE_TOPIC};
use anyhow::{Context, Result};
use balbot_bridge::source::{Received, Source};
use balbot_wire::state_flags;
use mcap::records::{MessageHeader, Metadata};
use std::collections::BTreeMap;
use std::fs::File;
use std::io::BufWriter;
use std::path::Path;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

/// How often the recorder drains its subscribers (the state buffer holds
/// 128 samples: 12.8 ms at 10 kHz, so 1 ms keeps it far from full).
const POLL: Duration = Duration::from_millis(1);
/// After the plant's FINAL state, wait this long for its answer.
const FINAL_GRACE: Duration = Duration::from_millis(200);

/// What a recording held.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct RecordStats {
    pub states: u64,
    pub torques: u64,
    pub commands: u64,
    pub stats: u64,
    /// States that never reached the recorder (seq gaps not flagged SKIPPED).
    pub lost_states: u64,
}

struct Channels {
    state: u16,
    torque: u16,
    command: u16,
    stats: u16,
}

type McapWriter = mcap::Writer<BufWriter<File>>;

fn add(w: &mut McapWriter, topic: &str, name: &str, schema: serde_json::Value) -> Result<u16> {
    let id = w.add_schema(name, "jsonschema", schema.to_string().as_bytes())?;
    Ok(w.add_channel(id, topic, "json", &BTreeMap::new())?)
}

/// The run's configuration as MCAP metadata: the scenario as named and its
/// text (what replay rebuilds the controller from), the robot's parameters,
/// the versions.
pub fn run_metadata(scenario: Option<&balbot_model::Scenario>, name: Option<&str>, instance: &str) -> Metadata {
    let mut m = BTreeMap::new();
    m.insert("instance".to_string(), instance.to_string());
    m.insert("balbot_version".to_string(), env!("CARGO_PKG_VERSION").to_string());
    m.insert("wire_version".to_string(), balbot_wire::WIRE_VERSION.to_string());
    m.insert("state_type".to_string(), balbot_wire::STATE_TYPE_NAME.to_string());
    m.insert("torque_type".to_string(), balbot_wire::TORQUE_TYPE_NAME.to_string());
    if let Some(n) = name {
        m.insert("scenario".to_string(), n.to_string());
        let text =
            balbot_model::builtin::scenario_text(n).map(str::to_string).or_else(|| std::fs::read_to_string(n).ok());
        if let Some(t) = text {
            m.insert("scenario_toml".to_string(), t);
        }
    }
    if let Some(s) = scenario {
        if let Ok(robot) = toml::to_string(&s.robot) {
            m.insert("robot_toml".to_string(), robot);
        }
        m.insert("control_period_s".to_string(), s.spec.control_period_s.to_string());
    }
    Metadata { name: RUN_METADATA.to_string(), metadata: m }
}

/// Record what `source` hands on into `path` until `stop`, or until the
/// plant's final state and its answer are in; `ready` is called once the
/// file is open. Seq gaps count as lost only where every state should come
/// (not through a bridge's decimated telemetry).
pub fn record(
    path: &Path,
    source: &mut Source,
    metadata: Metadata,
    stop: &AtomicBool,
    ready: impl FnOnce(),
) -> Result<RecordStats> {
    let file = File::create(path).with_context(|| format!("creating {}", path.display()))?;
    let options = mcap::WriteOptions::new()
        .chunk_size(Some(CHUNK_BYTES))
        .compression(Some(mcap::Compression::Lz4))
        .library("balbot");
    let mut w = options.create(BufWriter::new(file))?;
    w.write_metadata(&metadata)?;
    let ch = Channels {
        state: add(&mut w, STATE_TOPIC, balbot_wire::STATE_TYPE_NAME, schema::state_schema())?,
        torque: add(&mut w, TORQUE_TOPIC, balbot_wire::TORQUE_TYPE_NAME, schema::torque_schema())?,
        command: add(&mut w, COMMAND_TOPIC, balbot_wire::COMMAND_TYPE_NAME, schema::command_schema())?,
        stats: add(&mut w, STATS_TOPIC, balbot_wire::STATS_TYPE_NAME, schema::stats_schema())?,
    };
    ready();
    let mut stats = RecordStats::default();
    let mut last_seq: Option<u64> = None;
    let mut final_at: Option<Instant> = None;
    let mut seqs = [0u32; 4];
    let mut batch: Vec<Received> = Vec::with_capacity(256);
    let mut put =
        |w: &mut McapWriter, channel: u16, slot: usize, time_ns: u64, json: serde_json::Value| -> Result<()> {
            seqs[slot] = seqs[slot].wrapping_add(1);
            let header =
                MessageHeader { channel_id: channel, sequence: seqs[slot], log_time: time_ns, publish_time: time_ns };
            w.write_to_known_channel(&header, json.to_string().as_bytes())?;
            Ok(())
        };
    loop {
        let stopping = stop.load(Ordering::Relaxed) || final_at.is_some_and(|t| t.elapsed() > FINAL_GRACE);
        let complete = source.is_complete();
        batch.clear();
        source.drain(|r| batch.push(r))?;
        for item in &batch {
            match item {
                Received::State(s) => {
                    if let Some(last) = last_seq.filter(|l| complete && s.seq > l + 1 && !s.has(state_flags::SKIPPED)) {
                        stats.lost_states += s.seq - last - 1;
                    }
                    last_seq = Some(s.seq);
                    if s.has(state_flags::FINAL) {
                        final_at.get_or_insert_with(Instant::now);
                    }
                    put(&mut w, ch.state, 0, s.publish_time_ns, schema::state_json(s))?;
                    stats.states += 1;
                }
                Received::Torque(t) => {
                    put(&mut w, ch.torque, 1, t.publish_time_ns, schema::torque_json(t))?;
                    stats.torques += 1;
                }
                Received::Command(c) => {
                    put(&mut w, ch.command, 2, c.publish_time_ns, schema::command_json(c))?;
                    stats.commands += 1;
                }
                Received::Stats(x) => {
                    put(&mut w, ch.stats, 3, x.publish_time_ns, schema::stats_json(x))?;
                    stats.stats += 1;
                }
            }
        }
        if stopping {
            break;
        }
        std::thread::sleep(POLL);
    }
    w.finish()?;
    Ok(stats)
}
