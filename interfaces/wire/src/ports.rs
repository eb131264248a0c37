//! The iceoryx2 ports of each role on one robot instance, set up in one
//! place: the node, the two sample services, the two wake-up events, the
//! ports, in the order that makes the protocol work (a controller listens
//! before it publishes; a plant refuses to be the second one).

use crate::command::MotionCommand;
use crate::exit::Exit;
use crate::samples::{StateSample, TorqueCommand};
use crate::services::{self, EventService, ServiceError, ServiceNames, StateService, TorqueService};
use iceoryx2::node::Node;
use iceoryx2::port::listener::Listener;
use iceoryx2::port::notifier::Notifier;
use iceoryx2::port::publisher::{Publisher, PublisherCreateError};
use iceoryx2::port::subscriber::Subscriber;
use iceoryx2::prelude::{ipc, PortFactory};

/// Why a role's ports could not be set up.
#[derive(Debug, thiserror::Error)]
pub enum PortError {
    /// A service could not be opened.
    #[error(transparent)]
    Service(#[from] ServiceError),
    /// A plant already publishes states on the instance (its process, where known).
    #[error(
        "another plant or hardware adapter{} already publishes state for robot instance `{instance}` \
         (one state publisher per instance); stop it or use another --instance",
        holder(*pid)
    )]
    SecondPlant {
        /// The robot instance.
        instance: String,
        /// The process holding the slot.
        pid: Option<i32>,
    },
    /// A controller already publishes torques on the instance (its process, where known).
    #[error(
        "another controller{} already publishes torques for robot instance `{instance}` \
         (one torque publisher per instance); stop it or use another --instance",
        holder(*pid)
    )]
    SecondController {
        /// The robot instance.
        instance: String,
        /// The process holding the slot.
        pid: Option<i32>,
    },
    /// A commander already drives the instance.
    #[error(
        "another commander (balbot drive, a bridge) already drives robot instance `{0}` \
         (one commander at a time); stop it first"
    )]
    SecondCommander(String),
    /// iceoryx2 refused a port.
    #[error("iceoryx2 {what}: {detail}")]
    Port {
        /// Which port.
        what: &'static str,
        /// iceoryx2's error.
        detail: String,
    },
}

/// " (pid N)" for a known holder of a slot.
impl PortError {
    /// [`Exit::SlotHeld`] for a held slot (not a bad configuration but a
    /// wait: a supervisor retries it with back-off once the holder, named
    /// in the message, may be gone), [`Exit::BadInput`] otherwise.
    pub fn exit(&self) -> Exit {
        match self {
            PortError::SecondPlant { .. } | PortError::SecondController { .. } => Exit::SlotHeld,
            _ => Exit::BadInput,
        }
    }
}

fn holder(pid: Option<i32>) -> String {
    pid.map_or(String::new(), |p| format!(" (pid {p})"))
}

fn port<E: core::fmt::Debug>(what: &'static str) -> impl FnOnce(E) -> PortError {
    move |e| PortError::Port { what, detail: format!("{e:?}") }
}

/// The services every role opens, kept alive with the ports.
pub struct Services {
    /// `balbot/<instance>/state`.
    pub state: StateService,
    /// `balbot/<instance>/torque`.
    pub torque: TorqueService,
    /// `balbot/<instance>/state/ready`.
    pub state_ready: EventService,
    /// `balbot/<instance>/torque/ready`.
    pub torque_ready: EventService,
    /// The process's node (its death frees the ports for a successor).
    pub node: Node<ipc::Service>,
}

impl Services {
    /// A node named `balbot-<role>-<instance>` and the instance's four services.
    pub fn open(role: &str, names: &ServiceNames) -> Result<Self, ServiceError> {
        let node = services::create_node(role, names)?;
        Ok(Self {
            state: services::state_service(&node, names)?,
            torque: services::torque_service(&node, names)?,
            state_ready: services::event_service(&node, &names.state_ready)?,
            torque_ready: services::event_service(&node, &names.torque_ready)?,
            node,
        })
    }

    /// A controller is connected: the torque service has a publisher. A
    /// controller creates its state subscriber first and its torque
    /// publisher last, so a publisher means it already listens (a monitor's
    /// subscriber alone is no controller).
    pub fn controller_connected(&self) -> bool {
        self.torque.dynamic_config().number_of_publishers() > 0
    }

    /// A plant (or adapter) publishes states on this instance.
    pub fn plant_connected(&self) -> bool {
        self.state.dynamic_config().number_of_publishers() > 0
    }
}

pub use crate::publisher::PublisherInfo;

/// The first publisher a service lists (balbot's have at most one); walks
/// the service's shared memory, no allocation.
pub fn first_publisher<T: core::fmt::Debug + iceoryx2::prelude::ZeroCopySend>(
    service: &iceoryx2::service::port_factory::publish_subscribe::PortFactory<ipc::Service, T, ()>,
) -> Option<PublisherInfo> {
    let mut found = None;
    service.dynamic_config().list_publishers(|d| {
        let pid = d.node_id.pid::<ipc::Service>().ok().map(|p| p.value());
        found = Some(PublisherInfo { id: d.publisher_id.value(), pid });
        iceoryx2::prelude::CallbackProgression::Stop
    });
    found
}

/// Whether a publisher with id `id` is still on the service.
fn has_publisher<T: core::fmt::Debug + iceoryx2::prelude::ZeroCopySend>(
    service: &iceoryx2::service::port_factory::publish_subscribe::PortFactory<ipc::Service, T, ()>,
    id: u128,
) -> bool {
    let mut present = false;
    service.dynamic_config().list_publishers(|d| {
        present = d.publisher_id.value() == id;
        if present {
            iceoryx2::prelude::CallbackProgression::Stop
        } else {
            iceoryx2::prelude::CallbackProgression::Continue
        }
    });
    present
}

impl Services {
    /// The torque service's publisher (the controller, or whoever holds its slot).
    pub fn torque_publisher(&self) -> Option<PublisherInfo> {
        first_publisher(&self.torque)
    }

    /// Whether torque publisher `id` is still there (its process alive, or
    /// not yet cleaned up).
    pub fn has_torque_publisher(&self, id: u128) -> bool {
        has_publisher(&self.torque, id)
    }

    /// The state service's publisher (the plant, or whoever holds its slot).
    pub fn state_publisher(&self) -> Option<PublisherInfo> {
        first_publisher(&self.state)
    }

    /// Whether state publisher `id` is still there.
    pub fn has_state_publisher(&self, id: u128) -> bool {
        has_publisher(&self.state, id)
    }
}

/// The plant's (or a hardware adapter's) ports.
pub struct PlantPorts {
    /// States, to the controller and any monitor.
    pub state: Publisher<ipc::Service, StateSample, ()>,
    /// Answers.
    pub torque: Subscriber<ipc::Service, TorqueCommand, ()>,
    /// Wakes the controller after a state.
    pub state_ready: Notifier<ipc::Service>,
    /// Woken after an answer.
    pub torque_ready: Listener<ipc::Service>,
    /// The services behind the ports.
    pub services: Services,
}

impl PlantPorts {
    /// Open the plant's side of robot `names`; refused when a plant already runs there.
    pub fn open(role: &str, names: &ServiceNames) -> Result<Self, PortError> {
        let services = Services::open(role, names)?;
        let state = services.state.publisher_builder().create().map_err(|e| match e {
            PublisherCreateError::ExceedsMaxSupportedPublishers => PortError::SecondPlant {
                instance: names.instance.clone(),
                pid: services.state_publisher().and_then(|p| p.pid),
            },
            other => PortError::Port { what: "state publisher", detail: format!("{other:?}") },
        })?;
        Ok(Self {
            torque: services.torque.subscriber_builder().create().map_err(port("torque subscriber"))?,
            state_ready: services.state_ready.notifier_builder().create().map_err(port("state notifier"))?,
            torque_ready: services.torque_ready.listener_builder().create().map_err(port("torque listener"))?,
            state,
            services,
        })
    }
}

/// The controller's (or a checker's, playing the controller) ports.
pub struct ControllerPorts {
    /// States.
    pub state: Subscriber<ipc::Service, StateSample, ()>,
    /// Answers, to the plant and any monitor.
    pub torque: Publisher<ipc::Service, TorqueCommand, ()>,
    /// Woken after a state.
    pub state_ready: Listener<ipc::Service>,
    /// Wakes the plant after an answer.
    pub torque_ready: Notifier<ipc::Service>,
    /// Peers the instance's services refused (another wire version) say so
    /// here: a plant that cannot open the state service is not silence.
    pub refused: Option<crate::refusal::RefusalListener>,
    /// The services behind the ports.
    pub services: Services,
}

impl ControllerPorts {
    /// Open the controller's side of robot `names`: the receiving side first
    /// (the plant starts its clock once the torque publisher exists, and its
    /// first state must find us listening), the publisher last; refused
    /// when a controller already runs there. Finish the process's own
    /// set-up (real-time settings, [`crate::wait::EventWait::calibrated`])
    /// before: a plant already waiting ticks from here on.
    pub fn open(role: &str, names: &ServiceNames) -> Result<Self, PortError> {
        let services = Services::open(role, names)?;
        let state = services.state.subscriber_builder().create().map_err(port("state subscriber"))?;
        let state_ready = services.state_ready.listener_builder().create().map_err(port("state listener"))?;
        let torque_ready = services.torque_ready.notifier_builder().create().map_err(port("torque notifier"))?;
        let refused = crate::refusal::RefusalListener::open(&services.node, names);
        let torque = services.torque.publisher_builder().create().map_err(|e| match e {
            PublisherCreateError::ExceedsMaxSupportedPublishers => PortError::SecondController {
                instance: names.instance.clone(),
                pid: services.torque_publisher().and_then(|p| p.pid),
            },
            other => PortError::Port { what: "torque publisher", detail: format!("{other:?}") },
        })?;
        Ok(Self { state, torque, state_ready, torque_ready, refused, services })
    }
}

/// A reader's ports (monitor, recorder, launcher): both streams, nothing written.
pub struct MonitorPorts {
    /// States.
    pub state: Subscriber<ipc::Service, StateSample, ()>,
    /// Answers.
    pub torque: Subscriber<ipc::Service, TorqueCommand, ()>,
    /// The services behind the ports.
    pub services: Services,
}

impl MonitorPorts {
    /// Subscribe to both streams of robot `names`.
    pub fn open(role: &str, names: &ServiceNames) -> Result<Self, PortError> {
        let services = Services::open(role, names)?;
        Ok(Self {
            state: services.state.subscriber_builder().create().map_err(port("state subscriber"))?,
            torque: services.torque.subscriber_builder().create().map_err(port("torque subscriber"))?,
            services,
        })
    }
}

/// Everything a reader of a whole robot takes (monitor, recorder, bridge):
/// both streams, the commands the controller is sent, both stats services.
pub struct ReaderPorts {
    /// States and answers.
    pub streams: MonitorPorts,
    /// Every command on the command service (whoever sent it).
    pub command: Subscriber<ipc::Service, MotionCommand, ()>,
    /// The plant's stats, then the controller's.
    pub stats: [Subscriber<ipc::Service, crate::stats::StatsSample, ()>; 2],
    /// The services behind the last three.
    pub services: (services::CommandService, services::StatsService, services::StatsService),
}

impl ReaderPorts {
    /// Subscribe to robot `names`' five sample services.
    pub fn open(role: &str, names: &ServiceNames) -> Result<Self, PortError> {
        let streams = MonitorPorts::open(role, names)?;
        let node = &streams.services.node;
        let command = services::command_service(node, names)?;
        let plant = services::stats_service(node, &names.stats_plant)?;
        let controller = services::stats_service(node, &names.stats_controller)?;
        Ok(Self {
            command: command.subscriber_builder().create().map_err(port("command subscriber"))?,
            stats: [
                plant.subscriber_builder().create().map_err(port("plant stats subscriber"))?,
                controller.subscriber_builder().create().map_err(port("controller stats subscriber"))?,
            ],
            services: (command, plant, controller),
            streams,
        })
    }
}

/// A commander's port (`balbot drive`, a bridge): one per instance.
pub struct CommanderPorts {
    /// Commands, to the controller.
    pub command: Publisher<ipc::Service, MotionCommand, ()>,
    /// Plant states, to follow the robot and its clock.
    pub state: Subscriber<ipc::Service, StateSample, ()>,
    /// Answers (the reference the controller tracks).
    pub torque: Subscriber<ipc::Service, TorqueCommand, ()>,
    /// The command service.
    pub command_service: services::CommandService,
    /// The services behind the ports.
    pub services: Services,
}

impl CommanderPorts {
    /// Open robot `names` for commanding; refused when another commander drives it.
    pub fn open(role: &str, names: &ServiceNames) -> Result<Self, PortError> {
        let services = Services::open(role, names)?;
        let (command_service, command) = command_publisher(&services.node, names)?;
        Ok(Self {
            command,
            state: services.state.subscriber_builder().create().map_err(port("state subscriber"))?,
            torque: services.torque.subscriber_builder().create().map_err(port("torque subscriber"))?,
            command_service,
            services,
        })
    }

    /// A controller takes commands: the command service has a subscriber.
    pub fn controller_listening(&self) -> bool {
        self.command_service.dynamic_config().number_of_subscribers() > 0
    }
}

/// The commander's publisher (refused while another commander holds the slot).
pub fn command_publisher(
    node: &Node<ipc::Service>,
    names: &ServiceNames,
) -> Result<(services::CommandService, Publisher<ipc::Service, MotionCommand, ()>), PortError> {
    let service = services::command_service(node, names)?;
    let publisher = service.publisher_builder().create().map_err(|e| match e {
        PublisherCreateError::ExceedsMaxSupportedPublishers => PortError::SecondCommander(names.instance.clone()),
        other => PortError::Port { what: "command publisher", detail: format!("{other:?}") },
    })?;
    Ok((service, publisher))
}

/// The controller's command subscriber, on its own node's services.
pub fn command_subscriber(
    node: &Node<ipc::Service>,
    names: &ServiceNames,
) -> Result<(services::CommandService, Subscriber<ipc::Service, MotionCommand, ()>), PortError> {
    let service = services::command_service(node, names)?;
    let subscriber = service.subscriber_builder().create().map_err(port("command subscriber"))?;
    Ok((service, subscriber))
}
