//! What `balbot run` starts: the command lines of the plant and the
//! controller for one session each, with their outputs in a folder of their
//! own so a restarted process never overwrites what the dead one recorded.

use anyhow::{Context, Result};
use balbot_controller::cli::ControllerArgs;
use balbot_model::ApplyMode;
use balbot_plant::cli::PlantArgs;
use balbot_runtime::arg::PairArg;
use balbot_runtime::WaitMode;
use std::path::{Path, PathBuf};
use std::process::{Child, Command};

/// What `balbot run` starts.
#[derive(Debug, Clone)]
pub struct LaunchSpec {
    pub scenario: String,
    pub instance: String,
    pub rate_hz: Option<f64>,
    /// Run length [s]; 0: until stopped.
    pub duration_s: Option<f64>,
    pub wait: WaitMode,
    pub lockstep: bool,
    pub apply: Option<ApplyMode>,
    pub deadline_frac: f64,
    pub out: PathBuf,
    /// SCHED_FIFO priority for both loops.
    pub priority: Option<u8>,
    pub plant_cpu: Option<usize>,
    pub controller_cpu: Option<usize>,
    /// Restarts of dead children the run may spend.
    pub respawn: u32,
    /// The safety limits both processes launch with (None: their defaults).
    pub safety: Safety,
    /// What runs as the plant: balbot's simulator, or a hardware adapter.
    pub plant_program: PlantProgram,
}

/// The plant's program: `balbot-plant`, or an adapter binary beside it
/// that takes the plant's options and its own (`balbot-odrive --config`).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct PlantProgram {
    pub binary: &'static str,
    pub extra_args: Vec<String>,
}

impl Default for PlantProgram {
    fn default() -> Self {
        Self { binary: Role::Plant.binary(), extra_args: Vec::new() }
    }
}

/// The safety limits `balbot run` hands down: one value each, to every
/// process that enforces it.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Safety {
    /// |α| beyond which the robot is down: the plant says FALLEN, the
    /// controller stands down [rad].
    pub fall_limit_rad: Option<f64>,
    /// The plant's watchdog [periods] and resume [good commands].
    pub watchdog_periods: Option<u32>,
    pub resume_after: Option<u32>,
}

/// Which process.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Role {
    Plant,
    Controller,
}

impl Role {
    pub fn binary(self) -> &'static str {
        match self {
            Role::Plant => "balbot-plant",
            Role::Controller => "balbot-controller",
        }
    }

    fn tag(self) -> &'static str {
        match self {
            Role::Plant => "plant",
            Role::Controller => "controller",
        }
    }
}

/// Where session `n` of `role` writes: `DIR/sessions/<role>-<n>`.
pub fn session_dir(out: &Path, role: Role, n: u32) -> PathBuf {
    out.join("sessions").join(format!("{}-{n}", role.tag()))
}

/// A sibling binary of the running `balbot` (cargo puts them side by side).
pub fn sibling_binary(name: &str) -> Result<PathBuf> {
    balbot_harness::binaries::sibling(name).map_err(anyhow::Error::msg)
}

/// The plant's options for session `n`, running `duration_s` (None: the
/// scenario's): typed, so an option renamed in the plant fails to build
/// here; `PlantArgs::to_argv` turns them into its arguments.
pub fn plant_args(spec: &LaunchSpec, n: u32, duration_s: Option<f64>) -> PlantArgs {
    let mut a = PlantArgs::defaults(&spec.scenario);
    a.instance = spec.instance.clone();
    a.wait = spec.wait;
    a.out = session_dir(&spec.out, Role::Plant, n);
    a.rt.priority = spec.priority;
    a.rt.cpu = spec.plant_cpu;
    a.deadline_frac = spec.deadline_frac;
    a.rate = spec.rate_hz;
    a.duration = duration_s;
    a.apply = spec.apply;
    a.lockstep = spec.lockstep;
    // The launcher starts (and restarts) the controller: only its children pair.
    a.pair = PairArg::Siblings;
    if let Some(f) = spec.safety.fall_limit_rad {
        a.fall_limit = f;
    }
    if let Some(w) = spec.safety.watchdog_periods {
        a.watchdog_periods = w;
    }
    if let Some(r) = spec.safety.resume_after {
        a.resume_after = r;
    }
    a
}

/// The controller's options for session `n`.
pub fn controller_args(spec: &LaunchSpec, n: u32) -> ControllerArgs {
    let mut a = ControllerArgs::defaults(&spec.scenario);
    a.instance = spec.instance.clone();
    a.wait = spec.wait;
    a.out = session_dir(&spec.out, Role::Controller, n);
    a.rt.priority = spec.priority;
    a.rt.cpu = spec.controller_cpu;
    // The launcher starts (and restarts) the plant: only its children are served.
    a.pair = PairArg::Siblings;
    if let Some(f) = spec.safety.fall_limit_rad {
        a.fall_limit = f;
    }
    a
}

/// The plant of session `n`, running `duration_s` (None: the scenario's).
pub fn plant_command(spec: &LaunchSpec, n: u32, duration_s: Option<f64>) -> Result<Command> {
    let mut cmd = Command::new(sibling_binary(spec.plant_program.binary)?);
    cmd.args(&spec.plant_program.extra_args).args(plant_args(spec, n, duration_s).to_argv());
    balbot_harness::child::dies_with_parent(&mut cmd);
    Ok(cmd)
}

/// The controller of session `n`.
pub fn controller_command(spec: &LaunchSpec, n: u32) -> Result<Command> {
    let mut cmd = Command::new(sibling_binary(Role::Controller.binary())?);
    cmd.args(controller_args(spec, n).to_argv());
    balbot_harness::child::dies_with_parent(&mut cmd);
    Ok(cmd)
}

/// Start session `n` of `role`.
pub fn spawn(spec: &LaunchSpec, role: Role, n: u32, plant_duration_s: Option<f64>) -> Result<Child> {
    let mut cmd = match role {
        Role::Plant => plant_command(spec, n, plant_duration_s)?,
        Role::Controller => controller_command(spec, n)?,
    };
    cmd.spawn().with_context(|| format!("starting {} (session {n})", role.binary()))
}
