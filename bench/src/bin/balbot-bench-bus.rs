//! `balbot-bench-bus` (`balbot bench-bus`): the CAN bus budget.

use anyhow::Context;
use clap::Parser;
use std::path::PathBuf;

#[derive(Parser)]
#[command(
    name = "balbot bench-bus",
    bin_name = "balbot bench-bus",
    version,
    about = "The CAN bus budget: the ODrive adapter on its simulated bus at 250 Hz to 2 kHz, 1 Mbit/s and 500 kbit/s (frames per tick, bus load, on time, round trip)"
)]
struct Cli {
    /// Length of each cell [s].
    #[arg(long, default_value_t = 5.0, value_parser = balbot_runtime::arg::seconds)]
    duration: f64,
    #[arg(long, default_value = "out/bench-bus")]
    out: PathBuf,
}

fn main() -> std::process::ExitCode {
    let c = Cli::parse();
    balbot_runtime::say::tool_main("balbot bench-bus", || {
        std::fs::create_dir_all(&c.out).with_context(|| format!("creating {}", c.out.display()))?;
        let result = balbot_bench::bus::measure(&c.out, &format!("bus{}", std::process::id()), c.duration)?;
        balbot_runtime::say!("{}", balbot_bench::bus::render(&result));
        anyhow::Ok(())
    })
}
