//! `balbot stop`: the operator's stop. The robot's controller stops it
//! (shaped, within its limits) and holds it, whoever holds the commander
//! slot; the commander that drove is no longer obeyed. It can only stop:
//! nothing here can move the robot. By the stop service (an event any
//! operator tool may notify) or, when no notifier slot is free or no
//! controller listens there, by SIGUSR2 to the instance's controller.

use anyhow::{Context, Result};
use balbot_wire::services::{self, ServiceNames};
use iceoryx2::prelude::PortFactory as _;

/// Stop robot `instance` through its bridge (`--zenoh`): the bridge
/// notifies the stop service, if this client may put on the stop key.
/// Returns the endpoint.
pub fn stop_remote(instance: &str, zenoh: &crate::source::ZenohArgs) -> Result<String> {
    let remote = zenoh.connect(instance)?.context("--zenoh is needed to stop through a bridge")?;
    let mut telemetry = remote.telemetry()?;
    let commander = remote.commander()?;
    // The stop has arrived when the bridge's status counts one more.
    let deadline = std::time::Instant::now() + REMOTE_STOP_TIMEOUT;
    let mut before = None;
    while std::time::Instant::now() < deadline {
        telemetry.drain(|_| {});
        if let Some(s) = telemetry.status {
            let base = *before.get_or_insert_with(|| {
                let _ = commander.stop();
                s.stops
            });
            if s.stops > base {
                return Ok(remote.endpoint.text().to_string());
            }
        }
        std::thread::sleep(std::time::Duration::from_millis(5));
    }
    anyhow::bail!(
        "the stop did not reach robot `{instance}` through {} within {} s: {}",
        remote.endpoint.text(),
        REMOTE_STOP_TIMEOUT.as_secs(),
        if before.is_none() {
            "no bridge status came (is `balbot bridge` running for this instance?)"
        } else {
            "the bridge counted no stop (is it run with --allow-commands, and may this client's user put on the stop key?)"
        }
    )
}

/// How long a remote stop waits for the bridge to count it.
const REMOTE_STOP_TIMEOUT: std::time::Duration = std::time::Duration::from_secs(3);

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
