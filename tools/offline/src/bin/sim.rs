//! `balbot-sim` (`balbot sim`): a scenario offline, in one process, faster
//! than real time; or a recorded run re-run from its timeline.

use anyhow::{Context, Result};
use balbot_files::trajectory;
use balbot_model::{ApplyMode, Scenario};
use balbot_offline::{offline, plot, replay_timeline};
use balbot_simulator::Summary;
use clap::Parser;
use std::path::{Path, PathBuf};

#[derive(Parser)]
#[command(
    name = "balbot sim",
    bin_name = "balbot sim",
    version,
    about = "Run a scenario offline, in one process, faster than real time"
)]
struct Cli {
    /// A built-in scenario name (see `balbot scenarios`) or a TOML file.
    scenario: String,
    /// Run length [s] (overrides the scenario's duration).
    #[arg(long, allow_negative_numbers = true)]
    duration: Option<f64>,
    /// When the torque is applied (overrides the scenario's `plant.apply`).
    #[arg(long)]
    apply: Option<ApplyMode>,
    /// Where to write trajectory.csv, e_alpha.png, e_eta1.png, path.png (with [motion]), summary.toml.
    #[arg(long, default_value = "out/sim")]
    out: PathBuf,
    /// Re-run a recorded run's `plant-timeline.csv` (its times, misses,
    /// skips) instead of lockstep; compares with the trajectory.csv and
    /// plant-stats.toml beside it. Exit 1 when they differ.
    #[arg(long, conflicts_with_all = ["duration", "apply"])]
    timeline: Option<PathBuf>,
    /// With --timeline: the controller's own timeline (the commands and
    /// stops it was given). Default: the `controller-timeline.csv` of the
    /// run's one controller session, where `balbot run` left it beside the
    /// plant's (`sessions/controller-0`); none there, the controller is
    /// replayed as given nothing.
    #[arg(long, requires = "timeline")]
    controller_timeline: Option<PathBuf>,
}

fn main() -> std::process::ExitCode {
    let cli = Cli::parse();
    balbot_runtime::say::guard_std_streams();
    let result = match &cli.timeline {
        Some(timeline) => rerun(&cli.scenario, timeline, cli.controller_timeline.as_deref(), &cli.out),
        None => sim(&cli.scenario, cli.duration, cli.apply, &cli.out),
    };
    match result {
        Ok(()) => std::process::ExitCode::SUCCESS,
        // The replay ran and differs from the run: the verdict, not an error.
        Err(e) if e.downcast_ref::<replay_timeline::Differs>().is_some() => {
            balbot_runtime::tell!("balbot: {e:#}");
            balbot_wire::exit::Exit::Failed.into()
        }
        Err(e) => {
            balbot_runtime::tell!("balbot sim: error: {e:#}");
            balbot_wire::exit::Exit::BadInput.into()
        }
    }
}

fn sim(name: &str, duration: Option<f64>, apply: Option<ApplyMode>, out: &Path) -> Result<()> {
    let mut scenario = Scenario::load(name)?.with_overrides(None, duration)?;
    if let Some(a) = apply {
        scenario = scenario.with_apply(a)?;
    }
    let rows = offline::simulate(&scenario)?;
    std::fs::create_dir_all(out).with_context(|| format!("creating {}", out.display()))?;
    trajectory::write_csv(&out.join("trajectory.csv"), &rows).context("writing trajectory.csv")?;
    let summary = Summary::of(&scenario, &rows);
    std::fs::write(out.join("summary.toml"), toml::to_string(&summary)?).context("writing summary.toml")?;
    plot::panels(out, scenario.name(), &rows)?;
    balbot_runtime::say!("{summary}");
    balbot_runtime::say!("wrote {}", out.display());
    Ok(())
}

/// `balbot sim --timeline`: replay, write, compare with the run beside it.
fn rerun(name: &str, file: &Path, controller: Option<&Path>, out: &Path) -> Result<()> {
    let shown = file.display().to_string();
    let timeline = balbot_files::timeline::read(file)?;
    let scenario = replay_timeline::scenario_of(Scenario::load(name)?, &timeline, &shown)?;
    let controller = controller.map(Path::to_path_buf).or_else(|| beside(file));
    let given = match &controller {
        Some(path) => {
            let cues = balbot_controller::timeline::read(path)?;
            balbot_runtime::say!("the controller was given {} commands and stops ({})", cues.len(), path.display());
            cues
        }
        None => Vec::new(),
    };
    let run = replay_timeline::replay(&scenario, &timeline, &given, &shown)?;
    std::fs::create_dir_all(out).with_context(|| format!("creating {}", out.display()))?;
    let replayed = out.join("trajectory.csv");
    trajectory::write_csv(&replayed, &run.rows).context("writing trajectory.csv")?;
    let c = &run.plant;
    balbot_runtime::say!(
        "replayed {} cues: {} states, {} answered in time, {} misses, {} skipped, {} safe-mode entries",
        timeline.cues.len(),
        c.states_published,
        c.answered_in_time,
        c.deadline_misses,
        c.skipped_ticks,
        c.safe_mode_entries
    );
    let dir = file.parent().unwrap_or(Path::new("."));
    let verdict = replay_timeline::compare(dir, &replayed, &run.plant)?;
    balbot_runtime::say!("{verdict}");
    balbot_runtime::say!("wrote {}", out.display());
    verdict.into_result()
}

/// The controller timeline `balbot run` left beside the plant timeline
/// `file` (`sessions/plant-0/`), if the run had one controller session.
fn beside(file: &Path) -> Option<PathBuf> {
    let sessions = file.parent()?.parent()?;
    let controllers: Vec<PathBuf> = std::fs::read_dir(sessions)
        .ok()?
        .flatten()
        .map(|e| e.path())
        .filter(|p| p.file_name().is_some_and(|n| n.to_string_lossy().starts_with("controller-")))
        .collect();
    match controllers.as_slice() {
        [one] => Some(one.join(balbot_controller::timeline::TIMELINE_CSV)).filter(|p| p.is_file()),
        _ => None,
    }
}
