//! `balbot check-plant` against real plant-replacing processes: the
//! simulator plant, the adapter template, the Rust and the Python loopback
//! all pass; plants that break one point each fail with that point named;
//! a plant that exits at once is reported within seconds with its message.

mod common;

use common::{binary, unique_instance};
use std::path::PathBuf;
use std::process::Command;
use std::time::{Duration, Instant};

struct Outcome {
    code: Option<i32>,
    out: String,
    err: String,
    took: Duration,
}

fn check_with(tag: &str, checker_args: &[&str], plant: Vec<String>) -> Outcome {
    let dir = tempfile::tempdir().unwrap();
    let log = dir.path().join("plant.log");
    let t0 = Instant::now();
    let o = Command::new(env!("CARGO_BIN_EXE_balbot"))
        .args(["check-plant", "--instance", &unique_instance(tag), "--log", log.to_str().unwrap()])
        .args(checker_args)
        .arg("--")
        .args(plant)
        .output()
        .unwrap();
    let out = Outcome::of(&o, t0.elapsed());
    println!("{}", out.out);
    out
}

impl Outcome {
    fn of(o: &std::process::Output, took: Duration) -> Self {
        Self {
            code: o.status.code(),
            out: String::from_utf8_lossy(&o.stdout).into_owned(),
            err: String::from_utf8_lossy(&o.stderr).into_owned(),
            took,
        }
    }
}

/// A balbot binary as a plant command, with the scenario and a long duration.
fn plant(name: &str, extra: &[&str]) -> Vec<String> {
    let mut v =
        vec![binary(name).to_str().unwrap().to_string(), "balance-body".into(), "--duration".into(), "60".into()];
    v.extend(extra.iter().map(|s| s.to_string()));
    v
}

/// An example beside the binaries (cargo test builds them).
fn example(name: &str) -> PathBuf {
    binary("balbot-plant").parent().unwrap().join("examples").join(name)
}

fn faulty(fault: &str) -> Vec<String> {
    let exe = example("faulty_plant");
    vec![exe.to_str().unwrap().into(), fault.into(), "balance-body".into(), "--duration".into(), "60".into()]
}

fn assert_passes(what: &str, o: &Outcome) {
    assert_eq!(o.code, Some(0), "{what}:\n{}\n{}", o.out, o.err);
    assert!(o.out.contains(" passed, 0 failed") && !o.out.contains("FAIL"), "{what}:\n{}", o.out);
}

fn assert_fails_on(what: &str, o: &Outcome, point: &str, figure: &str) {
    assert_eq!(o.code, Some(1), "{what} must not conform (exit 1, a point missed):\n{}\n{}", o.out, o.err);
    let line = o.out.lines().find(|l| l.starts_with("FAIL") && l.contains(point));
    assert!(line.is_some(), "{what}: no FAIL on `{point}`:\n{}", o.out);
    assert!(o.out.contains(figure), "{what}: the report lacks `{figure}`:\n{}", o.out);
    assert!(o.err.contains("does not conform"), "{}", o.err);
}

#[test]
fn the_simulator_plant_conforms() {
    assert_passes("balbot-plant", &check_with("sim", &[], plant("balbot-plant", &[])));
}

#[test]
fn the_adapter_template_conforms() {
    let template = example("adapter_template").to_str().unwrap().to_string();
    let command = [template.as_str(), "balance-body", "--duration", "60"].map(String::from).to_vec();
    assert_passes("the template", &check_with("template", &[], command));
}

#[test]
fn the_rust_loopback_conforms() {
    assert_passes("the Rust loopback", &check_with("loopback", &[], plant("balbot-loopback", &[])));
}

#[test]
fn the_python_loopback_conforms() {
    let script = concat!(env!("CARGO_MANIFEST_DIR"), "/python/examples/loopback_plant.py");
    let o = check_with("python", &[], vec!["python3".into(), script.into()]);
    assert!(
        !o.out.contains("No module named 'iceoryx2'"),
        "the Python kit needs iceoryx2 for Python: python3 -m pip install -r python/requirements.txt\n{}",
        o.out
    );
    assert_passes("the Python loopback", &o);
}

/// `balbot-plant` without a scenario exits with a usage error at once: the
/// checker says so within seconds, with the plant's own message.
#[test]
fn a_plant_that_exits_at_once_is_reported_with_its_message() {
    let o = check_with("usage", &[], vec![binary("balbot-plant").to_str().unwrap().into()]);
    assert!(o.took < Duration::from_secs(5), "took {:?}", o.took);
    assert_fails_on("a plant without a scenario", &o, "starts publishing state", "exit 2");
    assert!(o.out.contains("Usage") || o.out.contains("usage"), "{}", o.out);
}

#[test]
fn a_plant_that_ignores_torques_fails() {
    let o = check_with("ignore", &[], faulty("ignore-torques"));
    assert_fails_on("ignore-torques", &o, "applies the torques it is sent", "delivered 0.000000 N m for");
}

#[test]
fn a_plant_that_never_says_saturated_fails() {
    let o = check_with("silent", &[], faulty("silent-clamp"));
    assert_fails_on("silent-clamp", &o, "clamps every command beyond its peak torque", "SATURATED false");
}

/// Two in three clamped commands unflagged: each one is judged, not just one.
#[test]
fn a_plant_that_says_saturated_only_sometimes_fails() {
    let o = check_with("sometimes", &[], faulty("saturated-sometimes"));
    assert_fails_on("saturated-sometimes", &o, "clamps every command beyond its peak torque", "SATURATED false");
}

#[test]
fn a_plant_that_publishes_non_finite_states_fails() {
    let o = check_with("nan", &[], faulty("nan-state"));
    assert_fails_on("nan-state", &o, "flags as specified while served", "non-finite states");
}

#[test]
fn a_plant_that_does_not_refuse_a_second_instance_fails() {
    let o = check_with("stays", &[], faulty("stays-when-refused"));
    assert_fails_on("stays-when-refused", &o, "refuses a second copy", "still running after 5 s");
}

/// The plant says FALLEN beyond 0.02 rad; the checker was told the robot's
/// fall limit is π/2.
#[test]
fn a_plant_with_the_wrong_fall_threshold_fails() {
    let o = check_with("fallen", &[], plant("balbot-plant", &["--fall-limit", "0.02"]));
    assert_fails_on("--fall-limit 0.02", &o, "flags as specified", "FALLEN set at |alpha|");
}

/// A plant that never enters safe mode (a watchdog of a million periods).
#[test]
fn a_plant_that_never_enters_safe_mode_fails() {
    let o = check_with("broken", &[], plant("balbot-plant", &["--watchdog-periods", "1000000"]));
    assert_fails_on("no watchdog", &o, "enters safe mode when the controller goes away", "no SAFE_MODE within 500 ms");
}

/// balbot's ODrive adapter, against its hardware-in-the-loop simulator
/// (`--hil odrive`: CANSimple over slcan on a pty, IIO IMU), keeps the
/// contract like any plant: rate, flags, torques applied and clamped with
/// SATURATED, safe mode and recovery, a second copy refused, a clean stop.
#[test]
fn the_odrive_adapter_on_its_simulator_conforms() {
    let dir = tempfile::tempdir().unwrap();
    let log = dir.path().join("plant.log");
    let o = Command::new(env!("CARGO_BIN_EXE_balbot"))
        .args(["check-plant", "--hil", "odrive", "--scenario", "hold-position-real"])
        .args(["--instance", &unique_instance("odrive"), "--log", log.to_str().unwrap()])
        .output()
        .unwrap();
    let out = Outcome::of(&o, Duration::ZERO);
    println!("{}", out.out);
    assert_passes("balbot-odrive on balbot-odrive-sim", &out);
}

/// Two checks at once, neither naming an instance: each gets its own
/// (`check-<pid>`), so they do not collide.
#[test]
fn concurrent_checks_do_not_collide_on_a_default_instance() {
    let dir = tempfile::tempdir().unwrap();
    let start = |n: usize| {
        let log = dir.path().join(format!("plant-{n}.log"));
        Command::new(env!("CARGO_BIN_EXE_balbot"))
            .args(["check-plant", "--log", log.to_str().unwrap(), "--"])
            .args(plant("balbot-loopback", &[]))
            .stdout(std::process::Stdio::piped())
            .stderr(std::process::Stdio::piped())
            .spawn()
            .unwrap()
    };
    let (a, b) = (start(0), start(1));
    for (n, child) in [a, b].into_iter().enumerate() {
        let out = Outcome::of(&child.wait_with_output().unwrap(), Duration::ZERO);
        assert_passes(&format!("check {n} of two at once"), &out);
    }
}

/// What cannot be checked is no verdict on the plant: exit 2, the reason named.
#[test]
fn options_it_cannot_check_with_exit_2_and_say_why() {
    let o = check_with("short", &["--duration", "0.1"], vec!["true".into()]);
    assert_eq!(o.code, Some(2), "{}", o.err);
    assert!(o.err.contains("--duration must be at least 0.5 s, got 0.1"), "{}", o.err);
}
