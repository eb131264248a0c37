//! `balbot run` as a supervisor: a child killed with SIGKILL mid-run is
//! restarted, the run reaches its end with exit 0, and the report tells what
//! happened with tick numbers; a spent respawn budget is a clear failure;
//! bad options are refused before any shared memory exists. Every wait is on
//! a condition (a tick reached, a process gone), never a fixed sleep.

mod common;

use balbot_wire::services::ServiceNames;
use common::*;
use iceoryx2::prelude::*;
use std::path::Path;
use std::process::{Command, Output, Stdio};
use std::time::Duration;

fn balbot_run(inst: &str, out: &Path, extra: &[&str]) -> std::process::Child {
    Command::new(env!("CARGO_BIN_EXE_balbot"))
        .args(["run", "paper-fig3", "--duration", "8", "--instance", inst])
        .arg("--out")
        .arg(out)
        .args(extra)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap()
}

/// Start an 8 s run, SIGKILL `victim` once tick 3000 is published, wait for the end.
fn kill_at_tick_3000(
    tag: &str,
    victim: &str,
    extra: &[&str],
) -> (Output, String, std::path::PathBuf, tempfile::TempDir) {
    let inst = unique_instance(tag);
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("run");
    let run = balbot_run(&inst, &out, extra);
    let mut tick = Tick::attach(&inst);
    assert!(tick.wait_for(3000, Duration::from_secs(60)), "the run never reached tick 3000");
    let pid = pid_of(victim, &inst).unwrap_or_else(|| panic!("no {victim} for {inst}"));
    signal_pid(pid, libc::SIGKILL);
    let o = finish(run, Duration::from_secs(120));
    let report = std::fs::read_to_string(out.join("report.txt")).unwrap_or_default();
    (o, report, out, dir)
}

#[test]
fn a_killed_controller_is_restarted_and_the_run_completes() {
    let (o, report, out, _dir) = kill_at_tick_3000("sup-ctl", "balbot-controller", &[]);
    println!("{report}");
    // Restarted and to its end: whether the robot stood through the outage
    // at default scheduling on a busy machine is the fail-operational
    // work's and the benchmark's (exit 4, fell, is a completed run).
    let said = String::from_utf8_lossy(&o.stderr);
    assert!(balbot_harness::exit::run_completed(&o.status), "balbot run: {:?}\n{said}", o.status);
    for needle in [
        "balbot-controller (session 0) died at tick",
        "signal 9 (SIGKILL)",
        "restarted balbot-controller as session 1",
        "controller session 1 answers from tick",
        "safe mode (no valid torque since tick",
        "safe mode ended (valid torques again from tick",
    ] {
        assert!(report.contains(needle), "the report lacks {needle:?}");
    }
    let rows = balbot_files::trajectory::read_csv(&out.join("trajectory.csv")).unwrap();
    assert_covers_the_run(&out, rows.len());
}

/// The 8 s run's 8001 ticks are in trajectory.csv, or accounted for: skipped
/// by an overrun (a busy host), dropped by a full ring, or lost with a
/// killed plant's last unflushed rows — at most a few tens of ms of them.
fn assert_covers_the_run(out: &Path, rows: usize) {
    let events = balbot_files::files::read_events(&out.join("plant-events.csv")).unwrap();
    let skipped: u64 = events.iter().filter(|e| e.event == "overrun").filter_map(|e| e.count).sum();
    let dropped = balbot_files::files::PlantStatsFile::read(&out.join("plant-stats.toml"))
        .map_or(0, |s| s.stats.counters.dropped_records);
    println!("trajectory.csv: {rows} rows, {skipped} ticks skipped by overruns, {dropped} rows dropped");
    assert!(rows as u64 + skipped + dropped >= 7900, "{rows} rows + {skipped} skipped + {dropped} dropped");
    assert!(rows >= 4000, "{rows} rows");
}

#[test]
fn a_killed_plant_is_restarted_and_the_merged_trajectory_covers_the_run() {
    let (o, report, out, _dir) = kill_at_tick_3000("sup-plant", "balbot-plant", &[]);
    println!("{report}");
    assert_success("balbot run", &o);
    for needle in [
        "balbot-plant (session 0) died at tick",
        "restarted balbot-plant as session 1",
        "balbot-plant session 0 left no counters",
    ] {
        assert!(report.contains(needle), "the report lacks {needle:?}");
    }
    let rows = balbot_files::trajectory::read_csv(&out.join("trajectory.csv")).unwrap();
    let sessions: Vec<u32> = rows.iter().map(|r| r.session).collect();
    let first_of_second = sessions.iter().position(|s| *s == 1).expect("rows of the restarted plant");
    println!("session 1 from row {first_of_second}");
    assert_covers_the_run(&out, rows.len());
    assert!(sessions[first_of_second..].iter().all(|s| *s == 1), "sessions in order");
    // Session 1's time continues on the run's clock.
    assert!(rows[first_of_second].t > rows[first_of_second - 1].t, "t runs on across the restart");
}

#[test]
fn a_spent_respawn_budget_fails_clearly_and_still_reports() {
    let (o, report, out, _dir) = kill_at_tick_3000("sup-budget", "balbot-controller", &["--respawn", "0"]);
    let err = stderr(&o);
    println!("{err}");
    assert_eq!(o.status.code(), Some(1), "{err}");
    assert!(err.contains("balbot-controller died (signal 9 (SIGKILL)) and the respawn budget (0 restart(s)"), "{err}");
    assert!(report.contains("the run FAILED"), "{report}");
    assert!(out.join("trajectory.csv").exists());
}

#[test]
fn bad_run_options_are_refused_before_any_shared_memory() {
    let inst = unique_instance("sup-bad");
    let dir = tempfile::tempdir().unwrap();
    let cases: [(&[&str], &str); 5] = [
        (&["--duration", "-1"], "--duration"),
        (&["--duration", "nan"], "--duration"),
        (&["--duration", "inf"], "--duration"),
        (&["--respawn", "101"], "--respawn"),
        (&["--apply", "sideways"], "--apply"),
    ];
    for (args, needle) in cases {
        let o = Command::new(env!("CARGO_BIN_EXE_balbot"))
            .args(["run", "balance-body", "--instance", &inst, "--out"])
            .arg(dir.path())
            .args(args)
            .output()
            .unwrap();
        assert_eq!(o.status.code(), Some(2), "{args:?}: {}", stderr(&o));
        assert!(stderr(&o).contains(needle), "{args:?}: {}", stderr(&o));
    }
    let names = ServiceNames::new(&inst).unwrap();
    for service in [&names.state, &names.torque] {
        let name = ServiceName::new(service).unwrap();
        let exists = ipc::Service::does_exist(
            &name,
            balbot_wire::iceoryx::config().unwrap(),
            MessagingPattern::PublishSubscribe,
        )
        .unwrap();
        assert!(!exists, "{service} was created despite the bad option");
    }
}
