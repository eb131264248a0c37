//! `balbot check-plant`'s options and its run: the checker's set-up (the
//! log's folder, `--hil`'s adapter on its simulator), the check, the verdict.

use super::{check_plant, render, CheckSpec};
use anyhow::{Context, Result};
use balbot_model::builtin;
use balbot_runtime::arg;
use std::path::PathBuf;

/// Options of `balbot check-plant`.
#[derive(Debug, Clone, clap::Args)]
pub struct CheckPlantArgs {
    /// Private robot instance for the check (passed to the plant as
    /// BALBOT_INSTANCE); default `check-<pid>`, so checks run side by side.
    #[arg(long)]
    pub instance: Option<String>,
    /// The controller's scenario.
    #[arg(long, default_value = builtin::DEFAULT_SCENARIO)]
    pub scenario: String,
    /// How long to serve the plant normally before the other phases [s].
    #[arg(long, default_value_t = 3.0, value_parser = arg::seconds)]
    pub duration: f64,
    /// The plant's watchdog setting [periods].
    #[arg(long, default_value_t = 3)]
    pub watchdog_periods: u64,
    /// The plant's resume setting [good commands].
    #[arg(long, default_value_t = 3)]
    pub resume_after: u64,
    /// The plant's fall limit: FALLEN must be set exactly beyond it [rad].
    #[arg(long, default_value_t = balbot_model::DEFAULT_FALL_LIMIT_RAD, value_parser = arg::angle)]
    pub fall_limit: f64,
    /// The drive's peak torque [N m] (default: the scenario robot's).
    #[arg(long, value_parser = arg::positive)]
    pub peak_torque: Option<f64>,
    /// Where to write the plant's log.
    #[arg(long, default_value = "out/check-plant.log")]
    pub log: PathBuf,
    /// Check balbot's own adapter for this hardware, against its
    /// simulator (`odrive`: balbot-odrive on balbot-odrive-sim), instead
    /// of a command.
    #[arg(long, conflicts_with = "command")]
    pub hil: Option<balbot_harness::hil::HilKind>,
    /// The plant command and its arguments (after --).
    #[arg(last = true, required_unless_present = "hil")]
    pub command: Vec<String>,
}

/// Check the plant and print the points: Ok(true) when it conforms,
/// Ok(false) when it misses one; Err says why it could not be checked.
pub fn run(args: &CheckPlantArgs) -> Result<bool> {
    if args.duration < 0.5 {
        anyhow::bail!("--duration must be at least 0.5 s, got {}", args.duration);
    }
    if let Some(dir) = args.log.parent() {
        std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
    }
    // With --hil, the adapter on its simulator (stopped when this ends).
    let hil = args
        .hil
        .map(|kind| {
            balbot_harness::hil::Hil::start(kind, &args.scenario, &args.log.with_extension("hil"), 1_000_000, &[], None)
        })
        .transpose()
        .context("--hil")?;
    let command = match &hil {
        Some(h) => h.command(&args.scenario)?,
        None => args.command.clone(),
    };
    let spec = CheckSpec {
        instance: args.instance.clone().unwrap_or_else(|| format!("check-{}", std::process::id())),
        scenario: args.scenario.clone(),
        duration_s: args.duration,
        watchdog_periods: args.watchdog_periods,
        resume_after: args.resume_after,
        fall_limit_rad: args.fall_limit,
        peak_torque_nm: args.peak_torque,
        log: args.log.clone(),
        command,
    };
    let checks = check_plant(&spec)?;
    if let Some(h) = hil {
        let _ = h.finish(&spec.log.with_extension("robot.csv"));
    }
    balbot_runtime::say_raw!("{}", render(&checks));
    let conforms = checks.iter().all(|c| c.passed);
    if !conforms {
        balbot_runtime::tell!("balbot check-plant: the plant does not conform (its log: {})", spec.log.display());
    }
    Ok(conforms)
}
