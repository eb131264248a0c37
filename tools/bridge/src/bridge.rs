//! The bridge: one robot's services on Zenoh. Telemetry out (states and
//! answers decimated, stats and goals as they come), remote commands in
//! (screened, then forwarded as the robot's one commander), the operator's
//! stop in. A process apart from the loop: the loop's samples reach it as
//! they reach any monitor (iceoryx2's safe overflow: the loop never waits
//! for it), and its commands reach the controller as any commander's do,
//! so the controller's deadman stops the robot whatever happens to the
//! bridge, the link or the client.

use crate::codec::{decode, encoding};
use crate::decimate::Decimator;
use crate::keys::Keys;
use crate::link::{self, Endpoint, LinkError, Role};
use crate::message::{
    status_flags, BridgeStatus, DropCounts, RemoteCommand, BRIDGE_STATUS_SCHEMA, REMOTE_COMMAND_SCHEMA,
};
use crate::remote::realtime_ns;
use crate::ros2::{Ros2, Ros2Options};
use crate::screen::{Screen, ScreenConfig};
use balbot_wire::clock::monotonic_ns;
use balbot_wire::ports::{command_publisher, PortError, ReaderPorts};
use balbot_wire::services::{self, ServiceError, ServiceNames};
use balbot_wire::{stats_role, MotionCommand, StatsSample};
use balbot_wire::{COMMAND_TYPE_NAME, STATE_TYPE_NAME, STATS_TYPE_NAME, TORQUE_TYPE_NAME};
use iceoryx2::port::listener::Listener;
use iceoryx2::port::notifier::Notifier;
use iceoryx2::port::publisher::Publisher as IoxPublisher;
use iceoryx2::prelude::{ipc, PortFactory as _};
use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Duration;
use zenoh::handlers::FifoChannelHandler;
use zenoh::pubsub::{Publisher, Subscriber};
use zenoh::qos::CongestionControl;
use zenoh::sample::Sample;
use zenoh::{Session, Wait};

/// How often the bridge drains the robot's services (the state buffer holds
/// 128 samples: 12.8 ms at 10 kHz).
const POLL: Duration = Duration::from_millis(1);
/// How often it publishes its status [ns].
const STATUS_PERIOD_NS: u64 = 200_000_000;
/// After a stop, an answer to a state received this long after it was
/// heard shows the controller has taken the stop [ns].
const REOPEN_MARGIN_NS: u64 = 5_000_000;
/// Remote commands queued between two polls.
const COMMAND_QUEUE: usize = 64;

/// What the bridge is told.
#[derive(Debug, Clone)]
pub struct BridgeOptions {
    pub instance: String,
    pub endpoint: Endpoint,
    pub zenoh_config: Option<PathBuf>,
    /// States (and their answers) per second of plant time; 0: all.
    pub telemetry_hz: u32,
    /// Forward remote commands (needs authentication and access control).
    pub allow_commands: bool,
    pub screen: ScreenConfig,
    /// Also a ROS 2 node over rmw_zenoh.
    pub ros2: Option<Ros2Options>,
}

/// Why the bridge cannot run. Every one is a set-up error (exit 2).
#[derive(Debug, thiserror::Error)]
pub enum BridgeError {
    #[error(transparent)]
    Link(#[from] LinkError),
    #[error(transparent)]
    Ports(#[from] PortError),
    #[error(transparent)]
    Service(#[from] ServiceError),
    #[error("Zenoh {what} on `{key}`: {reason}")]
    Zenoh { what: &'static str, key: String, reason: String },
    #[error("iceoryx2 {what}: {detail}")]
    Iceoryx { what: &'static str, detail: String },
}

pub(crate) fn zerr<'a>(what: &'static str, key: &'a str) -> impl FnOnce(zenoh::Error) -> BridgeError + 'a {
    move |e| BridgeError::Zenoh { what, key: key.to_string(), reason: crate::link::reason(&e) }
}

/// The robot's side: its services, and (commanding on) the command slot
/// and the stop event (to notify it, and to hear every stop, ours or a
/// local `balbot stop`).
struct Robot {
    names: ServiceNames,
    reader: ReaderPorts,
    command: Option<(services::CommandService, IoxPublisher<ipc::Service, MotionCommand, ()>)>,
    stop: Option<(services::EventService, Notifier<ipc::Service>, Listener<ipc::Service>)>,
}

/// The network's side.
struct Net {
    _session: Session,
    state: Publisher<'static>,
    torque: Publisher<'static>,
    stats: [Publisher<'static>; 2],
    goals: Publisher<'static>,
    status: Publisher<'static>,
    command: Option<Subscriber<FifoChannelHandler<Sample>>>,
    stop: Option<Subscriber<FifoChannelHandler<Sample>>>,
    ros2: Option<Ros2>,
}

fn telemetry_publisher(session: &Session, key: &str, schema: &str) -> Result<Publisher<'static>, BridgeError> {
    session
        .declare_publisher(key.to_string())
        .encoding(encoding(schema))
        // A slow or gone reader loses samples; the bridge never waits for one.
        .congestion_control(CongestionControl::Drop)
        .express(true)
        .wait()
        .map_err(zerr("publisher", key))
}

fn subscriber(session: &Session, key: &str) -> Result<Subscriber<FifoChannelHandler<Sample>>, BridgeError> {
    session
        .declare_subscriber(key.to_string())
        .with(zenoh::handlers::FifoChannel::new(COMMAND_QUEUE))
        .wait()
        .map_err(zerr("subscriber", key))
}

/// Set everything up, in the order that fails cleanly: the configuration
/// (checked before anything opens), the robot's services, then the network.
fn open(o: &BridgeOptions) -> Result<(Robot, Net, Keys), BridgeError> {
    let names = ServiceNames::new(&o.instance)?;
    let keys = Keys::new(&o.instance)?;
    let file = o.zenoh_config.as_deref();
    let config = link::config(file, Role::Bridge, &o.endpoint)?;
    if o.allow_commands {
        link::check_commanding(&config, file, &o.endpoint)?;
    }
    let reader = ReaderPorts::open("bridge", &names)?;
    let node = &reader.streams.services.node;
    let (command, stop) = if o.allow_commands {
        let stop_service = services::stop_service(node, &names)?;
        let iox = |what| move |e: String| BridgeError::Iceoryx { what, detail: e };
        let notifier =
            stop_service.notifier_builder().create().map_err(|e| format!("{e:?}")).map_err(iox("stop notifier"))?;
        let listener =
            stop_service.listener_builder().create().map_err(|e| format!("{e:?}")).map_err(iox("stop listener"))?;
        (Some(command_publisher(node, &names)?), Some((stop_service, notifier, listener)))
    } else {
        (None, None)
    };
    let session = link::open(config, &o.endpoint)?;
    let net = Net {
        state: telemetry_publisher(&session, &keys.state, STATE_TYPE_NAME)?,
        torque: telemetry_publisher(&session, &keys.torque, TORQUE_TYPE_NAME)?,
        stats: [
            telemetry_publisher(&session, &keys.stats_plant, STATS_TYPE_NAME)?,
            telemetry_publisher(&session, &keys.stats_controller, STATS_TYPE_NAME)?,
        ],
        goals: telemetry_publisher(&session, &keys.goals, COMMAND_TYPE_NAME)?,
        status: telemetry_publisher(&session, &keys.bridge, BRIDGE_STATUS_SCHEMA)?,
        command: o.allow_commands.then(|| subscriber(&session, &keys.command)).transpose()?,
        stop: o.allow_commands.then(|| subscriber(&session, &keys.stop)).transpose()?,
        ros2: o.ros2.as_ref().map(|r| Ros2::open(&session, r, &o.instance, o.allow_commands)).transpose()?,
        _session: session,
    };
    Ok((Robot { names, reader, command, stop }, net, keys))
}

/// Run the bridge until `stop`; `ready` is told once it is up. Returns its
/// last status (what it sent, forwarded and dropped).
pub fn run(o: &BridgeOptions, stop: &AtomicBool, ready: impl FnOnce()) -> Result<BridgeStatus, BridgeError> {
    let (robot, net, _keys) = open(o)?;
    ready();
    let mut bridge = Bridge {
        robot,
        net,
        decimator: Decimator::new(o.telemetry_hz),
        screen: Screen::new(o.screen),
        status: BridgeStatus { telemetry_hz: o.telemetry_hz, ..Default::default() },
        seq: 0,
        early: None,
        reopen_after_ns: None,
    };
    if o.allow_commands {
        bridge.status.flags |= status_flags::COMMANDS_ENABLED;
    }
    let mut next_status_ns = 0;
    while !stop.load(Ordering::Relaxed) {
        bridge.telemetry()?;
        bridge.commands();
        bridge.stops();
        let now = monotonic_ns();
        if now >= next_status_ns {
            bridge.publish_status(now);
            next_status_ns = now + STATUS_PERIOD_NS;
        }
        bridge.idle();
    }
    bridge.publish_status(monotonic_ns());
    Ok(bridge.status)
}

struct Bridge {
    robot: Robot,
    net: Net,
    decimator: Decimator,
    screen: Screen,
    status: BridgeStatus,
    /// The forwarded commands' seq (the controller sees one commander).
    seq: u64,
    /// A remote command that woke the bridge, to be taken first.
    early: Option<Sample>,
    /// When a stop was heard, until the command publisher is back.
    reopen_after_ns: Option<u64>,
}

/// Put `value`'s bytes; a lost sample is the network's business, not the bridge's.
fn put<T: bytemuck::Pod>(publisher: &Publisher<'static>, value: &T) -> bool {
    publisher.put(bytemuck::bytes_of(value).to_vec()).wait().is_ok()
}

impl Bridge {
    /// The robot's samples out, decimated.
    fn telemetry(&mut self) -> Result<(), BridgeError> {
        let r = &self.robot.reader;
        let rx = |e| BridgeError::Iceoryx { what: "receive", detail: format!("{e:?}") };
        while let Some(s) = r.streams.state.receive().map_err(rx)? {
            if !self.decimator.state(&s) {
                continue;
            }
            if put(&self.net.state, &*s) {
                self.status.states_sent += 1;
            }
            if let Some(ros2) = &mut self.net.ros2 {
                // When it was measured, on the wall clock ROS 2 stamps with.
                let age_ns = monotonic_ns().saturating_sub(s.publish_time_ns);
                ros2.state(&s, realtime_ns().saturating_sub(age_ns));
            }
        }
        let mut newest_answer_ns = None;
        while let Some(t) = r.streams.torque.receive().map_err(rx)? {
            newest_answer_ns = Some(t.receive_time_ns);
            if self.decimator.torque(&t) && put(&self.net.torque, &*t) {
                self.status.torques_sent += 1;
            }
        }
        while let Some(c) = r.command.receive().map_err(rx)? {
            if put(&self.net.goals, &*c) {
                self.status.goals_sent += 1;
            }
        }
        for sub in &r.stats {
            while let Some(s) = sub.receive().map_err(rx)? {
                let s: StatsSample = *s;
                let publisher = &self.net.stats[usize::from(s.role == stats_role::CONTROLLER)];
                if put(publisher, &s) {
                    self.status.stats_sent += 1;
                }
            }
        }
        if let Some(ns) = newest_answer_ns {
            self.reopen_after(ns);
        }
        Ok(())
    }

    /// A controller takes commands: it publishes torques, and someone
    /// besides the bridge subscribes to the command service.
    fn controller_listening(&self) -> bool {
        let streams = &self.robot.reader.streams.services;
        streams.controller_connected() && self.robot.reader.services.0.dynamic_config().number_of_subscribers() > 1
    }

    /// Until the next poll: woken at once by a remote command (it is
    /// forwarded on arrival, not at the next poll).
    fn idle(&mut self) {
        match &self.net.command {
            Some(sub) => {
                if let Ok(Some(sample)) = sub.recv_timeout(POLL) {
                    self.early = Some(sample);
                }
            }
            None => std::thread::sleep(POLL),
        }
    }

    /// Remote commands in (balbot's and ROS 2's `cmd_vel`).
    fn commands(&mut self) {
        let mut taken = Vec::new();
        if let Some(sub) = &self.net.command {
            for sample in self.early.take().into_iter().chain(std::iter::from_fn(|| sub.try_recv().ok().flatten())) {
                let bytes = sample.payload().to_bytes();
                match decode::<RemoteCommand>(&bytes, sample.encoding(), REMOTE_COMMAND_SCHEMA) {
                    Ok(rc) => taken.push(rc),
                    Err(_) => self.status.dropped.malformed += 1,
                }
            }
        }
        if let Some(ros2) = &mut self.net.ros2 {
            let before = ros2.malformed;
            ros2.take_cmd_vel(|rc| taken.push(rc));
            self.status.dropped.malformed += ros2.malformed - before;
        }
        for rc in &taken {
            self.forward(rc);
        }
    }

    /// Screen a remote command, then forward it as this bridge's own
    /// (nothing is screened, so no client becomes the commander, while no
    /// publisher or no controller could take it).
    fn forward(&mut self, rc: &RemoteCommand) {
        if self.robot.command.is_none() || !self.controller_listening() {
            self.status.dropped.not_taken += 1;
            return;
        }
        if self.screen.screen(rc, monotonic_ns()).is_err() {
            return;
        }
        let Some((_, publisher)) = &self.robot.command else { return };
        self.seq += 1;
        let forwarded = MotionCommand { seq: self.seq, publish_time_ns: monotonic_ns(), ..rc.command };
        match publisher.send_copy(forwarded) {
            Ok(_) => self.status.forwarded += 1,
            Err(_) => self.status.dropped.not_taken += 1,
        }
    }

    /// The operator's stop in (any payload on the stop key), and every stop
    /// of the robot heard: the controller no longer obeys the publisher that
    /// drove, so the bridge revokes the client that drove and takes a new
    /// publisher for the next one.
    fn stops(&mut self) {
        let (Some(sub), Some((_, notifier, listener))) = (&self.net.stop, &self.robot.stop) else { return };
        while let Ok(Some(_)) = sub.try_recv() {
            if notifier.notify().is_ok() {
                self.status.stops += 1;
            }
        }
        let mut heard = false;
        let _ = listener.try_wait(|_| heard = true);
        if heard {
            self.screen.revoke();
            // The controller revokes whichever publisher it finds when it
            // takes the stop (at its next state): the old one goes now, the
            // new one comes once the controller has answered since.
            self.robot.command = None;
            self.reopen_after_ns = Some(monotonic_ns());
        }
    }

    /// After a stop: a new command publisher, once the controller answered
    /// a state it received well after the stop was heard (it has taken the
    /// stop by then); tried again on later answers while the slot is held.
    fn reopen_after(&mut self, answer_received_ns: u64) {
        let Some(heard_ns) = self.reopen_after_ns else { return };
        if answer_received_ns < heard_ns + REOPEN_MARGIN_NS {
            return;
        }
        self.robot.command = command_publisher(&self.robot.reader.streams.services.node, &self.robot.names).ok();
        if self.robot.command.is_some() {
            self.reopen_after_ns = None;
        }
    }

    fn publish_status(&mut self, now_ns: u64) {
        let s = &mut self.status;
        s.seq += 1;
        s.publish_time_ns = realtime_ns();
        let malformed = s.dropped.malformed;
        let not_taken = s.dropped.not_taken;
        s.dropped = DropCounts { malformed, not_taken, ..self.screen.dropped };
        (s.commander_id, s.commander_seq) = self.screen.commander(now_ns).unwrap_or_default();
        s.flags &= status_flags::COMMANDS_ENABLED;
        let listening = self.controller_listening();
        let s = &mut self.status;
        if listening {
            s.flags |= status_flags::CONTROLLER_LISTENING;
        }
        if self.robot.reader.streams.services.plant_connected() {
            s.flags |= status_flags::PLANT_PUBLISHING;
        }
        put(&self.net.status, &*s);
    }
}
