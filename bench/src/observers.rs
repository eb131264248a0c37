//! `balbot bench-observers`: does the loop notice who watches it? The same
//! run, alternately alone (A) and with a recorder, a Foxglove server with a
//! subscribed client and a monitor polling `--once` (B), side by side in
//! one session: deadline-miss rate and round-trip p99 per run. With `--rt`
//! the loop runs SCHED_FIFO on its own cores, as on a robot: what remains
//! is what the observers' design costs, not their share of a busy CPU.
//!
//! The bound: B is "within noise" when its median lies inside the range of
//! the A runs widened by that range (the spread between identical runs on
//! this machine is the only honest scale of noise it has).

use anyhow::{bail, Context, Result};
use balbot_files::files::{PlantStatsFile, STATS_TOML};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};

/// One run's figures.
#[derive(Debug, Clone, Copy)]
pub struct RunFigures {
    pub miss_pct: f64,
    pub round_trip_p99_us: f64,
}

fn balbot() -> Result<PathBuf> {
    balbot_harness::binaries::sibling("balbot").map_err(anyhow::Error::msg)
}

fn spawn(args: &[&str]) -> Result<Child> {
    Command::new(balbot()?).args(args).stdout(Stdio::null()).stderr(Stdio::null()).spawn().context("starting balbot")
}

fn stop(mut child: Child) {
    balbot_harness::child::signal(&child, libc::SIGTERM);
    let _ = child.wait();
}

/// One `balbot run`, with the observers when `watched`.
fn run_once(
    out: &Path,
    instance: &str,
    scenario: &str,
    duration_s: f64,
    watched: bool,
    rt: bool,
) -> Result<RunFigures> {
    let d = duration_s.to_string();
    let out_s = out.display().to_string();
    let mut observers = Vec::new();
    let mut client = None;
    let mut run_args = vec!["run", scenario, "--duration", &d, "--instance", instance, "--out", &out_s];
    let record = out.join("observed.mcap").display().to_string();
    if watched {
        // The benchmark owns its output folder: a rerun replaces its recording.
        run_args.extend(["--record", &record, "--force"]);
    }
    if rt {
        run_args.push("--rt");
    }
    let run = Command::new(balbot()?).args(&run_args).stdout(Stdio::null()).stderr(Stdio::piped()).spawn()?;
    if watched {
        let port = std::net::TcpListener::bind("127.0.0.1:0")?.local_addr()?.port();
        let addr = format!("127.0.0.1:{port}");
        observers.push(spawn(&["monitor", "--instance", instance, "--foxglove", &addr])?);
        client = Some(foxglove_client(&addr)?);
        observers.push(
            Command::new("sh")
                .arg("-c")
                .arg(format!(
                    "while :; do '{}' monitor --instance {instance} --once >/dev/null 2>&1; sleep 1; done",
                    balbot()?.display()
                ))
                .spawn()?,
        );
    }
    let o = run.wait_with_output()?;
    let client_ok = client.as_mut().map_or(Ok(()), check_client);
    for c in observers.into_iter().chain(client) {
        stop(c);
    }
    client_ok?;
    if !balbot_harness::exit::run_completed(&o.status) {
        bail!("balbot run failed: {}", String::from_utf8_lossy(&o.stderr));
    }
    let p = PlantStatsFile::read(&out.join(STATS_TOML)).with_context(|| format!("reading {}", out.display()))?;
    let rt = p.latency.get("round_trip").map_or(0, |l| l.p99_ns);
    Ok(RunFigures {
        miss_pct: 100.0 * p.stats.counters.deadline_misses as f64 / p.stats.counters.states_published.max(1) as f64,
        round_trip_p99_us: rt as f64 / 1e3,
    })
}

/// A Foxglove client subscribed to every channel, in a process of its own
/// (`balbot-foxglove-client`), as the Foxglove app would be. A client that
/// cannot start fails the benchmark: B without it would measure nothing.
fn foxglove_client(addr: &str) -> Result<Child> {
    let binary = balbot_harness::binaries::sibling("balbot-foxglove-client").map_err(anyhow::Error::msg)?;
    Command::new(&binary)
        .arg(addr)
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .with_context(|| format!("starting the Foxglove client {}", binary.display()))
}

/// The client must still be connected when the run ends: one that gave up
/// (no server, a refused subscription) fails the benchmark with its reason.
fn check_client(client: &mut Child) -> Result<()> {
    if let Some(status) = client.try_wait()? {
        let mut err = String::new();
        if let Some(mut e) = client.stderr.take() {
            use std::io::Read as _;
            let _ = e.read_to_string(&mut err);
        }
        bail!("the Foxglove client ended during the run ({status}): {}", err.trim());
    }
    Ok(())
}

pub fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

fn range(v: &[f64]) -> (f64, f64) {
    v.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), x| (a.min(*x), b.max(*x)))
}

/// Within noise: B's median inside A's range widened by A's spread.
pub fn within_noise(a: &[f64], b_median: f64) -> bool {
    let (lo, hi) = range(a);
    let spread = hi - lo;
    b_median >= lo - spread && b_median <= hi + spread
}

pub fn bench(rounds: usize, duration_s: f64, scenario: &str, rt: bool, out: &Path) -> Result<String> {
    std::fs::create_dir_all(out)?;
    let (mut a, mut b) = (Vec::new(), Vec::new());
    for r in 0..rounds {
        for watched in [false, true] {
            let tag = if watched { "b" } else { "a" };
            let dir = out.join(format!("{tag}{r}"));
            let inst = format!("obs-{tag}{r}-{}", std::process::id());
            let f = run_once(&dir, &inst, scenario, duration_s, watched, rt)?;
            balbot_runtime::tell!(
                "round {r} {}: misses {:.3} %, round-trip p99 {:.1} µs",
                if watched { "B watched" } else { "A alone" },
                f.miss_pct,
                f.round_trip_p99_us
            );
            if watched {
                b.push(f)
            } else {
                a.push(f)
            }
        }
    }
    let col = |v: &[RunFigures], f: fn(&RunFigures) -> f64| v.iter().map(f).collect::<Vec<_>>();
    let (am, bm) = (col(&a, |f| f.miss_pct), col(&b, |f| f.miss_pct));
    let (ar, br) = (col(&a, |f| f.round_trip_p99_us), col(&b, |f| f.round_trip_p99_us));
    let verdict =
        |x: &[f64], y: &[f64]| if within_noise(x, median(y.to_vec())) { "within noise" } else { "OUTSIDE noise" };
    let mut s = format!(
        "# Does the loop notice its observers?\n\n{scenario}, {duration_s} s per run, {rounds} rounds A/B alternating on this machine. \
         A: the run alone. B: the same run with `--record`, `balbot monitor --foxglove` with a client subscribed to every channel, \
         and `balbot monitor --once` every second{}. Bound: B's median inside the range of the A runs widened by that range.\n\n\
         | run | misses [%] | round-trip p99 [µs] |\n|---|---|---|\n",
        if rt { "; both runs `--rt` (SCHED_FIFO, plant and controller pinned to a core each)" } else { "" }
    );
    for (i, (x, y)) in a.iter().zip(&b).enumerate() {
        s += &format!(
            "| A{i} | {:.3} | {:.1} |\n| B{i} | {:.3} | {:.1} |\n",
            x.miss_pct, x.round_trip_p99_us, y.miss_pct, y.round_trip_p99_us
        );
    }
    s += &format!(
        "\nmedians: misses A {:.3} % vs B {:.3} % ({}); round-trip p99 A {:.1} µs vs B {:.1} µs ({})\n",
        median(am.clone()),
        median(bm.clone()),
        verdict(&am, &bm),
        median(ar.clone()),
        median(br.clone()),
        verdict(&ar, &br)
    );
    std::fs::write(out.join("report.md"), &s)?;
    Ok(s)
}
