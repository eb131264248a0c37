//! `--duration 0` runs until stopped, in bounded memory: at 10 kHz the plant
//! and the controller hold the same resident memory at 5 s and at 45 s, and
//! SIGINT ends the run with its report and a trajectory holding every tick
//! the plant ran (less only what a full ring dropped, and counted).

mod common;

use common::*;
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

/// Resident memory may move this much between 5 s and 45 s [kB]: allocator
/// and page-table noise; a record per tick kept in memory would be ~50 MB.
const RSS_TOLERANCE_KB: u64 = 2048;

#[test]
fn an_unbounded_run_holds_its_memory_and_stops_on_sigint_with_everything_written() {
    let inst = unique_instance("unbounded");
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("run");
    let run = Command::new(env!("CARGO_BIN_EXE_balbot"))
        .args(["run", "balance-body", "--rate", "10000", "--duration", "0", "--instance", &inst])
        .arg("--out")
        .arg(&out)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let mut tick = Tick::attach(&inst);
    assert!(tick.wait_for(1, Duration::from_secs(60)), "the run never started");
    let started = Instant::now();
    let plant = pid_of("balbot-plant", &inst).unwrap();
    let controller = pid_of("balbot-controller", &inst).unwrap();
    let rss = || (rss_kb(plant).unwrap(), rss_kb(controller).unwrap());
    std::thread::sleep(Duration::from_secs(5).saturating_sub(started.elapsed()));
    let at_5 = rss();
    std::thread::sleep(Duration::from_secs(45).saturating_sub(started.elapsed()));
    let at_45 = rss();
    signal_pid(run.id() as i32, libc::SIGINT);
    let o = finish(run, Duration::from_secs(60));
    assert_completed("balbot run (stopped with SIGINT)", &o);

    println!("RSS plant {} -> {} kB, controller {} -> {} kB (5 s -> 45 s at 10 kHz)", at_5.0, at_45.0, at_5.1, at_45.1);
    assert!(at_45.0.abs_diff(at_5.0) < RSS_TOLERANCE_KB, "plant RSS {} -> {} kB", at_5.0, at_45.0);
    assert!(at_45.1.abs_diff(at_5.1) < RSS_TOLERANCE_KB, "controller RSS {} -> {} kB", at_5.1, at_45.1);

    let report = std::fs::read_to_string(out.join("report.txt")).unwrap();
    assert!(report.contains("tracking summary: balance-body") && report.contains("timing budget"), "{report}");
    let stats = balbot_files::files::PlantStatsFile::read(&out.join("plant-stats.toml")).unwrap().stats;
    assert!(stats.counters.stopped_by_signal);
    let rows = balbot_files::trajectory::read_csv(&out.join("trajectory.csv")).unwrap();
    println!(
        "{} states published, {} rows, {} records dropped, {} skipped ticks",
        stats.counters.states_published,
        rows.len(),
        stats.counters.dropped_records,
        stats.counters.skipped_ticks
    );
    assert!(stats.counters.states_published > 45 * 10_000 / 2, "{stats:?}");
    assert_eq!(
        rows.len() as u64 + stats.counters.dropped_records,
        stats.counters.states_published,
        "every tick written or counted"
    );
}
