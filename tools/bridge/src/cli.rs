//! `balbot bridge` (the binary `balbot-bridge`): one robot on Zenoh, for
//! tools on other machines; this is its command line.

use crate::bridge::{self, BridgeOptions};
use crate::link::{Endpoint, DEFAULT_LISTEN};
use crate::message::BridgeStatus;
use crate::ros2::Ros2Options;
use crate::screen::ScreenConfig;
use anyhow::Result;
use balbot_model::motion::SANITY_LIMITS;
use balbot_model::Scenario;
use clap::Args;
use std::path::PathBuf;

/// Options of `balbot bridge`.
#[derive(Debug, Clone, Args)]
pub struct BridgeArgs {
    /// Robot instance to bridge.
    #[arg(long, default_value = balbot_wire::services::DEFAULT_INSTANCE)]
    pub instance: String,
    /// Listen for Zenoh clients on ENDPOINT (default tcp/127.0.0.1:7447:
    /// this machine only; anything wider only when you say so).
    #[arg(long, value_name = "ENDPOINT", conflicts_with = "connect")]
    pub listen: Option<String>,
    /// Connect to a Zenoh router (or another peer) at ENDPOINT instead.
    #[arg(long, value_name = "ENDPOINT")]
    pub connect: Option<String>,
    /// A Zenoh configuration file: credentials, access control, TLS
    /// (deploy/zenoh/bridge.json5 is a ready one).
    #[arg(long, value_name = "FILE")]
    pub zenoh_config: Option<PathBuf>,
    /// States (and their answers) sent per second of plant time; 0: every one.
    #[arg(long, default_value_t = 50)]
    pub telemetry_hz: u32,
    /// Forward remote commands and stops to the robot (off by default;
    /// needs a --zenoh-config that authenticates clients and enables access control).
    #[arg(long)]
    pub allow_commands: bool,
    /// Screen remote commands against this scenario's [motion.limits]
    /// (default: what no balancing robot drives at; the controller screens
    /// against its own limits too).
    #[arg(long)]
    pub scenario: Option<String>,
    /// Also be a ROS 2 node over rmw_zenoh: `cmd_vel` in (with
    /// --allow-commands), `joint_states`, `imu`, `odom`, `diagnostics` out.
    #[arg(long)]
    pub ros2: bool,
    /// The ROS 2 domain.
    #[arg(long, env = "ROS_DOMAIN_ID", default_value_t = 0, requires = "ros2")]
    pub ros2_domain: u32,
    /// The node's namespace (e.g. /robot0).
    #[arg(long, default_value = "/", requires = "ros2")]
    pub ros2_namespace: String,
}

impl BridgeArgs {
    pub fn options(&self) -> Result<BridgeOptions> {
        let endpoint = match (&self.listen, &self.connect) {
            (_, Some(c)) => Endpoint::Connect(c.clone()),
            (Some(l), None) => Endpoint::Listen(l.clone()),
            (None, None) => Endpoint::Listen(DEFAULT_LISTEN.to_string()),
        };
        let limits = match &self.scenario {
            None => SANITY_LIMITS,
            Some(name) => match Scenario::load(name)?.spec.motion {
                Some(m) => m.limits,
                None => anyhow::bail!("{name}: the scenario has no [motion] table, so no limits to screen against"),
            },
        };
        Ok(BridgeOptions {
            instance: self.instance.clone(),
            endpoint,
            zenoh_config: self.zenoh_config.clone(),
            telemetry_hz: self.telemetry_hz,
            allow_commands: self.allow_commands,
            screen: ScreenConfig::new(limits),
            ros2: self
                .ros2
                .then(|| Ros2Options { domain_id: self.ros2_domain, namespace: self.ros2_namespace.clone() }),
        })
    }
}

pub fn run(args: &BridgeArgs) -> Result<()> {
    let o = args.options()?;
    let stop = balbot_runtime::realtime::termination_flag()?;
    let status = bridge::run(&o, &stop, || {
        let commands =
            if o.allow_commands { "commands on (authenticated clients, access control)" } else { "commands off" };
        let rate = match o.telemetry_hz {
            0 => "every state".to_string(),
            hz => format!("states at {hz} Hz"),
        };
        balbot_runtime::tell!(
            "balbot bridge: robot `{}` on Zenoh, {} {}; {rate}; {commands} (Ctrl-C ends it)",
            o.instance,
            match o.endpoint {
                Endpoint::Listen(_) => "listening on",
                Endpoint::Connect(_) => "connected to",
            },
            o.endpoint.text()
        );
    })?;
    balbot_runtime::tell!("{}", summary(&status));
    Ok(())
}

/// The closing line: what went out, what came in, what was dropped and why.
pub fn summary(s: &BridgeStatus) -> String {
    format!(
        "balbot bridge: sent {} states, {} torques, {} stats, {} goals; forwarded {} command(s) and {} stop(s); {}",
        s.states_sent,
        s.torques_sent,
        s.stats_sent,
        s.goals_sent,
        s.forwarded,
        s.stops,
        drops(&s.dropped)
    )
}

/// The dropped commands, by reason.
pub fn drops(d: &crate::message::DropCounts) -> String {
    format!(
        "dropped {} (malformed {}, invalid {}, out of range {}, duplicated {}, out of order {}, stale {}, \
         planned {}, rate-limited {}, another commander {}, no controller {}, revoked by a stop {})",
        d.total(),
        d.malformed,
        d.invalid,
        d.out_of_range,
        d.duplicated,
        d.out_of_order,
        d.stale,
        d.planned,
        d.rate_limited,
        d.other_commander,
        d.not_taken,
        d.revoked
    )
}
