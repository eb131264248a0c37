//! `balbot-evaluate` (`balbot evaluate`): is the nonlinear law worth it?

use anyhow::Result;
use clap::Parser;
use std::path::{Path, PathBuf};

#[derive(Parser)]
#[command(
    name = "balbot evaluate",
    bin_name = "balbot evaluate",
    version,
    about = "Is the nonlinear law worth it? The paper's law and the LQR baseline through a matrix of references, robots and model mismatch, offline; writes report.md, cells.csv and PNG plots"
)]
struct Cli {
    /// A smaller matrix (fewer tilts, mismatches and random draws).
    #[arg(long)]
    quick: bool,
    /// Where to write the report.
    #[arg(long, default_value = "out/evaluate")]
    out: PathBuf,
    /// Worker threads (0: one per core).
    #[arg(long, default_value_t = 0)]
    jobs: usize,
}

fn main() -> std::process::ExitCode {
    let cli = Cli::parse();
    balbot_runtime::say::tool_main("balbot evaluate", || evaluate(cli.quick, &cli.out, cli.jobs))
}

fn evaluate(quick: bool, out: &Path, jobs: usize) -> Result<()> {
    let ev = balbot_offline::evaluate::evaluate(quick, jobs)?;
    let files = balbot_offline::evaluate::report::write(out, &ev)?;
    balbot_runtime::tell!(
        "balbot evaluate: {} cells in {:.1} s on {} threads; wrote {} in {}",
        ev.outcomes.len(),
        ev.elapsed_s,
        ev.threads,
        files.join(", "),
        out.display()
    );
    Ok(())
}
