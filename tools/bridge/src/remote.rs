//! A balbot tool on another machine: the bridge's telemetry in, commands
//! and the operator's stop out, over one Zenoh client session.

use crate::codec::{decode, encoding};
use crate::keys::Keys;
use crate::link::{self, Endpoint, LinkError, Role};
use crate::message::{BridgeStatus, RemoteCommand, BRIDGE_STATUS_SCHEMA, REMOTE_COMMAND_SCHEMA};
use balbot_wire::{MotionCommand, StateSample, StatsSample, TorqueCommand};
use balbot_wire::{COMMAND_TYPE_NAME, STATE_TYPE_NAME, STATS_TYPE_NAME, TORQUE_TYPE_NAME};
use std::path::Path;
use zenoh::handlers::FifoChannelHandler;
use zenoh::pubsub::{Publisher, Subscriber};
use zenoh::qos::CongestionControl;
use zenoh::sample::Sample;
use zenoh::{Session, Wait};

/// Samples a subscriber keeps between two drains (5 s of 50 Hz telemetry).
const QUEUE: usize = 256;

/// A Zenoh error, named by what was being done.
#[derive(Debug, thiserror::Error)]
pub enum RemoteError {
    #[error(transparent)]
    Link(#[from] LinkError),
    #[error("Zenoh {what} on `{key}`: {reason}")]
    Zenoh { what: &'static str, key: String, reason: String },
    #[error(transparent)]
    Instance(#[from] balbot_wire::services::ServiceError),
}

fn zerr<'a>(what: &'static str, key: &'a str) -> impl FnOnce(zenoh::Error) -> RemoteError + 'a {
    move |e| RemoteError::Zenoh { what, key: key.to_string(), reason: crate::link::reason(&e) }
}

/// One robot, reached through its bridge.
pub struct Remote {
    pub session: Session,
    pub keys: Keys,
    pub endpoint: Endpoint,
}

impl Remote {
    /// Connect to `endpoint` (the bridge's, or a router's) for robot `instance`.
    pub fn connect(endpoint: &str, config: Option<&Path>, instance: &str) -> Result<Self, RemoteError> {
        let endpoint = Endpoint::Connect(endpoint.to_string());
        let keys = Keys::new(instance)?;
        let session = link::open(link::config(config, Role::Client, &endpoint)?, &endpoint)?;
        Ok(Self { session, keys, endpoint })
    }

    fn subscribe(&self, key: &str) -> Result<Subscriber<FifoChannelHandler<Sample>>, RemoteError> {
        self.session
            .declare_subscriber(key.to_string())
            .with(zenoh::handlers::FifoChannel::new(QUEUE))
            .wait()
            .map_err(zerr("subscriber", key))
    }

    /// Subscribe to everything the bridge sends of the robot.
    pub fn telemetry(&self) -> Result<Telemetry, RemoteError> {
        let k = &self.keys;
        Ok(Telemetry {
            state: self.subscribe(&k.state)?,
            torque: self.subscribe(&k.torque)?,
            goals: self.subscribe(&k.goals)?,
            stats: [self.subscribe(&k.stats_plant)?, self.subscribe(&k.stats_controller)?],
            bridge: self.subscribe(&k.bridge)?,
            malformed: 0,
            status: None,
        })
    }

    /// A commander: this client's commands and stops.
    pub fn commander(&self) -> Result<Commander, RemoteError> {
        let publisher = |key: &str, schema: Option<&str>| {
            let mut b = self
                .session
                .declare_publisher(key.to_string())
                .congestion_control(CongestionControl::Block)
                .express(true);
            if let Some(s) = schema {
                b = b.encoding(encoding(s));
            }
            b.wait().map_err(zerr("publisher", key))
        };
        Ok(Commander {
            command: publisher(&self.keys.command, Some(REMOTE_COMMAND_SCHEMA))?,
            stop: publisher(&self.keys.stop, None)?,
            client_id: rand::random(),
            seq: 0,
        })
    }
}

/// What the bridge sends, drained without waiting.
pub struct Telemetry {
    state: Subscriber<FifoChannelHandler<Sample>>,
    torque: Subscriber<FifoChannelHandler<Sample>>,
    goals: Subscriber<FifoChannelHandler<Sample>>,
    stats: [Subscriber<FifoChannelHandler<Sample>>; 2],
    bridge: Subscriber<FifoChannelHandler<Sample>>,
    /// Samples that were not what their key promised (another version).
    pub malformed: u64,
    /// The bridge's newest status.
    pub status: Option<BridgeStatus>,
}

/// One sample the bridge sent.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Received {
    State(StateSample),
    Torque(TorqueCommand),
    /// A command the robot's command service carried.
    Command(MotionCommand),
    Stats(StatsSample),
}

fn drain<T: bytemuck::Pod>(
    sub: &Subscriber<FifoChannelHandler<Sample>>,
    schema: &str,
    malformed: &mut u64,
    mut each: impl FnMut(T),
) {
    while let Ok(Some(sample)) = sub.try_recv() {
        match decode::<T>(&sample.payload().to_bytes(), sample.encoding(), schema) {
            Ok(v) => each(v),
            Err(_) => *malformed += 1,
        }
    }
}

impl Telemetry {
    /// Hand on every sample waiting, in the order of the local services'.
    pub fn drain(&mut self, mut each: impl FnMut(Received)) {
        let m = &mut self.malformed;
        drain(&self.state, STATE_TYPE_NAME, m, |v| each(Received::State(v)));
        drain(&self.torque, TORQUE_TYPE_NAME, m, |v| each(Received::Torque(v)));
        drain(&self.goals, COMMAND_TYPE_NAME, m, |v| each(Received::Command(v)));
        for s in &self.stats {
            drain(s, STATS_TYPE_NAME, m, |v| each(Received::Stats(v)));
        }
        let mut status = self.status;
        drain(&self.bridge, BRIDGE_STATUS_SCHEMA, m, |s: BridgeStatus| status = Some(s));
        self.status = status;
    }
}

/// This client's side of commanding: its id, its seq, its clock.
pub struct Commander {
    command: Publisher<'static>,
    stop: Publisher<'static>,
    /// Random per session: the bridge tells clients apart by it.
    pub client_id: [u8; 16],
    pub seq: u64,
}

impl Commander {
    /// Send `command` now (its seq and time are this client's; a start
    /// plant time is not taken over the link).
    pub fn send(&mut self, command: &MotionCommand) -> Result<(), RemoteError> {
        self.seq += 1;
        let rc = RemoteCommand {
            client_id: self.client_id,
            command: MotionCommand { seq: self.seq, publish_time_ns: realtime_ns(), ..*command },
        };
        self.command.put(bytemuck::bytes_of(&rc).to_vec()).wait().map_err(zerr("put", "command"))
    }

    /// The operator's stop, through the bridge.
    pub fn stop(&self) -> Result<(), RemoteError> {
        self.stop.put(Vec::<u8>::new()).wait().map_err(zerr("put", "stop"))
    }
}

/// CLOCK_REALTIME [ns]: what a remote command is stamped with (the bridge
/// compares a client's stamps only with each other).
pub fn realtime_ns() -> u64 {
    std::time::SystemTime::now().duration_since(std::time::UNIX_EPOCH).map_or(0, |d| d.as_nanos() as u64)
}
