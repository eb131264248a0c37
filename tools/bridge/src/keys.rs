//! The bridge's key expressions on Zenoh, one robot instance under
//! `balbot/<instance>/…` (the same names as its iceoryx2 services, so a
//! reader of one finds the other). What flows on each is in `docs/bridge.md`.

use balbot_wire::services::{ServiceError, ServiceNames, NAMESPACE};

/// Every key of one robot.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Keys {
    /// The robot instance.
    pub instance: String,
    /// Out: [`balbot_wire::StateSample`] bytes, decimated to the telemetry rate.
    pub state: String,
    /// Out: the [`balbot_wire::TorqueCommand`] answering each state sent.
    pub torque: String,
    /// Out: the plant's [`balbot_wire::StatsSample`]s, as they come (10 Hz).
    pub stats_plant: String,
    /// Out: the controller's.
    pub stats_controller: String,
    /// Out: every [`balbot_wire::MotionCommand`] the robot's command service carried.
    pub goals: String,
    /// Out: the bridge's own [`crate::message::BridgeStatus`], at 5 Hz.
    pub bridge: String,
    /// In: [`crate::message::RemoteCommand`]s (only with commanding on, and
    /// only from clients Zenoh's access control lets put here).
    pub command: String,
    /// In: any payload stops the robot (the operator's stop).
    pub stop: String,
}

impl Keys {
    /// The keys of robot `instance` (the instance rules of the iceoryx2 names).
    pub fn new(instance: &str) -> Result<Self, ServiceError> {
        let names = ServiceNames::new(instance)?;
        let base = format!("{NAMESPACE}/{}", names.instance);
        Ok(Self {
            instance: names.instance,
            state: format!("{base}/state"),
            torque: format!("{base}/torque"),
            stats_plant: format!("{base}/stats/plant"),
            stats_controller: format!("{base}/stats/controller"),
            goals: format!("{base}/goals"),
            bridge: format!("{base}/bridge"),
            command: format!("{base}/command"),
            stop: format!("{base}/stop"),
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn keys_live_under_the_instance_like_the_services() {
        let k = Keys::new("lab-3").unwrap();
        let n = ServiceNames::new("lab-3").unwrap();
        assert_eq!((k.state.as_str(), k.command.as_str()), (n.state.as_str(), n.command.as_str()));
        assert_eq!(k.stats_controller, n.stats_controller);
        assert_eq!(k.goals, "balbot/lab-3/goals");
        assert!(Keys::new("a/*").is_err(), "no wildcard can be an instance");
    }
}
