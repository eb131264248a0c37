//! `balbot-replay` (`balbot replay`): a recording's states played to a
//! controller and its torques compared, or played onto a robot's services.

use anyhow::Result;
use balbot_runtime::arg;
use clap::Parser;
use std::path::PathBuf;

#[derive(Parser)]
#[command(
    name = "balbot replay",
    bin_name = "balbot replay",
    version,
    about = "Re-run a controller on a recording's states and compare its torques with the recorded ones"
)]
struct Cli {
    /// The MCAP file (from `balbot run --record` or `balbot record --scenario`).
    file: PathBuf,
    /// Another controller binary to replay against (default: balbot-controller beside this binary).
    #[arg(long)]
    controller: Option<PathBuf>,
    /// Accept a file cut short (a recorder killed mid-run): replay up to its last chunk.
    #[arg(long)]
    lenient: bool,
    /// Instead of comparing: play the recorded states and torques onto
    /// robot --instance's services at the recorded rate.
    #[arg(long)]
    publish: bool,
    /// With --publish: the robot instance to play onto.
    #[arg(long, default_value = balbot_wire::services::DEFAULT_INSTANCE)]
    instance: String,
    /// With --publish: how much faster than recorded.
    #[arg(long, default_value_t = 1.0, value_parser = arg::positive)]
    speed: f64,
}

fn main() -> std::process::ExitCode {
    let cli = Cli::parse();
    balbot_runtime::say::tool_main("balbot replay", || replay(&cli))
}

fn replay(cli: &Cli) -> Result<()> {
    if cli.publish {
        let n = balbot_observe::replay::publish(&cli.file, &cli.instance, cli.speed, cli.lenient)?;
        balbot_runtime::tell!("balbot replay: {n} samples published on robot `{}`", cli.instance);
        return Ok(());
    }
    let o = balbot_observe::replay::replay(&cli.file, cli.controller.as_deref(), cli.lenient)?;
    let sessions = match o.sessions {
        0 => String::new(),
        n => format!(" ({n} session restart(s) where the recorded controller restarted on its own)"),
    };
    balbot_runtime::say!("torques: {} compared, {} differ{sessions}", o.compared, o.differ);
    if let Some(first) = &o.first {
        balbot_runtime::say!("first difference: {first}");
    }
    if o.differ > 0 || o.compared == 0 {
        std::process::exit(balbot_wire::exit::Exit::Failed.code());
    }
    Ok(())
}
