//! The clock under a fault: a 1 kHz event-mode run whose controller is
//! frozen (SIGSTOP) for 3/8 of it, beside a run served throughout and the
//! OS timer floor, all in one bench run. The verdicts are the service's
//! promise that its clock never waits on its peer: the frozen run's period
//! jitter p99 within max(2 × the served run's, 1.5 ms), and its deadline
//! overshoot p99 within 1.2 × the timer floor's wake-up lateness p99.

use crate::peer::PeerResult;
use anyhow::{anyhow, bail, Context, Result};
use balbot_files::files::{self as pout, PlantStatsFile};
use balbot_harness::child::{find_process, signal_pid};
use balbot_harness::probe::Probe;
use balbot_runtime::latency::Percentiles;
use serde::{Deserialize, Serialize};
use std::path::Path;
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

/// The scenario of both runs (1 kHz).
pub const SCENARIO: &str = "paper-fig3";
/// Jitter may grow to this many times the served run's p99 ...
pub const JITTER_FACTOR: f64 = 2.0;
/// ... or to this floor [ns], whichever is larger.
pub const JITTER_FLOOR_NS: u64 = 1_500_000;
/// Overshoot p99 may be this many times the timer floor's p99.
pub const OVERSHOOT_FACTOR: f64 = 1.2;

/// `clock-under-fault.toml`: what the measurement found.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct FaultTiming {
    pub duration_s: f64,
    pub frozen_s: f64,
    pub served_jitter: Percentiles,
    pub frozen_jitter: Percentiles,
    pub frozen_overshoot: Percentiles,
    pub timer: Percentiles,
    /// Ticks the frozen run advanced while its controller was stopped, and
    /// the periods that passed.
    pub ticks_while_frozen: u64,
    pub periods_while_frozen: u64,
}

impl FaultTiming {
    pub fn jitter_bound_ns(&self) -> u64 {
        ((JITTER_FACTOR * self.served_jitter.p99_ns as f64) as u64).max(JITTER_FLOOR_NS)
    }

    pub fn jitter_holds(&self) -> bool {
        self.frozen_jitter.p99_ns <= self.jitter_bound_ns()
    }

    pub fn overshoot_bound_ns(&self) -> u64 {
        (OVERSHOOT_FACTOR * self.timer.p99_ns as f64) as u64
    }

    pub fn overshoot_holds(&self) -> bool {
        self.frozen_overshoot.p99_ns <= self.overshoot_bound_ns()
    }
}

/// `balbot run SCENARIO` into `dir`, quiet, no restarts (the flood measurement runs it too).
pub(crate) fn balbot_run(dir: &Path, instance: &str, duration_s: f64) -> Result<std::process::Child> {
    Command::new(crate::suite::sibling("balbot")?)
        .args(["run", SCENARIO, "--instance", instance, "--respawn", "0", "--duration"])
        .arg(duration_s.to_string())
        .arg("--out")
        .arg(dir)
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .context("starting balbot run")
}

fn jitter_and_overshoot(dir: &Path) -> Result<(Percentiles, Percentiles)> {
    let stats = PlantStatsFile::read(&dir.join(pout::STATS_TOML)).with_context(|| format!("{}", dir.display()))?;
    let get = |k: &str| stats.latency.get(k).copied().unwrap_or_default();
    Ok((get("jitter"), get("deadline_overshoot")))
}

/// Run the measurement into `dir`; the timer floor of the same bench run
/// comes from `timer_dir` (its 1 kHz event default cell).
pub fn measure(dir: &Path, timer_dir: &Path, base: &str, duration_s: f64) -> Result<FaultTiming> {
    let served_dir = dir.join("served");
    let mut served = balbot_run(&served_dir, &format!("{base}-served"), duration_s)?;
    if !served.wait()?.success() {
        bail!("the served run failed");
    }
    let frozen_dir = dir.join("frozen");
    let instance = format!("{base}-frozen");
    let mut run = balbot_run(&frozen_dir, &instance, duration_s)?;
    let period_s = 1e-3;
    let (stop_at, frozen_s) = (duration_s / 4.0, duration_s * 3.0 / 8.0);
    let mut probe = Probe::attach(&instance)?;
    if !probe.wait_for((stop_at / period_s) as u64, Duration::from_secs(60)) {
        bail!("robot {instance} never reached tick {}", (stop_at / period_s) as u64);
    }
    let pid = find_process("balbot-controller", &instance).ok_or_else(|| anyhow!("no controller for {instance}"))?;
    signal_pid(pid, libc::SIGSTOP);
    let stopped = Instant::now();
    let first = probe.newest().map_or(0, |s| s.seq);
    std::thread::sleep(Duration::from_secs_f64(frozen_s));
    let last = probe.newest().map_or(first, |s| s.seq);
    let elapsed = stopped.elapsed();
    signal_pid(pid, libc::SIGCONT);
    // The robot may fall while its controller is frozen: the clock is what is measured.
    if !balbot_harness::exit::run_completed(&run.wait()?) {
        bail!("the frozen run failed");
    }
    let (served_jitter, _) = jitter_and_overshoot(&served_dir.join("sessions/plant-0"))?;
    let (frozen_jitter, frozen_overshoot) = jitter_and_overshoot(&frozen_dir.join("sessions/plant-0"))?;
    let timer = PeerResult::read(timer_dir, "timer-floor")?.latency;
    let result = FaultTiming {
        duration_s,
        frozen_s,
        served_jitter,
        frozen_jitter,
        frozen_overshoot,
        timer,
        ticks_while_frozen: last.saturating_sub(first),
        periods_while_frozen: (elapsed.as_secs_f64() / period_s) as u64,
    };
    std::fs::write(dir.join("clock-under-fault.toml"), toml::to_string(&result)?)?;
    Ok(result)
}
