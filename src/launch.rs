//! `balbot run`: plant and controller as two OS processes on one robot
//! instance, stopped cleanly, their results gathered into one report.

use anyhow::{bail, Context, Result};
use balbot_interfaces::services::WaitMode;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, ExitStatus};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};

/// After the plant is done, how long the controller may take to exit on its own.
const CONTROLLER_EXIT_GRACE: Duration = Duration::from_secs(5);
/// After SIGTERM, how long before SIGKILL.
const TERM_GRACE: Duration = Duration::from_secs(3);

/// What `balbot run` starts.
#[derive(Debug, Clone)]
pub struct LaunchSpec {
    pub scenario: String,
    pub instance: String,
    pub rate_hz: Option<f64>,
    pub duration_s: Option<f64>,
    pub wait: WaitMode,
    pub lockstep: bool,
    pub deadline_frac: f64,
    pub out: PathBuf,
    /// SCHED_FIFO priority for both loops.
    pub priority: Option<u8>,
    pub plant_cpu: Option<usize>,
    pub controller_cpu: Option<usize>,
}

/// A sibling binary of the running `balbot` (cargo puts them side by side).
pub fn sibling_binary(name: &str) -> Result<PathBuf> {
    balbot_interfaces::binaries::sibling(name).map_err(anyhow::Error::msg)
}

fn common_args(spec: &LaunchSpec, cmd: &mut Command, cpu: Option<usize>) {
    cmd.arg(&spec.scenario)
        .arg("--instance")
        .arg(&spec.instance)
        .arg("--wait")
        .arg(spec.wait.name())
        .arg("--out")
        .arg(&spec.out);
    if let Some(p) = spec.priority {
        cmd.arg("--priority").arg(p.to_string());
    }
    if let Some(c) = cpu {
        cmd.arg("--cpu").arg(c.to_string());
    }
}

pub fn plant_command(spec: &LaunchSpec) -> Result<Command> {
    let mut cmd = Command::new(sibling_binary("balbot-plant")?);
    common_args(spec, &mut cmd, spec.plant_cpu);
    cmd.arg("--deadline-frac").arg(spec.deadline_frac.to_string());
    if let Some(r) = spec.rate_hz {
        cmd.arg("--rate").arg(r.to_string());
    }
    if let Some(d) = spec.duration_s {
        cmd.arg("--duration").arg(d.to_string());
    }
    if spec.lockstep {
        cmd.arg("--lockstep");
    }
    Ok(cmd)
}

pub fn controller_command(spec: &LaunchSpec) -> Result<Command> {
    let mut cmd = Command::new(sibling_binary("balbot-controller")?);
    common_args(spec, &mut cmd, spec.controller_cpu);
    Ok(cmd)
}

fn signal(child: &Child, sig: libc::c_int) {
    // SAFETY: plain kill(2) on our own child's pid.
    unsafe { libc::kill(child.id() as libc::pid_t, sig) };
}

/// Wait for `child`, sending SIGTERM (then SIGKILL) once `stop` is set or `limit` passes.
fn wait_child(child: &mut Child, stop: &AtomicBool, limit: Option<Duration>) -> Result<ExitStatus> {
    let start = Instant::now();
    let mut termed: Option<Instant> = None;
    loop {
        if let Some(status) = child.try_wait()? {
            return Ok(status);
        }
        let expired = limit.is_some_and(|l| start.elapsed() > l);
        match termed {
            None if stop.load(Ordering::Relaxed) || expired => {
                signal(child, libc::SIGTERM);
                termed = Some(Instant::now());
            }
            Some(t) if t.elapsed() > TERM_GRACE => {
                child.kill()?;
                return Ok(child.wait()?);
            }
            _ => {}
        }
        std::thread::sleep(Duration::from_millis(5));
    }
}

/// Start controller then plant, run to the end, stop both. Results land in `spec.out`.
pub fn launch(spec: &LaunchSpec) -> Result<()> {
    std::fs::create_dir_all(&spec.out).with_context(|| format!("creating {}", spec.out.display()))?;
    let stop = Arc::new(AtomicBool::new(false));
    for sig in [signal_hook::consts::SIGINT, signal_hook::consts::SIGTERM] {
        signal_hook::flag::register(sig, Arc::clone(&stop)).context("installing signal handler")?;
    }
    let mut controller = controller_command(spec)?.spawn().context("starting balbot-controller")?;
    let mut plant = match plant_command(spec)?.spawn() {
        Ok(p) => p,
        Err(e) => {
            signal(&controller, libc::SIGTERM);
            let _ = controller.wait();
            return Err(e).context("starting balbot-plant");
        }
    };
    let plant_status = wait_child(&mut plant, &stop, None)?;
    // The controller exits by itself after the plant's final state; if the
    // plant failed before sending one, stop it.
    let grace = if plant_status.success() { CONTROLLER_EXIT_GRACE } else { Duration::ZERO };
    let controller_status = wait_child(&mut controller, &stop, Some(grace))?;
    if !plant_status.success() {
        bail!("balbot-plant failed ({plant_status}); see its message above");
    }
    if !controller_status.success() {
        bail!("balbot-controller failed ({controller_status}); see its message above");
    }
    Ok(())
}

/// `DIR/name`, for messages.
pub fn out_file(dir: &Path, name: &str) -> PathBuf {
    dir.join(name)
}
