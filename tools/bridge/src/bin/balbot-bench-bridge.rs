//! `balbot-bench-bridge` (`balbot bench-bridge`): what the Zenoh bridge costs the loop.

use clap::Parser;
use std::path::PathBuf;

#[derive(Parser)]
#[command(
    name = "balbot bench-bridge",
    bin_name = "balbot bench-bridge",
    version,
    about = "What the Zenoh bridge costs the loop (A/B) and a remote command's latency over loopback"
)]
struct Cli {
    #[arg(long, default_value_t = 3)]
    rounds: usize,
    /// Length of each run [s].
    #[arg(long, default_value_t = 10.0)]
    duration: f64,
    #[arg(long, default_value = "out/bench-bridge")]
    out: PathBuf,
}

fn main() -> std::process::ExitCode {
    let c = Cli::parse();
    balbot_runtime::say::tool_main("balbot bench-bridge", || {
        balbot_runtime::say!("{}", balbot_bridge::bench::bench(c.rounds.max(1), c.duration, &c.out)?);
        anyhow::Ok(())
    })
}
