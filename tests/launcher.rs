//! `balbot run` as a careless operator meets it: killed with SIGKILL, hung
//! up on, its output cut off, started over a leftover of an earlier run.
//! Its children never outlive it, no output failure stops supervision, and
//! a leftover is named with its pid.

mod common;

use std::io::{BufRead, BufReader};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

fn balbot_run(inst: &str, out: &std::path::Path, duration: &str) -> Command {
    let mut cmd = Command::new(common::binary("balbot"));
    cmd.args(["run", "balance-body", "--duration", duration, "--instance", inst, "--out", out.to_str().unwrap()]);
    cmd
}

fn alive(inst: &str) -> Vec<(&'static str, i32)> {
    ["balbot-plant", "balbot-controller"]
        .into_iter()
        .filter_map(|b| common::pid_of(b, inst).map(|pid| (b, pid)))
        .collect()
}

/// SIGKILL of the launcher of an endless run: the kernel stops both
/// children (their clean stop), and the next run on the instance starts.
#[test]
fn children_die_with_a_killed_launcher_and_the_next_run_starts_cleanly() {
    let inst = common::unique_instance("orphan");
    let dir = tempfile::tempdir().unwrap();
    let mut run =
        balbot_run(&inst, &dir.path().join("a"), "0").stdout(Stdio::null()).stderr(Stdio::null()).spawn().unwrap();
    assert!(common::Tick::attach(&inst).wait_for(500, Duration::from_secs(30)), "the run never reached tick 500");
    assert_eq!(alive(&inst).len(), 2, "both children run");
    let killed = Instant::now();
    run.kill().unwrap();
    run.wait().unwrap();
    assert!(common::wait_until(Duration::from_secs(10), || alive(&inst).is_empty()), "orphans: {:?}", alive(&inst));
    println!("launcher SIGKILLed: its children gone {:.0} ms later", killed.elapsed().as_secs_f64() * 1e3);
    // The verdict is that it starts and runs to its end (no slot held, no
    // leftover refused); how the robot fared at default scheduling on a busy
    // machine is the benchmark's.
    let o = balbot_run(&inst, &dir.path().join("b"), "1").output().unwrap();
    assert!(balbot_harness::exit::run_completed(&o.status), "the next run: {}", String::from_utf8_lossy(&o.stderr));
    assert!(dir.path().join("b").join("report.txt").exists(), "the next run wrote its report");
}

/// `balbot run | head -1`, and a launcher whose stderr nobody reads: it
/// supervises to the end and writes its report.
#[test]
fn a_cut_off_stdout_or_stderr_does_not_stop_the_launcher() {
    let inst = common::unique_instance("epipe");
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("run");
    let mut run = balbot_run(&inst, &out, "2").stdout(Stdio::piped()).stderr(Stdio::piped()).spawn().unwrap();
    // Read one line of stderr (`head -1`), then close both ends.
    let mut first = String::new();
    BufReader::new(run.stderr.take().unwrap()).read_line(&mut first).unwrap();
    drop(run.stdout.take());
    let status = run.wait().unwrap();
    println!("first line: {}", first.trim());
    assert!(status.success(), "the launcher ended with {status:?}");
    assert!(out.join("report.txt").exists(), "the report was written");
    assert!(alive(&inst).is_empty());
}

/// SIGHUP (a closed terminal) stops a run as SIGTERM does: cleanly, with its report.
#[test]
fn sighup_stops_a_run_cleanly() {
    let inst = common::unique_instance("hup");
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("run");
    let run = balbot_run(&inst, &out, "0").stdout(Stdio::piped()).stderr(Stdio::piped()).spawn().unwrap();
    assert!(common::Tick::attach(&inst).wait_for(300, Duration::from_secs(30)));
    balbot_harness::child::signal_pid(run.id() as i32, libc::SIGHUP);
    let o = common::finish(run, Duration::from_secs(30));
    assert!(o.status.success(), "{}", common::stderr(&o));
    assert!(out.join("report.txt").exists());
    assert!(alive(&inst).is_empty());
}

/// A plant left over from an earlier run holds the instance: `balbot run`
/// names it and its pid, and starts nothing.
#[test]
fn a_leftover_process_on_the_instance_is_named_with_its_pid() {
    let inst = common::unique_instance("leftover");
    let dir = tempfile::tempdir().unwrap();
    let leftover = common::spawn(
        "balbot-plant",
        &[
            "balance-body",
            "--instance",
            &inst,
            "--startup-timeout",
            "30",
            "--out",
            dir.path().join("p").to_str().unwrap(),
        ],
    );
    let pid = leftover.id() as i32;
    assert!(common::wait_until(Duration::from_secs(10), || common::pid_of("balbot-plant", &inst).is_some()));
    let o = balbot_run(&inst, &dir.path().join("run"), "1").output().unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    common::sigterm(&leftover);
    let _ = common::finish(leftover, Duration::from_secs(10));
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(err.contains(&format!("balbot-plant (pid {pid})")), "{err}");
}

/// The terminal UI without a terminal says so and exits 2.
#[test]
fn the_monitor_without_a_terminal_says_so() {
    let o = Command::new(common::binary("balbot"))
        .args(["monitor", "--instance", "no-such-robot"])
        .stdin(Stdio::null())
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(err.contains("not a terminal") && err.contains("--once"), "{err}");
}
