//! A peer refused by a service says so, where the process that created the
//! service can hear it.
//!
//! iceoryx2 refuses to open a service whose payload type or attributes
//! differ from the ones it was created with — a plant built against another
//! wire version gets `IncompatibleTypes` and exits, which is right — but
//! the process that created the service learns nothing: a controller
//! started first would wait for that plant forever, silently. So a refused
//! balbot process notifies the instance's refusal event
//! (`balbot/<instance>/refused`) before it exits, and the controller tells
//! its operator which wire version was turned away from which service.
//!
//! This event is the one part of the contract that must never change with
//! the wire version: its name, its settings ([`EVENT_ID_MAX`],
//! [`MAX_NOTIFIERS`], ...) and the [`Refusal`] encoding are fixed, so a peer
//! of any later version can reach a controller of any other. Peers built
//! before it (wire 3 included), and programs that do not use balbot's wire
//! or the Python kit, are refused without saying so.

#[cfg(feature = "ipc")]
use iceoryx2::node::Node;
#[cfg(feature = "ipc")]
use iceoryx2::port::listener::Listener;
#[cfg(feature = "ipc")]
use iceoryx2::prelude::*;
#[cfg(feature = "ipc")]
use iceoryx2::service::port_factory::event;

/// The event's name under the instance: `balbot/<instance>/refused`.
pub const REFUSED_SUFFIX: &str = "refused";
/// Largest event id: 8 bits of wire version, 2 of service, 2 of reason.
pub const EVENT_ID_MAX: usize = 0xfff;
/// Refused processes are short-lived; room for several at once.
pub const MAX_NOTIFIERS: usize = 16;
/// The controller, and a monitor or two.
pub const MAX_LISTENERS: usize = 4;
/// Nodes that may share the event.
pub const MAX_NODES: usize = 24;

/// The service a peer was refused by.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum RefusedService {
    /// `…/state`.
    State = 0,
    /// `…/torque`.
    Torque = 1,
    /// `…/command`.
    Command = 2,
    /// `…/stats/…`.
    Stats = 3,
}

impl RefusedService {
    /// The service a name belongs to (None: not a sample service).
    pub fn of(service_name: &str) -> Option<Self> {
        let tail = service_name.splitn(3, '/').nth(2)?;
        Some(match tail {
            "state" => Self::State,
            "torque" => Self::Torque,
            "command" => Self::Command,
            t if t.starts_with("stats/") => Self::Stats,
            _ => return None,
        })
    }

    /// Its name under the instance.
    pub fn name(self) -> &'static str {
        match self {
            Self::State => "state",
            Self::Torque => "torque",
            Self::Command => "command",
            Self::Stats => "stats",
        }
    }
}

/// Why the peer was refused.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum RefusalReason {
    /// The service carries another payload type (another wire version).
    Types = 0,
    /// The service has other attributes (another attribute version, or
    /// one the peer does not recognise as balbot's).
    Attributes = 1,
    /// The service has another publisher limit.
    Publishers = 2,
}

impl RefusalReason {
    /// In words.
    pub fn describe(self) -> &'static str {
        match self {
            Self::Types => "it speaks another payload type",
            Self::Attributes => "its wire attribute differs",
            Self::Publishers => "its publisher limit differs",
        }
    }
}

/// One refused open: who (its wire version), where, why.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Refusal {
    /// The refused peer's [`crate::WIRE_VERSION`] (saturated at 255).
    pub wire_version: u32,
    /// The service that refused it.
    pub service: RefusedService,
    /// Why.
    pub reason: RefusalReason,
}

impl Refusal {
    /// The event id that carries it: `version << 4 | service << 2 | reason`.
    pub fn event_id(&self) -> usize {
        (self.wire_version.min(255) as usize) << 4 | (self.service as usize) << 2 | self.reason as usize
    }

    /// The refusal an event id carries (None: an id this version cannot read).
    pub fn from_event_id(id: usize) -> Option<Self> {
        if id > EVENT_ID_MAX {
            return None;
        }
        let service = match (id >> 2) & 3 {
            0 => RefusedService::State,
            1 => RefusedService::Torque,
            2 => RefusedService::Command,
            _ => RefusedService::Stats,
        };
        let reason = match id & 3 {
            0 => RefusalReason::Types,
            1 => RefusalReason::Attributes,
            2 => RefusalReason::Publishers,
            _ => return None,
        };
        Some(Self { wire_version: (id >> 4) as u32, service, reason })
    }
}

/// The refusal event's name for the instance a service name is under
/// (`balbot/<instance>/…` → `balbot/<instance>/refused`).
pub fn event_name_for(service_name: &str) -> Option<String> {
    let mut parts = service_name.splitn(3, '/');
    let (root, instance) = (parts.next()?, parts.next()?);
    Some(format!("{root}/{instance}/{REFUSED_SUFFIX}"))
}

#[cfg(feature = "ipc")]
/// Open (or create) the refusal event of the instance `service_name` is under.
pub fn refusal_event<S: iceoryx2::service::Service>(
    node: &Node<S>,
    service_name: &str,
) -> Option<event::PortFactory<S>> {
    let name = ServiceName::new(&event_name_for(service_name)?).ok()?;
    node.service_builder(&name)
        .event()
        .event_id_max_value(EVENT_ID_MAX)
        .max_notifiers(MAX_NOTIFIERS)
        .max_listeners(MAX_LISTENERS)
        .max_nodes(MAX_NODES)
        .disable_notifier_created_event()
        .disable_notifier_dropped_event()
        .disable_notifier_dead_event()
        .open_or_create()
        .ok()
}

#[cfg(feature = "ipc")]
/// Tell the instance's listeners this process was refused by `service_name`.
/// Best effort, during set-up only: the process is about to exit with the
/// refusal as its error either way.
pub fn announce<S: iceoryx2::service::Service>(node: &Node<S>, service_name: &str, reason: RefusalReason) {
    let Some(service) = RefusedService::of(service_name) else { return };
    let Some(event) = refusal_event(node, service_name) else { return };
    let refusal = Refusal { wire_version: crate::WIRE_VERSION, service, reason };
    if let Ok(notifier) = event.notifier_builder().create() {
        let _ = notifier.notify_with_custom_event_id(EventId::new(refusal.event_id()));
    }
}

#[cfg(feature = "ipc")]
/// Hears the refusals of one instance.
pub struct RefusalListener {
    listener: Listener<ipc::Service>,
    _event: event::PortFactory<ipc::Service>,
}

#[cfg(feature = "ipc")]
impl RefusalListener {
    /// Listen to `names`' instance (None: the event cannot be opened, e.g.
    /// a future version changed its settings; refusals then go unheard).
    pub fn open(node: &Node<ipc::Service>, names: &crate::services::ServiceNames) -> Option<Self> {
        let event = refusal_event(node, &names.state)?;
        let listener = event.listener_builder().create().ok()?;
        Some(Self { listener, _event: event })
    }

    /// Every refusal waiting, without blocking (one call however many).
    pub fn take(&self, mut each: impl FnMut(Refusal)) {
        let _ = self.listener.try_wait(|a| {
            if let Some(r) = Refusal::from_event_id(a.id.as_value()) {
                each(r);
            }
        });
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_refusal_survives_its_event_id() {
        for v in [0, 1, 3, 200, 255] {
            for service in
                [RefusedService::State, RefusedService::Torque, RefusedService::Command, RefusedService::Stats]
            {
                for reason in [RefusalReason::Types, RefusalReason::Attributes, RefusalReason::Publishers] {
                    let r = Refusal { wire_version: v, service, reason };
                    assert!(r.event_id() <= EVENT_ID_MAX);
                    assert_eq!(Refusal::from_event_id(r.event_id()), Some(r));
                }
            }
        }
        // Worked by hand: version 2, torque (1), attributes (1).
        assert_eq!(
            Refusal::from_event_id(0x25).map(|r| (r.wire_version, r.service, r.reason)),
            Some((2, RefusedService::Torque, RefusalReason::Attributes))
        );
        assert_eq!(Refusal::from_event_id(0x23), None, "reason 3 is not defined");
        assert_eq!(Refusal::from_event_id(EVENT_ID_MAX + 1), None);
    }

    #[test]
    fn names_map_to_services_and_the_instance_event() {
        assert_eq!(RefusedService::of("balbot/r0/state"), Some(RefusedService::State));
        assert_eq!(RefusedService::of("balbot/r0/stats/plant"), Some(RefusedService::Stats));
        assert_eq!(RefusedService::of("balbot/r0/state/ready"), None);
        assert_eq!(event_name_for("balbot/r0/stats/plant").as_deref(), Some("balbot/r0/refused"));
    }
}
