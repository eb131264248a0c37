//! `balbot-monitor` (`balbot monitor`): watch a running robot.

use clap::Parser;

#[derive(Parser)]
#[command(
    name = "balbot monitor",
    bin_name = "balbot monitor",
    version,
    about = "Watch a running robot: a terminal UI, or --once for a plain-text snapshot"
)]
struct Cli {
    #[command(flatten)]
    args: balbot_observe::monitor::MonitorArgs,
}

fn main() -> std::process::ExitCode {
    let cli = Cli::parse();
    balbot_runtime::say::tool_main("balbot monitor", || balbot_observe::monitor::run(&cli.args))
}
