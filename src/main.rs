//! `balbot`: the user's command line.

use anyhow::{Context, Result};
use balbot::{offline, plot};
use balbot_interfaces::{builtin, Scenario};
use balbot_plant::{trajectory, Summary};
use clap::{Parser, Subcommand};
use std::path::{Path, PathBuf};

#[derive(Parser)]
#[command(name = "balbot", version, about = "Real-time control for two-wheeled balancing robots")]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Run a scenario offline, in one process, faster than real time.
    Sim {
        /// A built-in scenario name (see `balbot scenarios`) or a TOML file.
        scenario: String,
        /// Where to write trajectory.csv, e_alpha.png, e_eta1.png, summary.toml.
        #[arg(long, default_value = "out/sim")]
        out: PathBuf,
    },
    /// List the built-in scenarios.
    Scenarios,
}

fn main() -> std::process::ExitCode {
    match run(Cli::parse()) {
        Ok(()) => std::process::ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("balbot: error: {e:#}");
            std::process::ExitCode::from(2)
        }
    }
}

fn run(cli: Cli) -> Result<()> {
    match cli.command {
        Command::Sim { scenario, out } => sim(&scenario, &out),
        Command::Scenarios => {
            for name in builtin::names() {
                let s = Scenario::builtin(name).expect("listed").with_context(|| format!("built-in {name}"))?;
                println!("{name:<20} {}", s.spec.description);
            }
            Ok(())
        }
    }
}

fn sim(name: &str, out: &Path) -> Result<()> {
    let scenario = Scenario::load(name)?;
    std::fs::create_dir_all(out).with_context(|| format!("creating {}", out.display()))?;
    let rows = offline::simulate(&scenario);
    trajectory::write_csv(&out.join("trajectory.csv"), &rows).context("writing trajectory.csv")?;
    let summary = Summary::of(&scenario, &rows);
    std::fs::write(out.join("summary.toml"), toml::to_string(&summary)?).context("writing summary.toml")?;
    if scenario.spec.controller.is_some() {
        let series = |f: fn(&balbot_plant::TrajectoryRow) -> Option<f64>| -> Vec<(f64, f64)> {
            rows.iter().filter_map(|r| f(r).map(|v| (r.t, v))).collect()
        };
        let title = |what: &str| format!("{what} — {}", scenario.name());
        plot::time_plot(&out.join("e_alpha.png"), &title("e_α(t)"), "e_α [rad]", &series(|r| r.e_alpha))?;
        plot::time_plot(&out.join("e_eta1.png"), &title("e_η1(t)"), "e_η1 [rad/s]", &series(|r| r.e_eta1))?;
    }
    println!("{summary}");
    println!("wrote {}", out.display());
    Ok(())
}
