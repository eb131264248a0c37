//! Where a reader of a whole robot (monitor, recorder) takes its samples
//! from: the robot's iceoryx2 services on this machine, or its bridge's
//! telemetry over Zenoh from another one. Both hand on the same samples
//! the same way, so the tools are the same tools either way.

use anyhow::{Context, Result};
pub use balbot_bridge::remote::Received;
use balbot_bridge::remote::{Remote, Telemetry};
use balbot_wire::ports::ReaderPorts;
use balbot_wire::services::ServiceNames;
use clap::Args;
use std::path::PathBuf;

/// `--zenoh ENDPOINT [--zenoh-config FILE]`: reach the robot through its bridge.
#[derive(Debug, Clone, Default, Args)]
pub struct ZenohArgs {
    /// Reach the robot over Zenoh through its bridge (`balbot bridge`) at
    /// ENDPOINT, e.g. tcp/192.168.1.20:7447, instead of on this machine.
    #[arg(long, value_name = "ENDPOINT")]
    pub zenoh: Option<String>,
    /// A Zenoh configuration file for that session (credentials, TLS).
    #[arg(long, value_name = "FILE", requires = "zenoh")]
    pub zenoh_config: Option<PathBuf>,
}

impl ZenohArgs {
    /// Connect to the bridge of robot `instance`, if `--zenoh` was given.
    pub fn connect(&self, instance: &str) -> Result<Option<Remote>> {
        let Some(endpoint) = &self.zenoh else { return Ok(None) };
        let remote = Remote::connect(endpoint, self.zenoh_config.as_deref(), instance)
            .with_context(|| format!("reaching robot `{instance}` over Zenoh at {endpoint}"))?;
        Ok(Some(remote))
    }
}

pub enum Source {
    Local(Box<ReaderPorts>),
    Remote { telemetry: Box<Telemetry>, remote: Box<Remote> },
}

impl Source {
    /// Robot `instance`, locally or (with `--zenoh`) through its bridge;
    /// `role` names the local node.
    pub fn attach(role: &str, instance: &str, zenoh: &ZenohArgs) -> Result<Self> {
        if let Some(remote) = zenoh.connect(instance)? {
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
