//! `balbot monitor --foxglove [ADDR]`: the robot's services live over
//! Foxglove's WebSocket protocol (the `foxglove` crate's server), as the
//! same JSON messages and JSON Schemas a recording holds: `/state`,
//! `/torque`, `/command`, `/stats`. Open `ws://ADDR` in the Foxglove app;
//! `docs/foxglove-layout.json` is a ready layout. A subscriber like any
//! monitor: the loop never waits for it, nor for the network.

use super::snapshot::Watch;
use crate::record::{schema, COMMAND_TOPIC, STATE_TOPIC, STATS_TOPIC, TORQUE_TOPIC};
use anyhow::{anyhow, Context, Result};
use foxglove::{ChannelBuilder, RawChannel, Schema, WebSocketServer};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::Duration;

/// Where the server listens unless told otherwise (Foxglove's default).
pub const DEFAULT_ADDR: &str = "127.0.0.1:8765";

fn channel(topic: &str, name: &str, schema: serde_json::Value) -> Result<Arc<RawChannel>> {
    ChannelBuilder::new(topic)
        .message_encoding("json")
        .schema(Schema::new(name, "jsonschema", schema.to_string().into_bytes()))
        .build_raw()
        .map_err(|e| anyhow!("foxglove channel {topic}: {e}"))
}

fn split(addr: &str) -> Result<(String, u16)> {
    let (host, port) = addr.rsplit_once(':').ok_or_else(|| anyhow!("--foxglove {addr}: give HOST:PORT"))?;
    let port = port.parse().with_context(|| format!("--foxglove {addr}: `{port}` is not a port"))?;
    Ok((host.to_string(), port))
}

/// Serve robot `w` on `addr` until `stop`.
pub fn serve(w: &mut Watch, addr: &str, stop: &AtomicBool) -> Result<()> {
    let (host, port) = split(addr)?;
    let server = WebSocketServer::new()
        .name(format!("balbot {}", w.instance))
        .bind(host.clone(), port)
        .start_blocking()
        .map_err(|e| anyhow!("--foxglove {addr}: the server did not start: {e}"))?;
    balbot_runtime::tell!(
        "balbot monitor: serving robot `{}` to Foxglove on ws://{host}:{} (Ctrl-C ends it)",
        w.instance,
        server.port()
    );
    let state = channel(STATE_TOPIC, balbot_wire::STATE_TYPE_NAME, schema::state_schema())?;
    let torque = channel(TORQUE_TOPIC, balbot_wire::TORQUE_TYPE_NAME, schema::torque_schema())?;
    let command = channel(COMMAND_TOPIC, balbot_wire::COMMAND_TYPE_NAME, schema::command_schema())?;
    let stats = channel(STATS_TOPIC, balbot_wire::STATS_TYPE_NAME, schema::stats_schema())?;
    while !stop.load(Ordering::Relaxed) {
        w.poll_each(
            |s| state.log(schema::state_json(s).to_string().as_bytes()),
            |t| torque.log(schema::torque_json(t).to_string().as_bytes()),
            |c| command.log(schema::command_json(c).to_string().as_bytes()),
            |s| stats.log(schema::stats_json(s).to_string().as_bytes()),
        )?;
        std::thread::sleep(Duration::from_millis(2));
    }
    server.stop().wait_blocking();
    Ok(())
}
