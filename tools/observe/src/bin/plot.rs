//! `balbot-plot` (`balbot plot`): the PNG panels of a run, from its
//! trajectory.csv or an MCAP recording.

use anyhow::{Context, Result};
use balbot_files::trajectory;
use clap::Parser;
use std::path::{Path, PathBuf};

#[derive(Parser)]
#[command(
    name = "balbot plot",
    bin_name = "balbot plot",
    version,
    about = "Draw the PNG panels (e_α, e_η1, the path) from a trajectory.csv or an MCAP recording"
)]
struct Cli {
    /// `trajectory.csv` or a `.mcap` recording.
    file: PathBuf,
    /// Where to write the PNGs.
    #[arg(long, default_value = "out/plot")]
    out: PathBuf,
}

fn main() -> std::process::ExitCode {
    let cli = Cli::parse();
    balbot_runtime::say::tool_main("balbot plot", || plot_file(&cli.file, &cli.out))
}

fn plot_file(file: &Path, out: &Path) -> Result<()> {
    let rows = if file.extension().is_some_and(|e| e == "mcap") {
        let rec = balbot_observe::record::reader::read(file, true)?;
        if rec.truncated {
            balbot_runtime::tell!(
                "balbot plot: warning: {} was cut short (no footer); plotting it up to its last complete chunk",
                file.display()
            );
        }
        rec.rows()
    } else {
        trajectory::read_csv(file).with_context(|| format!("reading {}", file.display()))?
    };
    if rows.is_empty() {
        anyhow::bail!("{}: no rows to plot", file.display());
    }
    std::fs::create_dir_all(out).with_context(|| format!("creating {}", out.display()))?;
    let name = file.file_stem().map_or("run".to_string(), |s| s.to_string_lossy().to_string());
    let drawn = balbot_offline::plot::panels(out, &name, &rows)?;
    if drawn.is_empty() {
        anyhow::bail!(
            "{}: {} rows, but nothing to draw (no closed-loop e_alpha, no reference path)",
            file.display(),
            rows.len()
        );
    }
    balbot_runtime::say!("wrote {} to {}", drawn.join(", "), out.display());
    Ok(())
}
