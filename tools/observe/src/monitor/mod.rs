//! `balbot monitor`: attach to a running robot, watch it, detach at any
//! time. A subscriber like any other (the loop never waits for it):
//! states, torques, commands and both stats services. `--once` prints one
//! plain-text snapshot (scripts, tests, ssh without a terminal); otherwise
//! a terminal UI (`tui.rs`). With `--zenoh` it watches from another machine,
//! through the robot's bridge (its telemetry rate, 50 Hz by default).

pub mod foxglove;
pub mod snapshot;
pub mod tui;
pub mod view;

use anyhow::Result;
use clap::Args;

/// Options of `balbot monitor`.
#[derive(Debug, Clone, Args)]
pub struct MonitorArgs {
    /// Robot instance to watch.
    #[arg(long, default_value = balbot_wire::services::DEFAULT_INSTANCE)]
    pub instance: String,
    /// Print one plain-text snapshot and exit.
    #[arg(long)]
    pub once: bool,
    /// The scenario the robot runs: τ and wheel speeds are then shown
    /// against its drive limits.
    #[arg(long)]
    pub scenario: Option<String>,
    /// Serve the robot live to Foxglove over its WebSocket protocol, on
    /// HOST:PORT (default 127.0.0.1:8765; wider only if you say so).
    #[arg(long, num_args = 0..=1, default_missing_value = foxglove::DEFAULT_ADDR)]
    pub foxglove: Option<String>,
    #[command(flatten)]
    pub zenoh: balbot_bridge::source::ZenohArgs,
}

pub fn run(args: &MonitorArgs) -> Result<()> {
    use std::io::IsTerminal;
    // The terminal UI needs a terminal on both ends; say so before touching it.
    if args.foxglove.is_none() && !args.once && !(std::io::stdout().is_terminal() && std::io::stdin().is_terminal()) {
        anyhow::bail!(
            "balbot monitor: not a terminal; use --once for a plain-text snapshot or --foxglove to serve one"
        );
    }
    let limits = match &args.scenario {
        Some(name) => balbot_model::Scenario::load(name)?.robot.drive,
        None => None,
    };
    let mut watch = snapshot::Watch::attach(&args.instance, &args.zenoh)?;
    watch.limits = limits;
    watch.wait_for_robot()?;
    if let Some(addr) = &args.foxglove {
        let stop = balbot_runtime::realtime::termination_flag()?;
        return foxglove::serve(&mut watch, addr, &stop);
    }
    if args.once {
        // Long enough for a stats sample (10 Hz) to arrive.
        watch.gather(std::time::Duration::from_millis(300))?;
        balbot_runtime::say!("{}", view::text(&watch));
        return Ok(());
    }
    tui::run(&mut watch)
}
