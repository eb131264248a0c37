//! `balbot-bench-observers` (`balbot bench-observers`): does the loop notice who watches it?

use clap::Parser;
use std::path::PathBuf;

#[derive(Parser)]
#[command(
    name = "balbot bench-observers",
    bin_name = "balbot bench-observers",
    version,
    about = "Does the loop notice who watches it? Runs alone and watched (recorder, Foxglove, monitor), side by side"
)]
struct Cli {
    #[arg(long, default_value_t = 3)]
    rounds: usize,
    /// Length of each run [s].
    #[arg(long, default_value_t = 10.0)]
    duration: f64,
    #[arg(long, default_value = "paper-fig3")]
    scenario: String,
    /// Run both sides with `balbot run --rt` (SCHED_FIFO, pinned), as a robot would.
    #[arg(long)]
    rt: bool,
    #[arg(long, default_value = "out/bench-observers")]
    out: PathBuf,
}

fn main() -> std::process::ExitCode {
    let c = Cli::parse();
    balbot_runtime::say::tool_main("balbot bench-observers", || {
        let text = balbot_bench::observers::bench(c.rounds.max(1), c.duration, &c.scenario, c.rt, &c.out)?;
        balbot_runtime::say!("{text}");
        anyhow::Ok(())
    })
}
