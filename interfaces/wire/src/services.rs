//! iceoryx2 service names and quality of service for one robot instance.
//!
//! Both processes open every service through these functions, so the
//! settings cannot diverge (iceoryx2 refuses to open a service whose stored
//! settings are smaller than the ones requested). Everything here runs before
//! a loop starts.

use crate::command::{MotionCommand, COMMAND_TYPE_NAME};
use crate::refusal::{self, RefusalReason};
use crate::samples::{StateSample, TorqueCommand, STATE_TYPE_NAME, TORQUE_TYPE_NAME};
use crate::stats::{StatsSample, STATS_TYPE_NAME};
use iceoryx2::node::Node;
use iceoryx2::prelude::*;
use iceoryx2::service::builder::event::{EventOpenError, EventOpenOrCreateError};
use iceoryx2::service::builder::publish_subscribe::{PublishSubscribeOpenError, PublishSubscribeOpenOrCreateError};
use iceoryx2::service::port_factory::{event, publish_subscribe};

/// Root of every balbot service name.
pub const NAMESPACE: &str = "balbot";
/// The instance `balbot run` and the binaries use unless told otherwise.
pub const DEFAULT_INSTANCE: &str = "robot0";

/// One state publisher (the plant or a hardware adapter), one torque
/// publisher (the controller): a second one is refused by iceoryx2 itself.
pub const MAX_PUBLISHERS: usize = 1;
/// The peer plus monitors (loggers, dashboards, conformance checkers).
pub const MAX_SUBSCRIBERS: usize = 8;
/// A late subscriber gets the newest sample at once.
pub const HISTORY_SIZE: usize = 1;
/// Samples a subscriber may queue before the oldest is dropped (safe
/// overflow: the publisher never blocks). Room for a 128-period stall of the
/// peer (12.8 ms at 10 kHz; stalls of several ms are seen on virtual
/// machines), so every sample is still received and answered.
pub const SUBSCRIBER_BUFFER: usize = 128;
/// Nodes that may share one service (plant, controller, monitors).
pub const MAX_NODES: usize = 16;
/// Notifiers per wake-up event (the publisher of the matching samples; a
/// test harness may add one).
pub const MAX_NOTIFIERS: usize = 2;
/// Listeners per wake-up event.
pub const MAX_LISTENERS: usize = 8;

/// The attribute every balbot sample service is created with, and required
/// on open: a service someone else created (another program, or a process
/// that pre-created it with its own settings) lacks it and is refused.
pub const WIRE_ATTRIBUTE_KEY: &str = "balbot.wire";
/// The attribute's value: the contract's version (the sample type names
/// carry their own).
pub const WIRE_ATTRIBUTE_VALUE: &str = "1";

pub use crate::command::COMMAND_BUFFER;

/// The state service (`balbot/<instance>/state`).
pub type StateService = publish_subscribe::PortFactory<ipc::Service, StateSample, ()>;
/// The torque service (`balbot/<instance>/torque`).
pub type TorqueService = publish_subscribe::PortFactory<ipc::Service, TorqueCommand, ()>;
/// A stats service (`balbot/<instance>/stats/…`).
pub type StatsService = publish_subscribe::PortFactory<ipc::Service, StatsSample, ()>;
/// A stats subscriber gets the newest at once and keeps a second's worth.
pub const STATS_BUFFER: usize = 16;

/// Open (or create) a stats service (`names.stats_plant` or
/// `names.stats_controller`), from any iceoryx2 service variant (the stats
/// writer thread publishes through `ipc_threadsafe`).
pub fn stats_service<S: iceoryx2::service::Service>(
    node: &Node<S>,
    name: &str,
) -> Result<publish_subscribe::PortFactory<S, StatsSample, ()>, ServiceError> {
    sample_service(node, name, STATS_TYPE_NAME, HISTORY_SIZE, STATS_BUFFER)
}

/// The command service (`balbot/<instance>/command`).
pub type CommandService = publish_subscribe::PortFactory<ipc::Service, MotionCommand, ()>;
/// A wake-up event service (`…/state/ready`, `…/torque/ready`).
pub type EventService = event::PortFactory<ipc::Service>;

/// Why a service could not be set up.
#[derive(Debug, thiserror::Error)]
pub enum ServiceError {
    /// The instance name cannot be part of a service name.
    #[error("invalid robot instance name `{0}`: use letters, digits, '-' and '_'")]
    InvalidInstance(String),
    /// The service exists with another payload type: a peer of another wire version.
    #[error(
        "service `{service}` carries `{theirs}` but this build speaks `{ours}`: \
         the peer was built against an incompatible balbot wire version"
    )]
    WireMismatch {
        /// The service's name.
        service: String,
        /// This build's type name.
        ours: &'static str,
        /// The existing service's type name and size.
        theirs: String,
    },
    /// The service exists, but not as balbot creates it: it was made by
    /// another program (no balbot attribute) or with another setting (a
    /// second publisher slot would let a foreign process publish beside
    /// balbot's own).
    #[error(
        "service `{service}` exists with {setting} = {found}, not balbot's {expected}: another process created it; \
         stop that process (iceoryx2 removes a service when its last user goes) and start again"
    )]
    Foreign {
        /// The service's name.
        service: String,
        /// The setting that differs.
        setting: &'static str,
        /// What the existing service has.
        found: String,
        /// What balbot creates.
        expected: String,
    },
    /// balbot's iceoryx2 configuration file cannot be used.
    #[error("iceoryx2 configuration {file}: {reason} (set {env} to a readable iceoryx2 TOML file, or unset it)", env = crate::iceoryx::CONFIG_ENV)]
    Config {
        /// The file (or "iceoryx2's defaults").
        file: String,
        /// Why.
        reason: String,
    },
    /// The iceoryx2 root directory is not this user's alone.
    #[error(
        "iceoryx2 root `{root}` {reason}: another user could replace balbot's services there; \
         use a root this user owns (docs/security.md)"
    )]
    UnsafeRoot {
        /// The root path.
        root: String,
        /// What is wrong with it.
        reason: String,
    },
    /// iceoryx2 refused the service or the node.
    #[error("service `{service}`: {detail}")]
    Setup {
        /// The service's (or node's) name.
        service: String,
        /// iceoryx2's error.
        detail: String,
    },
}

/// The service names of one robot instance.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ServiceNames {
    /// The robot instance (`--instance`).
    pub instance: String,
    /// `balbot/<instance>/state`: [`StateSample`]s, plant → controller.
    pub state: String,
    /// `balbot/<instance>/torque`: [`TorqueCommand`]s, controller → plant.
    pub torque: String,
    /// `balbot/<instance>/state/ready`: wakes the controller after a state.
    pub state_ready: String,
    /// `balbot/<instance>/torque/ready`: wakes the plant after a torque.
    pub torque_ready: String,
    /// `balbot/<instance>/command`: [`MotionCommand`]s, commander → controller.
    pub command: String,
    /// `balbot/<instance>/stop`: the operator's stop (an event; the
    /// controller listens, anyone may notify).
    pub stop: String,
    /// `balbot/<instance>/stats/plant`: the plant's [`StatsSample`]s at 10 Hz.
    pub stats_plant: String,
    /// `balbot/<instance>/stats/controller`: the controller's.
    pub stats_controller: String,
    /// `balbot/<instance>/refused`: a peer a sample service refused says
    /// so here ([`crate::refusal`]).
    pub refused: String,
}

impl ServiceNames {
    /// The names of robot `instance`: letters, digits, '-' and '_', at most 64.
    pub fn new(instance: &str) -> Result<Self, ServiceError> {
        let ok = !instance.is_empty()
            && instance.len() <= 64
            && instance.chars().all(|c| c.is_ascii_alphanumeric() || c == '-' || c == '_');
        if !ok {
            return Err(ServiceError::InvalidInstance(instance.to_string()));
        }
        let base = format!("{NAMESPACE}/{instance}");
        Ok(Self {
            instance: instance.to_string(),
            state: format!("{base}/state"),
            torque: format!("{base}/torque"),
            state_ready: format!("{base}/state/ready"),
            torque_ready: format!("{base}/torque/ready"),
            command: format!("{base}/command"),
            stop: format!("{base}/stop"),
            stats_plant: format!("{base}/stats/plant"),
            stats_controller: format!("{base}/stats/controller"),
            refused: format!("{base}/{}", refusal::REFUSED_SUFFIX),
        })
    }
}

fn service_name(name: &str) -> Result<ServiceName, ServiceError> {
    ServiceName::new(name).map_err(|e| ServiceError::Setup { service: name.to_string(), detail: format!("{e:?}") })
}

/// The payload type name an existing service was created with.
fn existing_payload_type(service: &str) -> Option<String> {
    let name = ServiceName::new(service).ok()?;
    let details =
        ipc::Service::details(&name, crate::iceoryx::config().ok()?, MessagingPattern::PublishSubscribe).ok()??;
    let payload = &details.static_details.publish_subscribe().message_type_details().payload;
    Some(format!("{} ({} bytes)", payload.type_name(), payload.size()))
}

fn pubsub_error(service: &str, ours: &'static str, e: PublishSubscribeOpenOrCreateError) -> ServiceError {
    match e {
        PublishSubscribeOpenOrCreateError::PublishSubscribeOpenError(
            PublishSubscribeOpenError::IncompatibleAttributes,
        ) => ServiceError::Foreign {
            service: service.to_string(),
            setting: "attributes",
            found: "no balbot attribute".to_string(),
            expected: format!("{WIRE_ATTRIBUTE_KEY} = {WIRE_ATTRIBUTE_VALUE}"),
        },
        PublishSubscribeOpenOrCreateError::PublishSubscribeOpenError(PublishSubscribeOpenError::IncompatibleTypes) => {
            ServiceError::WireMismatch {
                service: service.to_string(),
                ours,
                theirs: existing_payload_type(service).unwrap_or_else(|| "an unknown type".to_string()),
            }
        }
        other => ServiceError::Setup { service: service.to_string(), detail: format!("{other:?}") },
    }
}

/// balbot's attribute, required on open and set on create.
fn wire_attribute(service: &str) -> Result<AttributeVerifier, ServiceError> {
    let setup = |detail: String| ServiceError::Setup { service: service.to_string(), detail };
    let key = WIRE_ATTRIBUTE_KEY.try_into().map_err(|e| setup(format!("attribute key: {e:?}")))?;
    let value = WIRE_ATTRIBUTE_VALUE.try_into().map_err(|e| setup(format!("attribute value: {e:?}")))?;
    AttributeVerifier::new().require(&key, &value).map_err(|e| setup(format!("attribute: {e:?}")))
}

/// Open (or create) a sample service with balbot's QoS — the one place it
/// is set — and refuse one that is not balbot's: without its attribute, or
/// with room for more than one publisher (iceoryx2 opens a service whose
/// limits are larger than asked; for the publisher slot that is a hole).
fn sample_service<S: iceoryx2::service::Service, T: core::fmt::Debug + ZeroCopySend>(
    node: &Node<S>,
    name: &str,
    type_name: &'static str,
    history: usize,
    buffer: usize,
) -> Result<publish_subscribe::PortFactory<S, T, ()>, ServiceError> {
    let service = node
        .service_builder(&service_name(name)?)
        .publish_subscribe::<T>()
        .max_publishers(MAX_PUBLISHERS)
        .max_subscribers(MAX_SUBSCRIBERS)
        .history_size(history)
        .subscriber_max_buffer_size(buffer)
        .enable_safe_overflow(true)
        .max_nodes(MAX_NODES)
        .open_or_create_with_attributes(&wire_attribute(name)?)
        .map_err(|e| {
            let error = pubsub_error(name, type_name, e);
            match &error {
                ServiceError::WireMismatch { .. } => refusal::announce(node, name, RefusalReason::Types),
                ServiceError::Foreign { .. } => refusal::announce(node, name, RefusalReason::Attributes),
                _ => {}
            }
            error
        })?;
    let publishers = service.static_config().max_publishers();
    if publishers != MAX_PUBLISHERS {
        refusal::announce(node, name, RefusalReason::Publishers);
        return Err(ServiceError::Foreign {
            service: name.to_string(),
            setting: "max_publishers",
            found: publishers.to_string(),
            expected: MAX_PUBLISHERS.to_string(),
        });
    }
    Ok(service)
}

/// Open (or create) the state service.
pub fn state_service(node: &Node<ipc::Service>, names: &ServiceNames) -> Result<StateService, ServiceError> {
    sample_service(node, &names.state, STATE_TYPE_NAME, HISTORY_SIZE, SUBSCRIBER_BUFFER)
}

/// Open (or create) the torque service.
pub fn torque_service(node: &Node<ipc::Service>, names: &ServiceNames) -> Result<TorqueService, ServiceError> {
    sample_service(node, &names.torque, TORQUE_TYPE_NAME, HISTORY_SIZE, SUBSCRIBER_BUFFER)
}

/// Open (or create) the command service: one commander, a history as deep
/// as its buffer.
pub fn command_service(node: &Node<ipc::Service>, names: &ServiceNames) -> Result<CommandService, ServiceError> {
    sample_service(node, &names.command, COMMAND_TYPE_NAME, COMMAND_BUFFER, COMMAND_BUFFER)
}

/// Open (or create) a wake-up event service.
pub fn event_service(node: &Node<ipc::Service>, name: &str) -> Result<EventService, ServiceError> {
    node.service_builder(&service_name(name)?)
        .event()
        .max_notifiers(MAX_NOTIFIERS)
        .max_listeners(MAX_LISTENERS)
        .max_nodes(MAX_NODES)
        .open_or_create()
        .map_err(|e| {
            let detail = match e {
                EventOpenOrCreateError::EventOpenError(EventOpenError::IncompatibleMessagingPattern) => {
                    "exists with another messaging pattern".to_string()
                }
                other => format!("{other:?}"),
            };
            ServiceError::Setup { service: name.to_string(), detail }
        })
}

/// Notifiers the stop service admits: every operator tool that may want to
/// stop the robot at once (a slot a squatter holds is one less, and
/// `balbot stop` falls back to a signal).
pub const STOP_NOTIFIERS: usize = 16;

/// Open (or create) the operator's stop event.
pub fn stop_service(node: &Node<ipc::Service>, names: &ServiceNames) -> Result<EventService, ServiceError> {
    node.service_builder(&service_name(&names.stop)?)
        .event()
        .max_notifiers(STOP_NOTIFIERS)
        .max_listeners(MAX_LISTENERS)
        .max_nodes(MAX_NODES)
        .open_or_create()
        .map_err(|e| ServiceError::Setup { service: names.stop.clone(), detail: format!("{e:?}") })
}

/// A node for one balbot process. Signal handling stays with the process
/// (its loop checks a flag), so iceoryx2 installs none.
pub fn create_node(role: &str, names: &ServiceNames) -> Result<Node<ipc::Service>, ServiceError> {
    create_node_of::<ipc::Service>(role, names)
}

/// [`create_node`] for another iceoryx2 service variant (e.g. `ipc_threadsafe`
/// for ports that move to another thread).
pub fn create_node_of<S: iceoryx2::service::Service>(
    role: &str,
    names: &ServiceNames,
) -> Result<Node<S>, ServiceError> {
    // iceoryx2 logs at info by default (e.g. that it uses its built-in config);
    // keep its warnings and errors, let IOX2_LOG_LEVEL ask for more.
    set_log_level_from_env_or(LogLevel::Error);
    let node_name = format!("balbot-{role}-{}", names.instance);
    let name = NodeName::new(&node_name)
        .map_err(|e| ServiceError::Setup { service: node_name.clone(), detail: format!("node name: {e:?}") })?;
    let config = crate::iceoryx::config()?;
    NodeBuilder::new()
        .config(config)
        .name(&name)
        .signal_handling_mode(SignalHandlingMode::Disabled)
        .create::<S>()
        .map_err(|e| ServiceError::Setup { service: node_name, detail: format!("node: {e:?}") })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_live_under_the_instance() {
        let n = ServiceNames::new("lab-3").unwrap();
        assert_eq!(n.state, "balbot/lab-3/state");
        assert_eq!(n.torque_ready, "balbot/lab-3/torque/ready");
        assert!(ServiceNames::new("a/b").is_err());
        assert!(ServiceNames::new("").is_err());
        assert_eq!(Some(n.refused), refusal::event_name_for(&n.state));
    }

    /// A state service of another wire version exists: opening it is refused
    /// with WireMismatch, and the refusal reaches the instance's listener.
    #[test]
    fn a_refused_peer_announces_itself() {
        #[derive(Debug, Clone, Copy, ZeroCopySend)]
        #[type_name("balbot::StateSample::v2")]
        #[repr(C)]
        struct OldState {
            seq: u64,
        }
        let names = ServiceNames::new(&format!("refusal-{}", std::process::id())).unwrap();
        let node = create_node("old-plant", &names).unwrap();
        let listener = refusal::RefusalListener::open(&node, &names).unwrap();
        let _old = sample_service::<_, OldState>(&node, &names.state, "balbot::StateSample::v2", 1, 8).unwrap();
        let Err(err) = state_service(&node, &names) else { panic!("another payload type is refused") };
        assert!(matches!(err, ServiceError::WireMismatch { .. }), "{err}");
        assert!(err.to_string().contains("balbot::StateSample::v2"), "{err}");
        let mut heard = Vec::new();
        listener.take(|r| heard.push(r));
        assert_eq!(
            heard,
            [refusal::Refusal {
                wire_version: crate::WIRE_VERSION,
                service: refusal::RefusedService::State,
                reason: RefusalReason::Types
            }]
        );
    }
}
