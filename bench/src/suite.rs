//! `balbot bench`: the matrix (rates × wake modes × scheduling), each cell
//! measured as balbot in both apply modes and beside its floors in the same
//! run — transport floor, Unix-socket loop, OS timer floor (and cyclictest
//! where installed); once per run the compute floor, the waiting mechanisms
//! side by side, the clock under a frozen controller and the loop under a
//! notification flood, the CAN bus budget of the ODrive adapter, and the
//! Zenoh bridge's cost and latency. Results: one folder per cell and per
//! measurement, report.md.

use crate::compute_floor;
use crate::mechanism::WakeMechanism;
use crate::report;
use anyhow::{bail, Context, Result};
use balbot_model::{ApplyMode, Scenario};
use balbot_runtime::WaitMode;
use indicatif::{ProgressBar, ProgressStyle};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};

/// The scenario every cell runs.
pub const SCENARIO: &str = "balance-body";
/// SCHED_FIFO priority of the real-time cells.
pub const RT_PRIORITY: u8 = 80;
pub const RATES_HZ: [f64; 3] = [1000.0, 5000.0, 10000.0];
/// The rates the waiting mechanisms are compared at (event mode, default scheduling).
pub const MECHANISM_RATES_HZ: [f64; 2] = [1000.0, 10000.0];
/// Steps of the progress bar per cell: balbot twice, three floors.
const STEPS_PER_CELL: u64 = 5;

#[derive(Debug, Clone)]
pub struct SuiteSpec {
    pub out: PathBuf,
    /// Seconds per measurement (balbot, transport, UDS, timer) per cell.
    pub duration_s: f64,
    /// Iterations of the compute floor.
    pub compute_iterations: u64,
    /// Length of each run of the clock-under-fault measurement [s].
    pub fault_run_s: f64,
    /// Length of each run of the notification-flood measurement [s].
    pub flood_run_s: f64,
    /// Length of each cell of the CAN bus budget [s].
    pub bus_run_s: f64,
    /// Rounds (A then B) and run length of the Zenoh bridge's A/B [s].
    pub bridge_rounds: usize,
    pub bridge_run_s: f64,
    pub quick: bool,
}

impl SuiteSpec {
    pub fn quick(out: PathBuf) -> Self {
        Self {
            out,
            duration_s: 0.4,
            compute_iterations: 50_000,
            fault_run_s: 2.0,
            flood_run_s: 2.0,
            bus_run_s: 1.5,
            bridge_rounds: 2,
            bridge_run_s: 3.0,
            quick: true,
        }
    }

    pub fn full(out: PathBuf) -> Self {
        Self {
            out,
            duration_s: 10.0,
            compute_iterations: 1_000_000,
            fault_run_s: 8.0,
            flood_run_s: 8.0,
            bus_run_s: 10.0,
            bridge_rounds: 3,
            bridge_run_s: 10.0,
            quick: false,
        }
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

/// Where balbot's run of `apply` mode goes inside a cell's folder.
pub fn balbot_dir(apply: ApplyMode) -> &'static str {
    match apply {
        ApplyMode::SameTick => "balbot",
        ApplyMode::NextTick => "balbot-next-tick",
    }
}

/// The folder of one mechanism's measurements at `rate_hz`.
pub fn mechanism_dir(out: &Path, mechanism: WakeMechanism, rate_hz: f64) -> PathBuf {
    out.join("mechanisms").join(format!("{:.0}hz-{}", rate_hz, mechanism.name()))
}

pub fn sibling(name: &str) -> Result<PathBuf> {
    balbot_harness::binaries::sibling(name).map_err(anyhow::Error::msg)
}

/// One bench peer process.
struct Peer<'a> {
    role: &'a str,
    cell: &'a Cell,
    instance: &'a str,
    dir: &'a Path,
    name: &'a str,
    duration_s: f64,
    cpu: usize,
    mechanism: WakeMechanism,
}

impl Peer<'_> {
    fn spawn(&self) -> Result<Child> {
        let mut cmd = Command::new(sibling("balbot-bench-peer")?);
        cmd.arg(self.role)
            .args(["--instance", self.instance, "--name", self.name, "--wait", self.cell.wait.name()])
            .args(["--mechanism", self.mechanism.name()])
            .arg("--rate")
            .arg(self.cell.rate_hz.to_string())
            .arg("--duration")
            .arg(self.duration_s.to_string())
            .arg("--out")
            .arg(self.dir)
            .stdout(Stdio::null())
            .stderr(Stdio::piped());
        if self.cell.rt {
            cmd.args(["--priority", &RT_PRIORITY.to_string(), "--cpu", &self.cpu.to_string()]);
        }
        cmd.spawn().with_context(|| format!("starting balbot-bench-peer {}", self.role))
    }
}

fn finish(child: Child, what: &str) -> Result<()> {
    let out = child.wait_with_output()?;
    // A run whose robot went safe or fell was still measured.
    if !balbot_harness::exit::run_completed(&out.status) {
        bail!("{what} failed ({}): {}", out.status, String::from_utf8_lossy(&out.stderr));
    }
    Ok(())
}

/// Two peers that meet on one instance: the server first, then the client.
fn pair(server: Peer<'_>, client: Peer<'_>, what: &str) -> Result<()> {
    let s = server.spawn()?;
    let c = client.spawn()?;
    let a = finish(c, what);
    let b = finish(s, what);
    a.and(b)
}

fn balbot_run(cell: &Cell, apply: ApplyMode, instance: &str, dir: &Path, duration_s: f64) -> Result<()> {
    let mut cmd = Command::new(sibling("balbot")?);
    cmd.args(["run", SCENARIO, "--wait", cell.wait.name(), "--apply", apply.name(), "--instance", instance])
        .args(["--respawn", "0"])
        .arg("--rate")
        .arg(cell.rate_hz.to_string())
        .arg("--duration")
        .arg(duration_s.to_string())
        .arg("--out")
        .arg(dir.join(balbot_dir(apply)))
        .stdout(Stdio::null())
        .stderr(Stdio::piped());
    if cell.rt {
        cmd.arg("--rt");
    }
    finish(cmd.spawn()?, &format!("balbot run ({})", apply.name()))
}

fn run_cell(cell: &Cell, dir: &Path, spec: &SuiteSpec, bar: &ProgressBar) -> Result<()> {
    std::fs::create_dir_all(dir)?;
    let base = format!("bench{}-{}", std::process::id(), cell.tag());
    let d = spec.duration_s;
    for (apply, tag) in [(ApplyMode::SameTick, "b"), (ApplyMode::NextTick, "n")] {
        bar.set_message(format!("{} balbot {}", cell.tag(), apply.name()));
        balbot_run(cell, apply, &format!("{base}-{tag}"), dir, d)?;
        bar.inc(1);
    }

    let peer = |role, instance, name, cpu| Peer {
        role,
        cell,
        instance,
        dir,
        name,
        duration_s: d,
        cpu,
        mechanism: WakeMechanism::Balbot,
    };
    bar.set_message(format!("{} transport floor", cell.tag()));
    let t = format!("{base}-t");
    pair(peer("pong", &t, "transport-pong", 1), peer("ping", &t, "transport-floor", 0), "transport floor")?;
    bar.inc(1);

    bar.set_message(format!("{} unix-socket loop", cell.tag()));
    let u = format!("{base}-u");
    pair(peer("uds-controller", &u, "uds-controller", 1), peer("uds-plant", &u, "uds-loop", 0), "unix-socket loop")?;
    bar.inc(1);

    bar.set_message(format!("{} OS timer floor", cell.tag()));
    finish(peer("timer", &format!("{base}-x"), "timer-floor", 0).spawn()?, "timer floor")?;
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

/// Each waiting mechanism at each comparison rate: a ping-pong (what a
/// notified wake costs) and the deadline floor (how late an unanswered one ends).
fn run_mechanisms(spec: &SuiteSpec, bar: &ProgressBar) -> Result<()> {
    for rate_hz in MECHANISM_RATES_HZ {
        let cell = Cell { rate_hz, wait: WaitMode::Event, rt: false };
        for mechanism in WakeMechanism::ALL {
            bar.set_message(format!("waiting mechanism {} at {rate_hz:.0} Hz", mechanism.name()));
            let dir = mechanism_dir(&spec.out, mechanism, rate_hz);
            std::fs::create_dir_all(&dir)?;
            let instance = format!("bench{}-m{rate_hz:.0}-{}", std::process::id(), mechanism.name());
            let peer = |role, name| Peer {
                role,
                cell: &cell,
                instance: &instance,
                dir: &dir,
                name,
                duration_s: spec.duration_s,
                cpu: 0,
                mechanism,
            };
            pair(peer("pong", "pong"), peer("ping", "ping"), "mechanism ping-pong")?;
            finish(peer("deadline", "deadline").spawn()?, "deadline floor")?;
            bar.inc(1);
        }
    }
    Ok(())
}

/// Run the whole suite; returns the path of report.md.
pub fn run(spec: &SuiteSpec) -> Result<PathBuf> {
    std::fs::create_dir_all(&spec.out).with_context(|| format!("creating {}", spec.out.display()))?;
    let cells = cells();
    let steps = cells.len() as u64 * STEPS_PER_CELL + (MECHANISM_RATES_HZ.len() * WakeMechanism::ALL.len()) as u64 + 4;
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
    run_mechanisms(spec, &bar)?;
    bar.set_message("clock under a frozen controller");
    let first = cells.first().map(|c| spec.out.join("cells").join(c.tag())).context("no cells")?;
    let fault = crate::faults::measure(
        &spec.out.join("clock-under-fault"),
        &first,
        &format!("bench{}-fault", std::process::id()),
        spec.fault_run_s,
    )
    .context("clock under a frozen controller")?;
    bar.inc(1);
    bar.set_message("loop under a notification flood");
    let flood = crate::flood::measure(
        &spec.out.join("notification-flood"),
        &format!("bench{}-flood", std::process::id()),
        spec.flood_run_s,
    )
    .context("loop under a notification flood")?;
    bar.inc(1);
    bar.set_message("CAN bus budget (ODrive, hardware in the loop)");
    let bus =
        crate::bus::measure(&spec.out.join("bus-budget"), &format!("bench{}-bus", std::process::id()), spec.bus_run_s)
            .context("CAN bus budget")?;
    bar.inc(1);
    bar.set_message("the Zenoh bridge (A/B, a remote command's latency)");
    let bridge = bridge_section(spec).context("the Zenoh bridge")?;
    bar.inc(1);
    bar.finish_with_message("done");
    let path = spec.out.join("report.md");
    let mut text = report::render(spec, &cells, &floor, &fault, &flood, &bus)?;
    // Its own report, one heading down.
    text.push_str(&format!("\n#{bridge}"));
    std::fs::write(&path, text)?;
    Ok(path)
}

/// The Zenoh bridge's A/B, measured by `balbot bench-bridge` (the bridge's
/// own tool: this crate links no network stack), its report as it printed it.
fn bridge_section(spec: &SuiteSpec) -> Result<String> {
    let out = spec.out.join("zenoh-bridge");
    let o = Command::new(sibling("balbot")?)
        .arg("bench-bridge")
        .args(["--rounds", &spec.bridge_rounds.to_string(), "--duration", &spec.bridge_run_s.to_string()])
        .arg("--out")
        .arg(&out)
        .stdin(Stdio::null())
        .output()
        .context("running balbot bench-bridge")?;
    if !o.status.success() {
        bail!(
            "balbot bench-bridge failed ({}): {}",
            balbot_harness::child::describe(&o.status),
            String::from_utf8_lossy(&o.stderr).trim()
        );
    }
    Ok(String::from_utf8_lossy(&o.stdout).into_owned())
}
