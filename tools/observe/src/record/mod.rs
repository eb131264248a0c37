//! Recordings in MCAP: every state, torque, motion command and stats sample of a run,
//! JSON-encoded with JSON Schemas (self-describing: Foxglove, the `mcap`
//! CLI and Python's `mcap` read them without balbot; the bytes are the
//! wire's fields by name, so a reader needs no struct layout), with the
//! run's scenario, robot and versions as metadata. `recorder.rs` writes,
//! `reader.rs` reads (a file cut off by `kill -9` up to its last chunk).

pub mod reader;
pub mod recorder;
pub mod schema;

/// Channel topics.
pub const STATE_TOPIC: &str = "/state";
pub const TORQUE_TOPIC: &str = "/torque";
pub const COMMAND_TOPIC: &str = "/command";
pub const STATS_TOPIC: &str = "/stats";
/// The metadata record with the run's configuration.
pub const RUN_METADATA: &str = "balbot.run";
/// Chunk size: what a `kill -9` may lose at most, and what the writer
/// holds in memory [bytes].
pub const CHUNK_BYTES: u64 = 64 * 1024;
