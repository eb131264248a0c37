//! Where a reader of a whole robot (monitor, recorder) takes its samples
//! from: the robot's iceoryx2 services on this machine, or its bridge's
//! telemetry over Zenoh from another one. Both hand on the same samples
//! the same way, so the tools are the same tools either way.

pub use crate::remote::Received;
use crate::remote::{Remote, Telemetry};
use anyhow::{Context, Result};
pub use balbot_harness::zenoh_args::ZenohArgs;
use balbot_wire::ports::ReaderPorts;
use balbot_wire::services::ServiceNames;

/// Connect to the bridge of robot `instance`, if `--zenoh` was given.
pub fn connect(zenoh: &ZenohArgs, instance: &str) -> Result<Option<Remote>> {
    let Some(endpoint) = &zenoh.zenoh else { return Ok(None) };
    let remote = Remote::connect(endpoint, zenoh.zenoh_config.as_deref(), instance)
        .with_context(|| format!("reaching robot `{instance}` over Zenoh at {endpoint}"))?;
    Ok(Some(remote))
}

pub enum Source {
    Local(Box<ReaderPorts>),
    Remote { telemetry: Box<Telemetry>, remote: Box<Remote> },
}

impl Source {
    /// Robot `instance`, locally or (with `--zenoh`) through its bridge;
    /// `role` names the local node.
    pub fn attach(role: &str, instance: &str, zenoh: &ZenohArgs) -> Result<Self> {
        if let Some(remote) = connect(zenoh, instance)? {
            return Ok(Source::Remote { telemetry: Box::new(remote.telemetry()?), remote: Box::new(remote) });
        }
        let names = ServiceNames::new(instance)?;
        Ok(Source::Local(Box::new(ReaderPorts::open(role, &names)?)))
    }

    /// Where the samples come from, for messages.
    pub fn origin(&self, instance: &str) -> String {
        match self {
            Source::Local(_) => format!("balbot/{instance}/state"),
            Source::Remote { remote, .. } => {
                format!("its bridge at {} ({})", remote.endpoint.text(), remote.keys.state)
            }
        }
    }

    /// Every sample of the robot comes (no decimation): only local.
    pub fn is_complete(&self) -> bool {
        matches!(self, Source::Local(_))
    }

    /// Hand on every sample waiting, in order per service.
    pub fn drain(&mut self, mut each: impl FnMut(Received)) -> Result<()> {
        match self {
            Source::Remote { telemetry, .. } => {
                telemetry.drain(each);
                Ok(())
            }
            Source::Local(p) => {
                while let Some(s) = p.streams.state.receive().context("receiving states")? {
                    each(Received::State(*s));
                }
                while let Some(t) = p.streams.torque.receive().context("receiving torques")? {
                    each(Received::Torque(*t));
                }
                while let Some(c) = p.command.receive().context("receiving commands")? {
                    each(Received::Command(*c));
                }
                for sub in &p.stats {
                    while let Some(s) = sub.receive().context("receiving stats")? {
                        each(Received::Stats(*s));
                    }
                }
                Ok(())
            }
        }
    }
}
