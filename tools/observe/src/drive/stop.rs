//! `balbot stop --zenoh`: the operator's stop through the robot's bridge
//! (`balbot-drive --stop`; `balbot stop` on the robot's own machine needs
//! no network and runs in the launcher).

use anyhow::{Context, Result};

/// Stop robot `instance` through its bridge (`--zenoh`): the bridge
/// notifies the stop service, if this client may put on the stop key.
/// Returns the endpoint.
pub fn stop_remote(instance: &str, zenoh: &balbot_harness::zenoh_args::ZenohArgs) -> Result<String> {
    let remote =
        balbot_bridge::source::connect(zenoh, instance)?.context("--zenoh is needed to stop through a bridge")?;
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
