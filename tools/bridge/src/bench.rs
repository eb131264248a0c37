//! `balbot bench-bridge`: what the Zenoh bridge costs the loop and what a
//! remote command costs in time. The same 1 kHz run, alternately alone (A)
//! and with `balbot bridge` attached (B): a remote client (in this process,
//! over loopback TCP, with an operator's credentials) takes its telemetry
//! and sends a command every 100 ms, as a teleop would.
//!
//! A remote command's latency is measured on one clock (CLOCK_MONOTONIC,
//! one machine): from the client's `put` to the bridge forwarding it into
//! the command service (its publish time), and to the controller's first
//! answer to a state it received after that (an upper bound of when the
//! command was applied: the controller takes new commands each tick).
//! Each command is told apart by its yaw rate (k × 1e-9 rad/s: the robot
//! does not turn).

use crate::remote::{Received, Remote};
use anyhow::{bail, Context, Result};
use balbot_bench::observers::{median, within_noise};
use balbot_files::files::{PlantStatsFile, STATS_TOML};
use balbot_wire::clock::monotonic_ns;
use balbot_wire::ports::ReaderPorts;
use balbot_wire::services::ServiceNames;
use balbot_wire::{motion_mode, MotionCommand};
use std::collections::{HashMap, VecDeque};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

/// The scenario: it takes motion commands, at 1 kHz.
pub const SCENARIO: &str = "hold-position-real";
/// How often the remote client commands.
const COMMAND_PERIOD: Duration = Duration::from_millis(100);
/// The steady window starts here [ns]: the loop with its peers connected
/// (start-up is reported beside it, as the whole run's misses).
const STEADY_FROM_NS: u64 = 2_000_000_000;
/// Yaw rate step that tells commands apart [rad/s].
const TAG_RAD_S: f64 = 1e-9;

fn config(name: &str) -> String {
    format!("{}/../../deploy/zenoh/{name}", env!("CARGO_MANIFEST_DIR"))
}

fn balbot() -> Result<PathBuf> {
    balbot_harness::binaries::sibling("balbot").map_err(anyhow::Error::msg)
}

/// One run's figures.
#[derive(Debug, Clone, Default)]
pub struct RunFigures {
    /// Over the whole run, start-up included.
    pub miss_pct: f64,
    /// From plant time `STEADY_FROM_NS` on (the loop with its peers connected).
    pub steady_miss_pct: f64,
    pub round_trip_p99_us: f64,
    /// B only: states received over Zenoh per second.
    pub telemetry_hz: f64,
    /// B only: client put → forwarded, and → first answer after [µs].
    pub forwarded_us: Vec<f64>,
    pub applied_us: Vec<f64>,
}

fn run_once(out: &Path, instance: &str, duration_s: f64, bridged: bool) -> Result<RunFigures> {
    let (d, out_s) = (duration_s.to_string(), out.display().to_string());
    // B's bridge and client are up before the run starts: what is measured
    // is the loop with them attached, not Zenoh starting its threads.
    let attached = if bridged { Some(attach(instance)?) } else { None };
    let mut run = Command::new(balbot()?)
        .args(["run", SCENARIO, "--duration", &d, "--rt", "--instance", instance, "--out", &out_s])
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()?;
    let mut figures = RunFigures::default();
    let local = ReaderPorts::open("bench-bridge", &ServiceNames::new(instance)?)?;
    let mut window = SteadyWindow::default();
    let measured = match attached {
        Some((bridge, client)) => {
            let m = client.measure(&local, &mut window, &mut run, &mut figures);
            stop(bridge);
            m
        }
        None => watch(&local, &mut window, &mut run),
    };
    if let Err(e) = measured {
        stop(run);
        return Err(e);
    }
    figures.steady_miss_pct = window.miss_pct();
    let o = run.wait_with_output()?;
    if !balbot_harness::exit::run_completed(&o.status) {
        bail!("balbot run failed: {}", String::from_utf8_lossy(&o.stderr));
    }
    let p = PlantStatsFile::read(&out.join(STATS_TOML)).with_context(|| format!("reading {}", out.display()))?;
    figures.round_trip_p99_us = p.latency.get("round_trip").map_or(0, |l| l.p99_ns) as f64 / 1e3;
    figures.miss_pct =
        100.0 * p.stats.counters.deadline_misses as f64 / p.stats.counters.states_published.max(1) as f64;
    Ok(figures)
}

/// The plant's counters at the start of the steady window and the newest.
#[derive(Debug, Default)]
struct SteadyWindow {
    first: Option<(u64, u64)>,
    last: Option<(u64, u64)>,
}

impl SteadyWindow {
    fn take(&mut self, local: &ReaderPorts) -> Result<()> {
        while let Some(s) = local.stats[0].receive()? {
            if s.uptime_ns >= STEADY_FROM_NS {
                self.first.get_or_insert((s.ticks, s.misses));
                self.last = Some((s.ticks, s.misses));
            }
        }
        Ok(())
    }

    fn miss_pct(&self) -> f64 {
        match (self.first, self.last) {
            (Some((t0, m0)), Some((t1, m1))) if t1 > t0 => 100.0 * (m1 - m0) as f64 / (t1 - t0) as f64,
            _ => f64::NAN,
        }
    }
}

/// A's side: only the plant's stats, for the same window, until `run` ends.
fn watch(local: &ReaderPorts, window: &mut SteadyWindow, run: &mut Child) -> Result<()> {
    while run.try_wait()?.is_none() {
        window.take(local)?;
        std::thread::sleep(Duration::from_millis(20));
    }
    Ok(())
}

/// A bridge for robot `instance` and a remote client connected to it.
fn attach(instance: &str) -> Result<(Child, Client)> {
    let port = std::net::TcpListener::bind("127.0.0.1:0")?.local_addr()?.port();
    let endpoint = format!("tcp/127.0.0.1:{port}");
    let bridge_config = config("bridge.json5");
    let bridge = Command::new(balbot()?)
        .args(["bridge", "--instance", instance, "--listen", &endpoint, "--zenoh-config", &bridge_config])
        .arg("--allow-commands")
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()?;
    let start = Instant::now();
    while std::net::TcpStream::connect(("127.0.0.1", port)).is_err() {
        if start.elapsed() > Duration::from_secs(20) {
            stop(bridge);
            bail!("the bridge does not listen on {endpoint}");
        }
        std::thread::sleep(Duration::from_millis(5));
    }
    let operator = config("operator.json5");
    match Remote::connect(&endpoint, Some(Path::new(&operator)), instance) {
        Ok(remote) => Ok((bridge, Client { remote })),
        Err(e) => {
            stop(bridge);
            Err(e.into())
        }
    }
}

fn stop(mut child: Child) {
    balbot_harness::child::signal(&child, libc::SIGTERM);
    let _ = child.wait();
}

/// The remote client: telemetry in, a command every 100 ms out.
struct Client {
    remote: Remote,
}

impl Client {
    /// Until `run` ends.
    fn measure(
        &self,
        local: &ReaderPorts,
        window: &mut SteadyWindow,
        run: &mut Child,
        f: &mut RunFigures,
    ) -> Result<()> {
        let mut telemetry = self.remote.telemetry()?;
        let mut commander = self.remote.commander()?;
        let mut sent: HashMap<u64, u64> = HashMap::new();
        let mut forwarded: VecDeque<(u64, u64)> = VecDeque::new();
        let mut answers: VecDeque<(u64, u64)> = VecDeque::new();
        let (mut states, mut first_state, mut last_state) = (0u64, None, Instant::now());
        let mut k = 0u64;
        let mut next_command: Option<Instant> = None;
        while run.try_wait()?.is_none() {
            telemetry.drain(|r| {
                if let Received::State(_) = r {
                    states += 1;
                    first_state.get_or_insert_with(Instant::now);
                    last_state = Instant::now();
                }
            });
            // Commands from 0.5 s after the first state: a loop that runs.
            let due = *next_command.get_or_insert_with(|| Instant::now() + Duration::from_millis(500));
            if first_state.is_none() {
                next_command = None;
            } else if Instant::now() >= due {
                k += 1;
                let c = MotionCommand {
                    mode: motion_mode::VELOCITY,
                    omega_rad_s: k as f64 * TAG_RAD_S,
                    ..Default::default()
                };
                sent.insert(k, monotonic_ns());
                commander.send(&c)?;
                next_command = Some(due + COMMAND_PERIOD);
            }
            while let Some(c) = local.command.receive()? {
                forwarded.push_back(((c.omega_rad_s / TAG_RAD_S).round() as u64, c.publish_time_ns));
            }
            while let Some(t) = local.streams.torque.receive()? {
                answers.push_back((t.receive_time_ns, t.publish_time_ns));
            }
            // A forwarded command is judged once an answer after it is in.
            while let Some(&(tag, fwd_ns)) = forwarded.front() {
                let Some(&(_, applied_ns)) = answers.iter().find(|(rx, _)| *rx >= fwd_ns) else { break };
                if let Some(sent_ns) = sent.remove(&tag) {
                    f.forwarded_us.push(fwd_ns.saturating_sub(sent_ns) as f64 / 1e3);
                    f.applied_us.push(applied_ns.saturating_sub(sent_ns) as f64 / 1e3);
                }
                forwarded.pop_front();
                answers.retain(|(rx, _)| *rx >= fwd_ns);
            }
            while answers.len() > 4096 {
                answers.pop_front();
            }
            window.take(local)?;
            std::thread::sleep(Duration::from_micros(500));
        }
        if let Some(first) = first_state {
            f.telemetry_hz = states.saturating_sub(1) as f64 / last_state.duration_since(first).as_secs_f64().max(1e-9);
        }
        if f.applied_us.is_empty() {
            bail!("no remote command reached the controller ({k} sent)");
        }
        Ok(())
    }
}

fn percentile(v: &[f64], p: f64) -> f64 {
    let mut s = v.to_vec();
    s.sort_by(f64::total_cmp);
    s[((s.len() - 1) as f64 * p).round() as usize]
}

/// The benchmark: `rounds` of A then B, `duration_s` each; report.md in `out`.
pub fn bench(rounds: usize, duration_s: f64, out: &Path) -> Result<String> {
    std::fs::create_dir_all(out)?;
    let (mut a, mut b) = (Vec::new(), Vec::new());
    for r in 0..rounds {
        for bridged in [false, true] {
            let tag = if bridged { "b" } else { "a" };
            let inst = format!("brb-{tag}{r}-{}", std::process::id());
            let f = run_once(&out.join(format!("{tag}{r}")), &inst, duration_s, bridged)?;
            balbot_runtime::tell!(
                "round {r} {}: misses {:.3} % from 2 s ({:.3} % whole run), round-trip p99 {:.1} µs",
                if bridged { "B bridged" } else { "A alone" },
                f.steady_miss_pct,
                f.miss_pct,
                f.round_trip_p99_us
            );
            if bridged {
                b.push(f)
            } else {
                a.push(f)
            }
        }
    }
    render(&a, &b, rounds, duration_s, out)
}

fn render(a: &[RunFigures], b: &[RunFigures], rounds: usize, duration_s: f64, out: &Path) -> Result<String> {
    let col = |v: &[RunFigures], f: fn(&RunFigures) -> f64| v.iter().map(f).collect::<Vec<_>>();
    let (am, bm) = (col(a, |f| f.steady_miss_pct), col(b, |f| f.steady_miss_pct));
    let (aw, bw) = (col(a, |f| f.miss_pct), col(b, |f| f.miss_pct));
    let (ar, br) = (col(a, |f| f.round_trip_p99_us), col(b, |f| f.round_trip_p99_us));
    let verdict =
        |x: &[f64], y: &[f64]| if within_noise(x, median(y.to_vec())) { "within noise" } else { "OUTSIDE noise" };
    let fwd: Vec<f64> = b.iter().flat_map(|f| f.forwarded_us.iter().copied()).collect();
    let app: Vec<f64> = b.iter().flat_map(|f| f.applied_us.iter().copied()).collect();
    let mut s = format!(
        "# The Zenoh bridge: its cost to the loop, a remote command's latency\n\n\
         {SCENARIO} at 1 kHz `--rt`, {duration_s} s per run, {rounds} rounds A/B alternating. A: the run alone. \
         B: the same run with `balbot bridge` (authenticated, access control) and a remote client over loopback TCP \
         taking the 50 Hz telemetry and sending a command every 100 ms. Bound: B's median inside the range of the \
         A runs widened by that range. Misses are counted from plant time 2 s on (the loop with its peers connected); \
         the whole run's, start-up included, beside them.\n\n\
         | run | misses from 2 s [%] | misses, whole run [%] | round-trip p99 [µs] | telemetry [Hz] |\n|---|---|---|---|---|\n"
    );
    for (i, (x, y)) in a.iter().zip(b).enumerate() {
        s += &format!(
            "| A{i} | {:.3} | {:.3} | {:.1} | |\n| B{i} | {:.3} | {:.3} | {:.1} | {:.1} |\n",
            x.steady_miss_pct,
            x.miss_pct,
            x.round_trip_p99_us,
            y.steady_miss_pct,
            y.miss_pct,
            y.round_trip_p99_us,
            y.telemetry_hz
        );
    }
    s += &format!(
        "\nmedians: misses from 2 s A {:.3} % vs B {:.3} % ({}); whole run A {:.3} % vs B {:.3} %; \
         round-trip p99 A {:.1} µs vs B {:.1} µs ({})\n\n\
         remote command latency over {} commands [µs]: client put → forwarded by the bridge p50 {:.0} p99 {:.0} max {:.0}; \
         → the controller's first answer after it p50 {:.0} p99 {:.0} max {:.0}\n",
        median(am.clone()),
        median(bm.clone()),
        verdict(&am, &bm),
        median(aw),
        median(bw),
        median(ar.clone()),
        median(br.clone()),
        verdict(&ar, &br),
        app.len(),
        percentile(&fwd, 0.5),
        percentile(&fwd, 0.99),
        percentile(&fwd, 1.0),
        percentile(&app, 0.5),
        percentile(&app, 0.99),
        percentile(&app, 1.0),
    );
    std::fs::write(out.join("report.md"), &s)?;
    Ok(s)
}
