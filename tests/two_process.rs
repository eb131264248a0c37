//! The two real processes, launched by `balbot run`, against the offline
//! simulator: lockstep equals `balbot sim` (sampled) to 1e-12, in both apply
//! modes; real time at 1 kHz equals lockstep up to the first deadline miss
//! or overrun; nothing is lost; the histograms parse and count every tick.

use balbot_controller::output::{self as cout, ControllerStatsFile};
use balbot_files::files::{self as pout, PlantStatsFile};
use balbot_files::{trajectory, TrajectoryRow};
use balbot_model::{ControlMode, Scenario};
use balbot_offline::offline::simulate;
use balbot_runtime::latency::Hgrm;
use std::path::Path;
use std::process::Command;

const DURATION_S: f64 = 3.0;

fn instance(tag: &str) -> String {
    format!("test-{tag}-{}", std::process::id())
}

fn balbot_run(out: &Path, inst: &str, extra: &[&str]) {
    let o = Command::new(env!("CARGO_BIN_EXE_balbot"))
        .args(["run", "paper-fig3", "--duration", &DURATION_S.to_string(), "--instance", inst])
        .arg("--out")
        .arg(out)
        .args(extra)
        .output()
        .expect("balbot runs");
    assert!(
        o.status.success(),
        "balbot run failed:\nstdout:\n{}\nstderr:\n{}",
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    );
    let report = std::fs::read_to_string(out.join("report.txt")).unwrap();
    assert!(report.contains("tracking summary: paper-fig3") && report.contains("timing budget"), "{report}");
}

/// The offline simulator in sampled mode, the way the processes always run.
fn offline_sampled() -> Vec<TrajectoryRow> {
    let mut spec = Scenario::builtin("paper-fig3").unwrap().unwrap().spec;
    spec.mode = ControlMode::Sampled;
    spec.duration_s = DURATION_S;
    simulate(&Scenario::from_spec(spec, "paper-fig3", None).unwrap()).unwrap()
}

fn columns(r: &TrajectoryRow) -> [f64; 16] {
    [
        r.t,
        r.x,
        r.y,
        r.theta,
        r.phi1,
        r.phi2,
        r.alpha,
        r.eta1,
        r.eta2,
        r.alpha_dot,
        r.tau1,
        r.tau2,
        r.alpha_d.unwrap_or(f64::NAN),
        r.e_alpha.unwrap_or(f64::NAN),
        r.e_eta1.unwrap_or(f64::NAN),
        r.e_eta2.unwrap_or(f64::NAN),
    ]
}

/// Largest difference over the first `n` rows, every column.
fn max_diff(a: &[TrajectoryRow], b: &[TrajectoryRow], n: usize) -> f64 {
    a.iter()
        .zip(b)
        .take(n)
        .flat_map(|(x, y)| columns(x).into_iter().zip(columns(y)).map(|(u, v)| (u - v).abs()))
        .fold(0.0, |m, d| if d.is_nan() { f64::INFINITY } else { m.max(d) })
}

fn check_histograms(dir: &Path, plant: &PlantStatsFile, ctrl: &ControllerStatsFile) {
    let count = |name: &str| Hgrm::read(&dir.join(name)).unwrap_or_else(|e| panic!("{e}")).total_count;
    assert_eq!(count(pout::JITTER_HGRM), if plant.stats.lockstep { 0 } else { plant.stats.counters.states_published });
    assert_eq!(count(pout::ROUND_TRIP_HGRM), plant.stats.counters.answered_in_time);
    assert_eq!(count(cout::COMPUTE_HGRM), ctrl.stats.counters.torques_published);
    assert_eq!(count(cout::RECEIVE_TO_PUBLISH_HGRM), ctrl.stats.counters.torques_published);
    assert_eq!(count(cout::TRANSPORT_HGRM), ctrl.stats.counters.states_received);
}

#[test]
fn lockstep_equals_offline_and_real_time_equals_lockstep_until_the_first_miss() {
    let ticks = (DURATION_S * 1000.0) as u64;
    let dir = tempfile::tempdir().unwrap();
    let offline = offline_sampled();
    assert_eq!(offline.len() as u64, ticks + 1);

    // Lockstep: every answer waited for.
    let lock_dir = dir.path().join("lockstep");
    balbot_run(&lock_dir, &instance("lock"), &["--lockstep"]);
    let lockstep = trajectory::read_csv(&lock_dir.join(pout::TRAJECTORY_CSV)).unwrap();
    let plant = PlantStatsFile::read(&lock_dir.join(pout::STATS_TOML)).unwrap();
    let ctrl = ControllerStatsFile::read(&lock_dir.join(cout::STATS_TOML)).unwrap();
    assert_eq!(lockstep.len(), offline.len());
    let d = max_diff(&lockstep, &offline, offline.len());
    println!("lockstep vs balbot sim (sampled): max difference {d:e} over {} rows", offline.len());
    assert!(d <= 1e-12, "lockstep differs from the offline simulator by {d:e}");
    assert_eq!(plant.stats.counters.states_published, ticks + 1);
    assert_eq!(plant.stats.counters.answered_in_time, ticks + 1);
    assert_eq!(
        (plant.stats.counters.deadline_misses, plant.stats.counters.seq_gaps, ctrl.stats.counters.seq_gaps),
        (0, 0, 0)
    );
    check_histograms(&lock_dir, &plant, &ctrl);

    // Real time at 1 kHz.
    let rt_dir = dir.path().join("realtime");
    balbot_run(&rt_dir, &instance("rt"), &["--rate", "1000"]);
    let realtime = trajectory::read_csv(&rt_dir.join(pout::TRAJECTORY_CSV)).unwrap();
    let plant = PlantStatsFile::read(&rt_dir.join(pout::STATS_TOML)).unwrap();
    let ctrl = ControllerStatsFile::read(&rt_dir.join(cout::STATS_TOML)).unwrap();
    let s = &plant.stats;
    assert_eq!(realtime.len() as u64, s.counters.states_published, "one row per tick run");
    assert_eq!(
        s.counters.states_published + s.counters.skipped_ticks,
        ticks + 1,
        "every tick run or skipped (an overrun)"
    );
    // Row k records the torque answering state k; a miss at tick m changes
    // row m on, a skip (the plant woke a period late) the rows after it.
    let first_skip = realtime.iter().zip(&lockstep).position(|(a, b)| a.t != b.t).unwrap_or(realtime.len());
    let equal_rows = s.counters.first_miss_tick.map_or(realtime.len(), |m| m as usize).min(first_skip);
    let d = max_diff(&realtime, &lockstep, equal_rows);
    println!(
        "real time vs lockstep: max difference {d:e} over the {equal_rows} rows before the first miss or skip \
         ({} misses, {} overruns skipping {} ticks)",
        s.counters.deadline_misses, s.counters.overruns, s.counters.skipped_ticks
    );
    assert!(d <= 1e-12, "real time differs from lockstep before the first miss by {d:e}");
    assert_eq!(ctrl.stats.counters.states_received, s.counters.states_published, "the controller saw every state");
    assert_eq!(ctrl.stats.counters.seq_gaps, 0, "no state lost");
    assert_eq!(ctrl.stats.counters.skipped_ticks, s.counters.skipped_ticks, "the controller names the skips as skips");
    assert_eq!(s.counters.seq_gaps, 0, "every state answered, in time or late");
    assert_eq!(s.counters.answered_in_time + s.counters.deadline_misses, s.counters.states_published);
    check_histograms(&rt_dir, &plant, &ctrl);
}

/// `--apply next-tick`: the torque answering state k is applied at tick k + 1.
/// The two processes in lockstep equal `balbot sim` with the same one-period
/// delay, and the delay is really there (the run differs from same-tick).
#[test]
fn next_tick_lockstep_equals_the_delayed_offline_run() {
    let dir = tempfile::tempdir().unwrap();
    balbot_run(dir.path(), &instance("next"), &["--lockstep", "--apply", "next-tick"]);
    let got = trajectory::read_csv(&dir.path().join(pout::TRAJECTORY_CSV)).unwrap();
    let mut spec = Scenario::builtin("paper-fig3").unwrap().unwrap().spec;
    spec.mode = ControlMode::Sampled;
    spec.duration_s = DURATION_S;
    spec.plant.apply = balbot_model::ApplyMode::NextTick;
    let delayed = simulate(&Scenario::from_spec(spec, "paper-fig3", None).unwrap()).unwrap();
    assert_eq!(got.len(), delayed.len());
    let d = max_diff(&got, &delayed, delayed.len());
    let same_tick = offline_sampled();
    let delay_effect = max_diff(&got, &same_tick, same_tick.len());
    println!("next-tick lockstep vs delayed offline run: {d:e}; vs the same-tick run: {delay_effect:e}");
    assert!(d <= 1e-12, "next-tick lockstep differs from the offline run by {d:e}");
    assert!(delay_effect > 1e-9, "the one-period delay must show");
    assert_eq!(got[0].tau1, 0.0, "no command before the first answer");
    let plant = PlantStatsFile::read(&dir.path().join(pout::STATS_TOML)).unwrap();
    assert_eq!(plant.stats.apply, "next-tick");
    assert_eq!(plant.stats.counters.answered_in_time, plant.stats.counters.states_published);
}
