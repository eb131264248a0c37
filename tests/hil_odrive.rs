//! Hardware in the loop: `balbot run --hil odrive` runs the real adapter
//! (`balbot-odrive`: CANSimple over slcan on a serial device, the IMU
//! through IIO) against `balbot-odrive-sim` (the robot behind two
//! simulated ODrives on a CAN bus with its timing). The robot, tilted
//! 0.05 rad at the start and pushed with 1 N for 0.1 s at 3 s, must stand
//! and hold its place within 5 cm by the end, at 1 kHz and at 500 Hz — as
//! it does on the simulator's own backend. The verdict is the simulated
//! robot's true trajectory, not the adapter's estimate.

mod common;

use std::process::Command;

/// One run at a time: each is four processes (the simulator polls its
/// pty), and on two cores two runs side by side stall each other toward
/// the drives' 50 ms timeouts.
static ONE_AT_A_TIME: std::sync::Mutex<()> = std::sync::Mutex::new(());

fn one_at_a_time() -> std::sync::MutexGuard<'static, ()> {
    ONE_AT_A_TIME.lock().unwrap_or_else(|e| e.into_inner())
}

fn scenario(dir: &std::path::Path) -> std::path::PathBuf {
    let base = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/model/scenarios/hold-position-real.toml"))
        .unwrap();
    let text = base
        .lines()
        .map(|l| {
            if l.starts_with("push = ") {
                "push = { at_s = 3.0, duration_s = 0.1, force_n = 1.0 }\ninitial = { alpha_rad = 0.05 }"
            } else {
                l
            }
        })
        .collect::<Vec<_>>()
        .join("\n");
    assert!(text.contains("initial = { alpha_rad = 0.05 }"), "the scenario has its push line");
    let path = dir.join("hold-tilted.toml");
    std::fs::write(&path, text).unwrap();
    path
}

/// `balbot run SCENARIO --hil odrive EXTRA…` on an instance of its own, into `out`.
fn hil_run(scenario: &str, extra: &[&str], tag: &str, out: &std::path::Path) -> std::process::Output {
    let inst = common::unique_instance(tag);
    Command::new(common::binary("balbot"))
        .args(["run", scenario, "--hil", "odrive"])
        .args(extra)
        .args(["--instance", &inst])
        .arg("--out")
        .arg(out)
        .output()
        .unwrap()
}

/// The run's length (s).
const RUN_S: f64 = 6.0;

#[test]
fn a_tilted_pushed_robot_on_two_simulated_odrives_stands_and_holds_its_place() {
    let _serial = one_at_a_time();
    let dir = tempfile::tempdir().unwrap();
    let file = scenario(dir.path());
    for rate in ["1000", "500"] {
        let out = dir.path().join(format!("run-{rate}"));
        // --rt: the loops and the simulated drives SCHED_FIFO, as on a robot,
        // so a busy machine's other work cannot starve them (its outages
        // would drop the robot: that verdict is the benchmark's, not this).
        let o = hil_run(
            file.to_str().unwrap(),
            &["--rate", rate, "--duration", &RUN_S.to_string(), "--rt"],
            &format!("hil{rate}"),
            &out,
        );
        let said = common::stderr(&o);
        println!("--- {rate} Hz ---\n{}\n{said}", String::from_utf8_lossy(&o.stdout));
        common::assert_success(&format!("balbot run --hil odrive at {rate} Hz"), &o);
        assert!(said.contains("balbot-odrive-sim: the robot:"), "the simulator reported the robot: {said}");
        let rows = balbot_files::trajectory::read_csv(&out.join("trajectory.csv")).unwrap();
        assert!(rows.len() > 5000, "the simulated robot's trajectory: {} rows", rows.len());
        // The simulator's physics runs on until the launcher stops it, the
        // drives idle once the run is over: on a busy machine the robot has
        // time to tip in that tail. The verdict is on the controlled run.
        let controlled: Vec<_> = rows.iter().filter(|r| r.t <= RUN_S).collect();
        let last = controlled.last().unwrap();
        let drift_m = last.x.hypot(last.y);
        let max_alpha = controlled.iter().map(|r| r.alpha.abs()).fold(0.0, f64::max);
        println!(
            "{rate} Hz: final drift {drift_m:.4} m, max |alpha| {max_alpha:.4} rad, final alpha {:.4}",
            last.alpha
        );
        assert!(max_alpha < 0.3, "{rate} Hz: it stood (max |alpha| {max_alpha} rad)");
        assert!(drift_m < 0.05, "{rate} Hz: it holds within 5 cm: {drift_m} m");
        let pushed = rows.iter().filter(|r| r.t > 3.0 && r.t < 4.0).map(|r| r.x.abs()).fold(0.0, f64::max);
        assert!(pushed > 0.001, "{rate} Hz: the push moved it ({pushed} m)");
    }
}

/// The adapter killed with SIGKILL mid-run: nothing on the host can stop
/// the wheels now; the drives' own watchdog (50 ms in the simulator) does.
/// The restarted adapter finds the axes in error and refuses to arm them,
/// so the run ends as a configuration error, naming the drive.
#[test]
fn a_killed_adapter_is_stopped_by_the_drives_own_watchdog_and_not_rearmed() {
    let _serial = one_at_a_time();
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("run");
    let inst = common::unique_instance("hilkill");
    let run = common::spawn(
        "balbot",
        &[
            "run",
            "hold-position-real",
            "--hil",
            "odrive",
            "--duration",
            "0",
            "--instance",
            &inst,
            "--out",
            out.to_str().unwrap(),
        ],
    );
    assert!(
        common::Tick::attach(&inst).wait_for(1000, std::time::Duration::from_secs(60)),
        "the HIL run never reached tick 1000"
    );
    let pid = common::pid_of("balbot-odrive", &inst).expect("the adapter runs");
    // SAFETY: signalling the adapter of this test's run, alive (it serves tick 1000).
    unsafe { libc::kill(pid, libc::SIGKILL) };
    let o = common::finish(run, std::time::Duration::from_secs(60));
    let said = common::stderr(&o);
    let sim = std::fs::read_to_string(out.join("hil/sim.log")).unwrap();
    println!("{said}\n--- sim ---\n{sim}");
    let trip = sim.lines().find(|l| l.contains("watchdog expired")).expect("the drives' watchdog tripped");
    let silent_ms: f64 = trip.split("silent for ").nth(1).and_then(|s| s.split(' ').next()).unwrap().parse().unwrap();
    println!("the watchdog tripped after {silent_ms} ms of silence (its timeout: 50 ms)");
    assert!(silent_ms >= 50.0, "not before its timeout: {trip}");
    assert!(said.contains("arms no drive in error"), "the restarted adapter refused to arm: {said}");
    assert_eq!(o.status.code(), Some(2), "the run ends as a configuration error");
    // After the trip the wheels get no torque: the simulated robot's rows.
    let rows = balbot_files::trajectory::read_csv(&out.join("trajectory.csv")).unwrap();
    let tail: Vec<_> = rows.iter().rev().take(50).collect();
    assert!(tail.iter().all(|r| r.tau1 == 0.0 && r.tau2 == 0.0), "torque after the trip");
}

/// Faults injected in the simulated hardware 1.5 s after arming: each is
/// reported by the adapter with its cause, and from 0.1 s after it on the
/// wheels get no torque (the adapter commands zero, or the drive is down).
#[test]
fn injected_drive_faults_are_named_and_stop_the_wheels() {
    let _serial = one_at_a_time();
    let cases = [
        ("axis-error@1.5", "ODrive node 0 reports axis error 0x200"),
        ("cut@1.5", "no encoder estimates from ODrive node 1"),
        ("close-link@1.5", "the device is gone"),
    ];
    for (fault, expected) in cases {
        let dir = tempfile::tempdir().unwrap();
        let out = dir.path().join("run");
        let o = hil_run("hold-position-real", &["--hil-fault", fault, "--duration", "3"], "hilfault", &out);
        let said = common::stderr(&o);
        println!("--- {fault} ---\n{said}");
        assert!(balbot_harness::exit::run_completed(&o.status), "{fault}: the run went to its end: {said}");
        assert!(said.contains("drives in fault") && said.contains(expected), "{fault}: must say `{expected}`: {said}");
        let rows = balbot_files::trajectory::read_csv(&out.join("trajectory.csv")).unwrap();
        let after: Vec<_> = rows.iter().filter(|r| r.t > 1.6).collect();
        assert!(after.len() > 500, "{fault}: {} rows after the fault", after.len());
        assert!(after.iter().all(|r| r.tau1 == 0.0 && r.tau2 == 0.0), "{fault}: a wheel got torque after the fault");
    }
}

/// A bus saturated beyond a tick (2 kHz on 500 kbit/s: each tick's frames
/// need more than its period on the wire): the dongle refuses frames, and
/// the adapter faults the drives, saying why and what to change.
#[test]
fn a_saturated_bus_is_a_fault_that_names_its_remedy() {
    let _serial = one_at_a_time();
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("run");
    let o =
        hil_run("hold-position-real", &["--rate", "2000", "--bitrate", "500000", "--duration", "2"], "hilsat", &out);
    let said = common::stderr(&o);
    println!("{said}");
    assert!(balbot_harness::exit::run_completed(&o.status), "the run went to its end: {said}");
    assert!(said.contains("the CAN bus is saturated") && said.contains("request_iq = false"), "{said}");
    let sim = std::fs::read_to_string(out.join("hil/sim.log")).unwrap();
    assert!(!sim.contains(" 0 refused"), "the dongle refused frames: {sim}");
}

/// The drive script of the long runs: 0.2 m/s from plant time 20 s to 23 s, then stop.
const DRIVE_SCRIPT: &str =
    "commands = [\n  { at_s = 20.0, v_m_s = 0.2, omega_rad_s = 0.0 },\n  { at_s = 23.0, v_m_s = 0.0, omega_rad_s = 0.0 },\n]\n";

/// `balbot run hold-position-real --hil odrive --duration 60` at `rate`
/// (the robot's own noisy, biased IMU through IIO, its encoders through
/// CANSimple), with `balbot drive --script --plant-time` in a third
/// process: it holds its place within 5 cm for 20 s, the commands move it
/// forward, and once they stop it holds again within 5 cm of where it
/// stopped. The verdict is the simulated robot's true trajectory.
fn holds_a_minute_and_obeys_balbot_drive(rate: &str) {
    let _serial = one_at_a_time();
    let dir = tempfile::tempdir().unwrap();
    let script = dir.path().join("drive.toml");
    std::fs::write(&script, DRIVE_SCRIPT).unwrap();
    let inst = common::unique_instance(&format!("hil60-{rate}"));
    let drive =
        common::spawn("balbot", &["drive", "--script", script.to_str().unwrap(), "--plant-time", "--instance", &inst]);
    // The run starts once the script's entries wait in the command service's history.
    let names = balbot_wire::services::ServiceNames::new(&inst).unwrap();
    let node = balbot_wire::services::create_node("test-commands", &names).unwrap();
    let (_service, commands) = balbot_wire::ports::command_subscriber(&node, &names).unwrap();
    let mut seen = 0;
    let ready = common::wait_until(std::time::Duration::from_secs(30), || {
        while let Ok(Some(_)) = commands.receive() {
            seen += 1;
        }
        seen >= 2
    });
    assert!(ready, "the script's two entries are published");
    let out = dir.path().join("run");
    let o = Command::new(common::binary("balbot"))
        .args(["run", "hold-position-real", "--hil", "odrive", "--rate", rate, "--duration", "60", "--instance", &inst])
        .arg("--out")
        .arg(&out)
        .output()
        .unwrap();
    let said = common::stderr(&o);
    println!("--- {rate} Hz, 60 s ---\n{}\n{said}", String::from_utf8_lossy(&o.stdout));
    common::assert_success(&format!("balbot run --hil odrive --duration 60 at {rate} Hz"), &o);
    let drove = common::finish(drive, std::time::Duration::from_secs(30));
    common::assert_success("balbot drive --script", &drove);
    let rows = balbot_files::trajectory::read_csv(&out.join("trajectory.csv")).unwrap();
    assert!(rows.last().is_some_and(|r| r.t > 59.0), "a minute of the simulated robot");
    let offset = |from: (f64, f64), lo: f64, hi: f64| {
        rows.iter().filter(|r| r.t >= lo && r.t < hi).map(|r| (r.x - from.0).hypot(r.y - from.1)).fold(0.0, f64::max)
    };
    let at = |t: f64| rows.iter().find(|r| r.t >= t).map(|r| (r.x, r.y)).unwrap();
    let held = offset((0.0, 0.0), 0.0, 20.0);
    let moved = at(35.0).0 - at(20.0).0;
    let stopped = at(35.0);
    let held_after = offset(stopped, 35.0, 60.0);
    let max_alpha = rows.iter().map(|r| r.alpha.abs()).fold(0.0, f64::max);
    println!(
        "{rate} Hz: held within {:.1} cm for 20 s; driven {moved:.3} m forward; then held within {:.1} cm; max |alpha| {max_alpha:.4} rad",
        held * 100.0,
        held_after * 100.0
    );
    assert!(held < 0.05, "{rate} Hz: it holds its place within 5 cm: {held} m");
    assert!(moved > 0.4, "{rate} Hz: 0.2 m/s for 3 s moved it forward: {moved} m");
    assert!(held_after < 0.05, "{rate} Hz: stopped, it holds within 5 cm: {held_after} m");
    let said = common::stderr(&drove);
    assert!(said.contains("2 command(s) sent") && said.contains("0 rejected"), "{said}");
}

#[test]
fn a_minute_at_1_khz_holds_and_obeys_balbot_drive() {
    holds_a_minute_and_obeys_balbot_drive("1000");
}

#[test]
fn a_minute_at_500_hz_holds_and_obeys_balbot_drive() {
    holds_a_minute_and_obeys_balbot_drive("500");
}
