//! `balbot-bridge` (`balbot bridge`): put a robot on Zenoh.

use clap::Parser;

#[derive(Parser)]
#[command(
    name = "balbot bridge",
    bin_name = "balbot bridge",
    version,
    about = "Put a robot on Zenoh: telemetry out, commands in (authenticated), for tools on other machines"
)]
struct Cli {
    #[command(flatten)]
    args: balbot_bridge::cli::BridgeArgs,
}

fn main() -> std::process::ExitCode {
    let cli = Cli::parse();
    balbot_runtime::say::tool_main("balbot bridge", || balbot_bridge::cli::run(&cli.args))
}
