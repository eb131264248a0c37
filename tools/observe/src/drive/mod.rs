//! `balbot drive`: a commander for a running robot — a script of timed
//! goals, or teleoperation from the terminal — on `balbot/<instance>/command`.
//!
//! Two ways to send, for two needs:
//! - **planned** (a script, the default): every entry goes out at once,
//!   stamped with the plant time it starts at; the controller queues them
//!   and starts each on the tick of its time, so a run with a script is as
//!   deterministic as the scenario's own `commands` (aligned to plant time:
//!   `--plant-time` takes `at_s` as absolute plant time, else from the plant
//!   time when the script starts). A planned goal that waits keeps the
//!   deadman quiet: it is the commander's word for what comes next.
//! - **live** (teleop, `--live`): each goal is sent when it is due and
//!   repeated every `KEEPALIVE` while it holds, so the controller's deadman
//!   stops the robot when the commander dies.

pub mod link;
pub mod script;
pub mod stop;
pub mod teleop;
pub mod verdict;

use anyhow::Result;
use clap::Args;
use std::path::PathBuf;

/// Options of `balbot drive`.
#[derive(Debug, Clone, Args)]
pub struct DriveArgs {
    /// Robot instance to command.
    #[arg(long, default_value = balbot_wire::services::DEFAULT_INSTANCE)]
    pub instance: String,
    /// Send a TOML script of timed goals (`commands = [{ at_s, v_m_s, omega_rad_s }, ...]`,
    /// pose entries `{ at_s, x_m, y_m, theta_rad }`, `{ at_s, hold = true }`) and exit 0 after the last.
    #[arg(long)]
    pub script: Option<PathBuf>,
    /// Check the script against this scenario's `[motion.limits]` (the robot's).
    #[arg(long)]
    pub scenario: Option<String>,
    /// The script's `at_s` are absolute plant times (default: from the
    /// plant time when the script starts).
    #[arg(long)]
    pub plant_time: bool,
    /// Send the script live (each entry when due, kept alive) instead of planned.
    #[arg(long)]
    pub live: bool,
    /// How long to wait for a controller that takes commands [s].
    #[arg(long, default_value_t = 10.0)]
    pub connect_timeout: f64,
    /// Send the operator's stop through the bridge (--zenoh) instead:
    /// what `balbot stop --zenoh` runs.
    #[arg(long, requires = "zenoh", conflicts_with_all = ["script", "live"])]
    pub stop: bool,
    #[command(flatten)]
    pub zenoh: balbot_bridge::source::ZenohArgs,
}

pub fn run(args: &DriveArgs) -> Result<()> {
    if args.stop {
        let via = stop::stop_remote(&args.instance, &args.zenoh)?;
        balbot_runtime::say!("balbot stop: robot `{}` stops and holds (through its bridge at {via})", args.instance);
        return Ok(());
    }
    match &args.script {
        Some(path) => script::run(args, path),
        None => teleop::run(args),
    }
}
