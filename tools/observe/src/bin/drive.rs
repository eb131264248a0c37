//! `balbot-drive` (`balbot drive`): command a running robot; with `--stop`,
//! the operator's stop through its bridge (`balbot stop --zenoh`).

use clap::Parser;

#[derive(Parser)]
#[command(
    name = "balbot drive",
    bin_name = "balbot drive",
    version,
    about = "Command a running robot: teleop from the terminal, or --script FILE"
)]
struct Cli {
    #[command(flatten)]
    args: balbot_observe::drive::DriveArgs,
}

fn main() -> std::process::ExitCode {
    let cli = Cli::parse();
    balbot_runtime::say::tool_main("balbot drive", || balbot_observe::drive::run(&cli.args))
}
