//! `balbot stop`: the operator's stop. The robot's controller stops it
//! (shaped, within its limits) and holds it, whoever holds the commander
//! slot; the commander that drove is no longer obeyed. It can only stop:
//! nothing here can move the robot. By the stop service (an event any
//! operator tool may notify) or, when no notifier slot is free or no
//! controller listens there, by SIGUSR2 to the instance's controller.

use anyhow::{Context, Result};
use balbot_wire::services::{self, ServiceNames};
use iceoryx2::prelude::PortFactory as _;

/// How the stop reached the controller.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Sent {
    Event,
    Signal { pid: i32 },
}

/// Stop robot `instance`.
pub fn stop(instance: &str) -> Result<Sent> {
    let names = ServiceNames::new(instance)?;
    if by_event(&names).is_ok() {
        return Ok(Sent::Event);
    }
    let pid = balbot_harness::child::find_process("balbot-controller", instance)
        .with_context(|| format!("no controller runs on robot instance `{instance}`: nothing to stop"))?;
    balbot_harness::child::signal_pid(pid, libc::SIGUSR2);
    Ok(Sent::Signal { pid })
}

fn by_event(names: &ServiceNames) -> Result<()> {
    let node = services::create_node("stop", names)?;
    let service = services::stop_service(&node, names)?;
    anyhow::ensure!(service.dynamic_config().number_of_listeners() > 0, "no controller listens");
    let notifier = service.notifier_builder().create().map_err(|e| anyhow::anyhow!("stop notifier: {e:?}"))?;
    notifier.notify().map_err(|e| anyhow::anyhow!("stop notify: {e:?}"))?;
    Ok(())
}
