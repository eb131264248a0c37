//! `balbot-soak` (`balbot soak`): a long two-process run judged on memory,
//! lost samples and safe-mode entries.

use balbot_model::{builtin, ApplyMode};
use balbot_runtime::{arg, WaitMode};
use clap::Parser;
use std::path::PathBuf;

#[derive(Parser)]
#[command(
    name = "balbot soak",
    bin_name = "balbot soak",
    version,
    about = "A long two-process run judged on memory, lost samples and safe-mode entries"
)]
struct Cli {
    /// Length of the soak [min].
    #[arg(long, default_value_t = 10.0, value_parser = arg::positive)]
    minutes: f64,
    /// Tick rate [Hz].
    #[arg(long, default_value_t = 1000.0)]
    rate: f64,
    /// Scenario to run.
    #[arg(long, default_value = builtin::DEFAULT_SCENARIO)]
    scenario: String,
    /// When the plant applies the torque (overrides the scenario's).
    #[arg(long)]
    apply: Option<ApplyMode>,
    /// How both processes wait for each other: event or spin.
    #[arg(long, default_value = "event")]
    wait: WaitMode,
    #[arg(long, default_value = "out/soak")]
    out: PathBuf,
}

fn main() -> std::process::ExitCode {
    let c = Cli::parse();
    balbot_runtime::say::tool_main("balbot soak", || {
        let spec = balbot_bench::soak::SoakSpec {
            minutes: c.minutes,
            rate_hz: c.rate,
            scenario: c.scenario,
            apply: c.apply,
            wait: c.wait,
            out: c.out,
        };
        let v = balbot_bench::soak::run(&spec)?;
        balbot_runtime::say!("{}", v.text);
        if !v.passed {
            anyhow::bail!("soak failed");
        }
        Ok(())
    })
}
