//! `balbot-bench` (`balbot bench`): the latency benchmark, balbot beside its floors.

use balbot_bench::suite::{self, SuiteSpec};
use clap::Parser;
use std::path::PathBuf;

#[derive(Parser)]
#[command(
    name = "balbot bench",
    bin_name = "balbot bench",
    version,
    about = "The latency benchmark: balbot beside its floors, written to DIR/report.md"
)]
struct Cli {
    /// CI smoke run (well under a minute).
    #[arg(long, conflicts_with = "full")]
    quick: bool,
    /// The real measurement (the default).
    #[arg(long)]
    full: bool,
    /// Seconds per measurement, overriding --quick/--full.
    #[arg(long, value_parser = balbot_runtime::arg::seconds)]
    duration: Option<f64>,
    #[arg(long, default_value = "out/bench")]
    out: PathBuf,
}

fn main() -> std::process::ExitCode {
    let cli = Cli::parse();
    balbot_runtime::say::tool_main("balbot bench", || {
        let mut spec = if cli.quick { SuiteSpec::quick(cli.out) } else { SuiteSpec::full(cli.out) };
        if let Some(d) = cli.duration {
            spec.duration_s = d;
        }
        let report = suite::run(&spec)?;
        balbot_runtime::say!("wrote {}", report.display());
        anyhow::Ok(())
    })
}
