//! `balbot-bench-flood` (`balbot bench-flood`): does a notification flood cost the loop?

use anyhow::Context;
use clap::Parser;
use std::path::PathBuf;

#[derive(Parser)]
#[command(
    name = "balbot bench-flood",
    bin_name = "balbot bench-flood",
    version,
    about = "Does a notification flood cost the loop? A 1 kHz run alone and with its wake-up events flooded, side by side"
)]
struct Cli {
    /// Length of each run [s].
    #[arg(long, default_value_t = 5.0, value_parser = balbot_runtime::arg::seconds)]
    duration: f64,
    #[arg(long, default_value = "out/bench-flood")]
    out: PathBuf,
}

fn main() -> std::process::ExitCode {
    let c = Cli::parse();
    balbot_runtime::say::tool_main("balbot bench-flood", || {
        std::fs::create_dir_all(&c.out).with_context(|| format!("creating {}", c.out.display()))?;
        let result = balbot_bench::flood::measure(&c.out, &format!("flood{}", std::process::id()), c.duration)?;
        balbot_runtime::say!("{}", balbot_bench::flood::render(&result));
        anyhow::Ok(())
    })
}
