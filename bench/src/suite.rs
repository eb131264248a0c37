//! `balbot bench`: the matrix (rates × wake modes × scheduling), each cell
//! measured as balbot and beside its floors in the same run — transport
//! floor, Unix-socket loop, OS timer floor (and cyclictest where installed)
//! — plus the compute floor once. Results: one folder per cell, report.md.

use crate::compute_floor;
use crate::report;
use anyhow::{bail, Context, Result};
use balbot_interfaces::services::WaitMode;
use balbot_interfaces::Scenario;
use indicatif::{ProgressBar, ProgressStyle};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};

/// The scenario every cell runs.
pub const SCENARIO: &str = "balance-body";
/// SCHED_FIFO priority of the real-time cells.
pub const RT_PRIORITY: u8 = 80;
pub const RATES_HZ: [f64; 3] = [1000.0, 5000.0, 10000.0];

#[derive(Debug, Clone)]
pub struct SuiteSpec {
    pub out: PathBuf,
    /// Seconds per measurement (balbot, transport, UDS, timer) per cell.
    pub duration_s: f64,
    /// Iterations of the compute floor.
    pub compute_iterations: u64,
    pub quick: bool,
}

impl SuiteSpec {
    pub fn quick(out: PathBuf) -> Self {
        Self { out, duration_s: 0.4, compute_iterations: 50_000, quick: true }
    }

    pub fn full(out: PathBuf) -> Self {
        Self { out, duration_s: 10.0, compute_iterations: 1_000_000, quick: false }
    }
}

/// One cell of the matrix.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Cell {
    pub rate_hz: f64,
    pub wait: WaitMode,
    /// SCHED_FIFO + pinned to separate cores.
    pub rt: bool,
}

impl Cell {
    pub fn tag(&self) -> String {
        format!("{:.0}hz-{}-{}", self.rate_hz, self.wait.name(), if self.rt { "fifo-pinned" } else { "default" })
    }

    pub fn period_ns(&self) -> u64 {
        (1e9 / self.rate_hz).round() as u64
    }
}

pub fn cells() -> Vec<Cell> {
    let mut v = Vec::new();
    for rate_hz in RATES_HZ {
        for wait in [WaitMode::Event, WaitMode::Spin] {
            for rt in [false, true] {
                v.push(Cell { rate_hz, wait, rt });
            }
        }
    }
    v
}

fn sibling(name: &str) -> Result<PathBuf> {
    balbot_interfaces::binaries::sibling(name).map_err(anyhow::Error::msg)
}

fn peer(role: &str, cell: &Cell, instance: &str, dir: &Path, name: &str, duration: f64, cpu: usize) -> Result<Child> {
    let mut cmd = Command::new(sibling("balbot-bench-peer")?);
    cmd.arg(role)
        .args(["--instance", instance, "--name", name, "--wait", cell.wait.name()])
        .arg("--rate")
        .arg(cell.rate_hz.to_string())
        .arg("--duration")
        .arg(duration.to_string())
        .arg("--out")
        .arg(dir)
        .stdout(Stdio::null())
        .stderr(Stdio::piped());
    if cell.rt {
        cmd.args(["--priority", &RT_PRIORITY.to_string(), "--cpu", &cpu.to_string()]);
    }
    cmd.spawn().with_context(|| format!("starting balbot-bench-peer {role}"))
}

fn finish(child: Child, what: &str) -> Result<()> {
    let out = child.wait_with_output()?;
    if !out.status.success() {
        bail!("{what} failed ({}): {}", out.status, String::from_utf8_lossy(&out.stderr));
    }
    Ok(())
}

fn pair(first: Child, second: Child, what: &str) -> Result<()> {
    let a = finish(second, what);
    let b = finish(first, what);
    a.and(b)
}

fn run_cell(cell: &Cell, dir: &Path, spec: &SuiteSpec, bar: &ProgressBar) -> Result<()> {
    std::fs::create_dir_all(dir)?;
    let base = format!("bench{}-{}", std::process::id(), cell.tag());
    let d = spec.duration_s;

    bar.set_message(format!("{} balbot", cell.tag()));
    let mut cmd = Command::new(sibling("balbot")?);
    cmd.args(["run", SCENARIO, "--wait", cell.wait.name(), "--instance", &format!("{base}-b")])
        .arg("--rate")
        .arg(cell.rate_hz.to_string())
        .arg("--duration")
        .arg(d.to_string())
        .arg("--out")
        .arg(dir.join("balbot"))
        .stdout(Stdio::null())
        .stderr(Stdio::piped());
    if cell.rt {
        cmd.arg("--rt");
    }
    finish(cmd.spawn()?, "balbot run")?;
    bar.inc(1);

    bar.set_message(format!("{} transport floor", cell.tag()));
    let pong = peer("pong", cell, &format!("{base}-t"), dir, "transport-pong", d, 1)?;
    let ping = peer("ping", cell, &format!("{base}-t"), dir, "transport-floor", d, 0)?;
    pair(pong, ping, "transport floor")?;
    bar.inc(1);

    bar.set_message(format!("{} unix-socket loop", cell.tag()));
    let ctl = peer("uds-controller", cell, &format!("{base}-u"), dir, "uds-controller", d, 1)?;
    let plant = peer("uds-plant", cell, &format!("{base}-u"), dir, "uds-loop", d, 0)?;
    pair(ctl, plant, "unix-socket loop")?;
    bar.inc(1);

    bar.set_message(format!("{} OS timer floor", cell.tag()));
    finish(peer("timer", cell, &format!("{base}-x"), dir, "timer-floor", d, 0)?, "timer floor")?;
    if let Some(c) = crate::timer_floor::cyclictest(
        cell.period_ns() / 1000,
        if cell.rt { RT_PRIORITY } else { 0 },
        0,
        (d * cell.rate_hz) as u64,
    ) {
        std::fs::write(dir.join("cyclictest.toml"), toml::to_string(&c)?)?;
    }
    bar.inc(1);
    Ok(())
}

/// Run the whole suite; returns the path of report.md.
pub fn run(spec: &SuiteSpec) -> Result<PathBuf> {
    std::fs::create_dir_all(&spec.out).with_context(|| format!("creating {}", spec.out.display()))?;
    let cells = cells();
    let steps = cells.len() as u64 * 4;
    let bar = ProgressBar::new(steps);
    bar.set_style(
        ProgressStyle::with_template("{bar:30} {pos}/{len} [{elapsed_precise}, ETA {eta}] {msg}")
            .unwrap_or_else(|_| ProgressStyle::default_bar()),
    );
    let scenario = Scenario::load(SCENARIO)?;
    bar.set_message("compute floor");
    let floor = compute_floor::measure(&scenario, spec.compute_iterations);
    floor.controller_step.write_hgrm(&spec.out.join("compute-controller-step.hgrm"))?;
    floor.plant_step.write_hgrm(&spec.out.join("compute-plant-step.hgrm"))?;
    for cell in &cells {
        let dir = spec.out.join("cells").join(cell.tag());
        run_cell(cell, &dir, spec, &bar).with_context(|| format!("cell {}", cell.tag()))?;
    }
    bar.finish_with_message("done");
    let path = spec.out.join("report.md");
    let text = report::render(spec, &cells, &floor)?;
    std::fs::write(&path, text)?;
    Ok(path)
}
