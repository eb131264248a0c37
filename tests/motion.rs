//! The outer loops: the built-in motion scenarios meet the bounds
//! (NXTway-GS, and the Cyberpod with bounds scaled by its wheel radius),
//! the estimator against the accelerometer alone, two processes in
//! lockstep equal to `balbot sim` (also with a third process commanding),
//! the deadman after a commander's `kill -9`, bad input refused by name.

mod common;

use balbot_controller::output::{self as cout, ControllerStatsFile};
use balbot_files::files as pout;
use balbot_files::{trajectory, TrajectoryRow};
use balbot_model::motion::wrap_angle;
use balbot_model::Scenario;
use balbot_offline::offline::simulate;
use balbot_plant::estimator::specific_force_m_s2;
use balbot_simulator::summary::motion_scale;
use balbot_simulator::Summary;
use std::path::Path;
use std::process::Command;
use std::time::Duration;

fn builtin(name: &str) -> Scenario {
    Scenario::builtin(name).unwrap().unwrap()
}

fn sim(name: &str) -> (Scenario, Vec<TrajectoryRow>, Summary) {
    let s = builtin(name);
    let rows = simulate(&s).unwrap();
    let summary = Summary::of(&s, &rows);
    println!("{summary}");
    (s, rows, summary)
}

fn assert_limits_held(s: &Summary) {
    assert!(!s.fell, "{}: fell at {:?}", s.scenario, s.time_to_fall_s);
    assert!(s.feasible(), "{}: a drive limit or the friction was exceeded:\n{s}", s.scenario);
    assert_eq!(s.within_torque_limit, Some(true));
    assert_eq!(s.within_speed_limit, Some(true));
    assert_eq!(s.within_friction, Some(true));
}

/// Distance of the robot from where it started.
fn drift_m(rows: &[TrajectoryRow]) -> f64 {
    let (first, last) = (rows[0], rows[rows.len() - 1]);
    (last.x - first.x).hypot(last.y - first.y)
}

fn check_hold(prefix: &str) {
    let (s, _, summary) = sim(&format!("{prefix}hold-position-real"));
    let k = motion_scale(&s);
    assert_limits_held(&summary);
    assert!(summary.duration_s >= 600.0);
    let err = summary.max_position_error_m.unwrap();
    assert!(err < 0.05 * k, "{}: max_position_error_m {err}", s.name());
    let excursion = summary.max_push_excursion_m.unwrap();
    assert!(excursion > 0.0, "the push moved the robot");
    let back = summary.push_recovery_s.unwrap();
    assert!(back < 5.0, "back within {} m only {back} s after the push", 0.05 * k);
    println!("{}: max position error {err:.4} m, push excursion {excursion:.4} m, back in {back:.2} s", s.name());
}

fn check_velocity_steps(prefix: &str) {
    let (s, _, summary) = sim(&format!("{prefix}velocity-steps"));
    assert_limits_held(&summary);
    let e = summary.max_speed_error_m_s.unwrap();
    assert!(e < 0.02 * motion_scale(&s), "{}: speed error {e} m/s after settling", s.name());
    assert_eq!(summary.capped_commands, Some(0));
}

fn check_turn(prefix: &str) {
    let (s, rows, summary) = sim(&format!("{prefix}turn-in-place"));
    assert_limits_held(&summary);
    let heading = wrap_angle(rows[rows.len() - 1].theta - std::f64::consts::FRAC_PI_2).abs();
    assert!(heading < 0.01745, "{}: heading off by {heading} rad", s.name());
    assert!(summary.final_heading_error_rad.unwrap() < 0.01745);
    let d = drift_m(&rows);
    assert!(d < 0.02 * motion_scale(&s), "{}: drifted {d} m while turning", s.name());
}

fn check_figure(prefix: &str) {
    check_figure_named(&format!("{prefix}figure-eight"));
}

fn check_figure_named(name: &str) {
    let (s, rows, summary) = sim(name);
    assert_limits_held(&summary);
    let e = summary.max_position_error_m.unwrap();
    assert!(e < 0.05 * motion_scale(&s), "{}: max_position_error_m {e}", s.name());
    // It drove the figure: both lobes, back at the start.
    let (min_y, max_y) = rows.iter().fold((0.0f64, 0.0f64), |(a, b), r| (a.min(r.y), b.max(r.y)));
    assert!(min_y < -0.5 * motion_scale(&s) && max_y > 0.5 * motion_scale(&s), "lobes {min_y}..{max_y}");
    assert!(drift_m(&rows) < 0.05 * motion_scale(&s));
}

#[test]
fn nxtway_holds_its_place_for_ten_minutes_and_shrugs_off_a_push() {
    check_hold("");
}

#[test]
fn nxtway_drives_turns_and_follows_a_figure_eight() {
    check_velocity_steps("");
    check_turn("");
    check_figure("");
}

/// The Cyberpod's wheels are 4.9 times the NXTway-GS's: position and
/// speed bounds scale by that (heading bounds do not).
#[test]
fn cyberpod_twins_meet_the_bounds_scaled_to_its_size() {
    assert!((motion_scale(&builtin("cyberpod-hold-position-real")) - 4.875).abs() < 1e-9);
    check_hold("cyberpod-");
    check_velocity_steps("cyberpod-");
    check_turn("cyberpod-");
    check_figure("cyberpod-");
}

fn accelerometer_tilt_rad_of(fx: f64, fz: f64) -> f64 {
    balbot_plant::estimator::accelerometer_tilt_rad(&balbot_plant::estimator::ImuReading {
        gyro_rad_s: 0.0,
        accel_x_m_s2: fx,
        accel_z_m_s2: fz,
    })
}

fn percentile(mut v: Vec<f64>, p: f64) -> f64 {
    v.sort_by(f64::total_cmp);
    v[((v.len() - 1) as f64 * p) as usize]
}

/// The estimator's α against the truth on hold-position-real, beside the
/// tilt an accelerometer alone reports (atan2(−f_x, f_z), off by ≈ ẍ/g
/// while the body accelerates — the push, the recoveries).
#[test]
fn the_estimator_tracks_the_tilt_the_accelerometer_alone_misses() {
    let s = builtin("hold-position-real");
    let rows = simulate(&s).unwrap();
    let g = s.robot.g_m_s2;
    let est: Vec<f64> = rows.iter().map(|r| (r.alpha_est - r.alpha).abs()).collect();
    // The accelerometer alone, raw and low-passed (τ = 50 ms, as an
    // accelerometer-only inclinometer would smooth it), from the truth's
    // axle acceleration.
    const LOW_PASS_S: f64 = 0.05;
    let (mut raw, mut smooth) = (Vec::new(), Vec::new());
    let mut filtered: Option<(f64, f64)> = None;
    for w in rows.windows(2) {
        let dt = w[1].t - w[0].t;
        let a = (w[1].v - w[0].v) / dt;
        let (fx, fz) = specific_force_m_s2(w[0].alpha, a, g);
        let (mx, mz) =
            filtered.map_or((fx, fz), |(x, z)| (x + (fx - x) * dt / LOW_PASS_S, z + (fz - z) * dt / LOW_PASS_S));
        filtered = Some((mx, mz));
        raw.push((accelerometer_tilt_rad_of(fx, fz) - w[0].alpha).abs());
        smooth.push((accelerometer_tilt_rad_of(mx, mz) - w[0].alpha).abs());
    }
    let p99_est = percentile(est.clone(), 0.99);
    let (p99_raw, p99_smooth) = (percentile(raw, 0.99), percentile(smooth, 0.99));
    println!(
        "α error p99: estimator {p99_est:.5} rad (max {:.4}); accelerometer alone {p99_raw:.4} rad raw, \
         {p99_smooth:.4} rad low-passed at {LOW_PASS_S} s",
        percentile(est, 1.0)
    );
    assert!(p99_est < 2e-3, "estimator p99 {p99_est}");
    assert!(p99_smooth > 2.0 * p99_est, "the accelerometer alone would do as well: {p99_smooth}");
}

fn balbot(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_balbot")).args(args).output().expect("balbot runs")
}

fn assert_ok(what: &str, o: &std::process::Output) {
    assert!(
        o.status.success(),
        "{what} failed:\nstdout:\n{}\nstderr:\n{}",
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    );
}

/// Largest difference in x, y, θ, α and τ between two runs.
fn max_diff(a: &[TrajectoryRow], b: &[TrajectoryRow]) -> f64 {
    assert_eq!(a.len(), b.len(), "row counts");
    let cols = |r: &TrajectoryRow| [r.x, r.y, r.theta, r.alpha, r.tau1, r.tau2];
    a.iter().zip(b).flat_map(|(x, y)| cols(x).into_iter().zip(cols(y)).map(|(u, v)| (u - v).abs())).fold(0.0, |m, d| {
        if d.is_nan() {
            f64::INFINITY
        } else {
            m.max(d)
        }
    })
}

/// `balbot run NAME --lockstep` equals `balbot sim NAME`: rows and both
/// sides' counters, whichever law the scenario's controller runs.
fn two_processes_in_lockstep_equal_balbot_sim(name: &str) {
    let dir = tempfile::tempdir().unwrap();
    let inst = common::unique_instance(name);
    let out = dir.path().join("run");
    let o = balbot(&["run", name, "--lockstep", "--instance", &inst, "--out", out.to_str().unwrap()]);
    assert_ok(&format!("balbot run {name} --lockstep"), &o);
    let two = trajectory::read_csv(&out.join(pout::TRAJECTORY_CSV)).unwrap();
    let one = balbot_offline::offline::simulate_run(&builtin(name)).unwrap();
    let d = max_diff(&two, &one.rows);
    println!("{name}, lockstep vs balbot sim: max difference {d:e} over {} rows", one.rows.len());
    assert_eq!(d, 0.0, "lockstep differs from balbot sim: the same cores must give the same rows");
    // The same rules counted the same events on both sides.
    let plant = pout::PlantStatsFile::read(&out.join(pout::STATS_TOML)).unwrap().stats.counters;
    let ctrl: ControllerStatsFile = common::read_toml(&out.join(cout::STATS_TOML));
    assert_eq!(plant, one.plant, "plant counters");
    assert_eq!(ctrl.stats.counters, one.controller.unwrap(), "controller counters");
}

#[test]
fn figure_eight_in_two_processes_lockstep_equals_balbot_sim() {
    two_processes_in_lockstep_equal_balbot_sim("figure-eight");
}

/// The LQR baseline is a controller like the paper's law: the same
/// process, wire and tick core, the same outer loops' goals.
#[test]
fn the_lqr_baseline_in_two_processes_lockstep_equals_balbot_sim() {
    two_processes_in_lockstep_equal_balbot_sim("figure-eight-lqr");
    check_figure_named("figure-eight-lqr");
}

use common::HOLD_FOR_DRIVE;

const SCRIPT: &str = "commands = [\n  { at_s = 1.0, v_m_s = 0.2, omega_rad_s = 0.3 },\n  { at_s = 3.0, v_m_s = 0.0, omega_rad_s = 0.0 },\n]\n";

fn write(dir: &Path, name: &str, text: &str) -> String {
    let p = dir.join(name);
    std::fs::write(&p, text).unwrap();
    p.to_str().unwrap().to_string()
}

/// `balbot drive --script --plant-time` in a third process, started
/// before the run: its entries wait in the command service's history and
/// start on the ticks of their plant times, exactly as the same list in
/// the scenario's `[motion] commands` does offline.
#[test]
fn a_script_from_a_third_process_equals_the_same_commands_offline() {
    let dir = tempfile::tempdir().unwrap();
    let scenario = write(dir.path(), "target.toml", HOLD_FOR_DRIVE);
    let script = write(dir.path(), "script.toml", SCRIPT);
    let with_commands = write(dir.path(), "offline.toml", &format!("{HOLD_FOR_DRIVE}{SCRIPT}"));
    let inst = common::unique_instance("script");
    let drive = common::spawn("balbot", &["drive", "--script", &script, "--plant-time", "--instance", &inst]);
    // The run starts once the script's entries wait in the command
    // service's history (a subscriber of our own sees them).
    let names = balbot_wire::services::ServiceNames::new(&inst).unwrap();
    let node = balbot_wire::services::create_node("test-commands", &names).unwrap();
    let (_service, commands) = balbot_wire::ports::command_subscriber(&node, &names).unwrap();
    let mut seen = 0;
    let ready = common::wait_until(Duration::from_secs(30), || {
        while let Ok(Some(_)) = commands.receive() {
            seen += 1;
        }
        seen >= 2
    });
    assert!(ready, "the script's two entries are published");
    let out = dir.path().join("run");
    let o = balbot(&["run", &scenario, "--lockstep", "--instance", &inst, "--out", out.to_str().unwrap()]);
    assert_ok("balbot run (lockstep, commanded)", &o);
    let drove = common::finish(drive, Duration::from_secs(20));
    assert_ok("balbot drive --script", &drove);
    let two = trajectory::read_csv(&out.join(pout::TRAJECTORY_CSV)).unwrap();
    let one = simulate(&Scenario::load(&with_commands).unwrap()).unwrap();
    let d = max_diff(&two, &one);
    let moved = drift_m(&two);
    println!("commanded lockstep vs offline: max difference {d:e}; the robot moved {moved:.3} m");
    assert!(moved > 0.2, "the commands moved the robot: {moved} m");
    assert!(d <= 1e-9, "commanded lockstep differs from offline by {d:e}");
    let ctrl: ControllerStatsFile = common::read_toml(&out.join(cout::STATS_TOML));
    assert_eq!((ctrl.stats.counters.commands_taken, ctrl.stats.counters.commands_rejected), (2, 0));
    let said = common::stderr(&drove);
    assert!(said.contains("2 command(s) sent") && said.contains("0 rejected, 0 goal(s) capped"), "{said}");
}

/// The controller's verdicts, as `balbot drive` reports them: with
/// `[motion.limits]` wider than the robot (5 m/s), a 3 m/s goal is taken but
/// capped to what its drives allow; an 8 m/s one is beyond the limits and
/// rejected. Each is told when it happens and counted in the summary — not
/// only "sent".
#[test]
fn balbot_drive_reports_the_controllers_verdict_on_each_command() {
    let dir = tempfile::tempdir().unwrap();
    let scenario = write(dir.path(), "target.toml", &HOLD_FOR_DRIVE.replace("speed_m_s = 0.4", "speed_m_s = 5.0"));
    let script = write(
        dir.path(),
        "fast.toml",
        "commands = [\n  { at_s = 1.0, v_m_s = 3.0, omega_rad_s = 0.0 },\n  { at_s = 2.0, v_m_s = 8.0, omega_rad_s = 0.0 },\n  { at_s = 3.0, hold = true },\n]\n",
    );
    let inst = common::unique_instance("verdict");
    let out = dir.path().join("run");
    let run =
        common::spawn("balbot", &["run", &scenario, "--lockstep", "--instance", &inst, "--out", out.to_str().unwrap()]);
    let drove = common::finish(
        common::spawn("balbot", &["drive", "--script", &script, "--instance", &inst]),
        Duration::from_secs(60),
    );
    assert_ok("balbot drive --script (too fast)", &drove);
    common::assert_completed("balbot run", &common::finish(run, Duration::from_secs(60)));
    let said = common::stderr(&drove);
    println!("{said}");
    assert!(said.contains("the controller capped 1 goal(s) to the robot's envelope"), "{said}");
    assert!(said.contains("the controller rejected 1 command(s)"), "{said}");
    assert!(said.contains("3 command(s) sent") && said.contains("1 rejected, 1 goal(s) capped"), "{said}");
}

/// A live commander killed with `kill -9` while the robot drives: the
/// deadman stops it within the timeout plus the braking ramp, and it holds
/// within 5 cm of where it stopped.
#[test]
fn the_deadman_stops_and_holds_a_robot_whose_commander_died() {
    let dir = tempfile::tempdir().unwrap();
    let scenario = write(dir.path(), "target.toml", &HOLD_FOR_DRIVE.replace("duration_s = 6.0", "duration_s = 9.0"));
    let script = write(dir.path(), "script.toml", "commands = [ { at_s = 0.5, v_m_s = 0.2 } ]\n");
    let inst = common::unique_instance("deadman");
    let out = dir.path().join("run");
    // --rt: the robot's loop real-time on its own cores (a warning where not
    // permitted), so that the rest of a busy test machine does not drop it.
    let run = common::spawn("balbot", &["run", &scenario, "--rt", "--instance", &inst, "--out", out.to_str().unwrap()]);
    let mut tick = common::Tick::attach(&inst);
    assert!(common::wait_until(Duration::from_secs(20), || tick.poll().is_some()), "the robot runs");
    let mut drive = common::spawn("balbot", &["drive", "--script", &script, "--live", "--instance", &inst]);
    assert!(common::wait_until(Duration::from_secs(20), || tick.poll().is_some_and(|s| s.plant_time_s() > 3.0)));
    common::kill9(&mut drive);
    let killed_s = tick.poll().unwrap().plant_time_s();
    assert_ok("balbot run", &common::finish(run, Duration::from_secs(60)));
    let rows = trajectory::read_csv(&out.join(pout::TRAJECTORY_CSV)).unwrap();
    let at = |t: f64| rows.iter().find(|r| r.t >= t).unwrap();
    // It drove at the commanded speed before the kill (on a busy machine a
    // late keep-alive may already have tripped the deadman once: that is
    // the deadman working, and the next keep-alive drives on).
    let drove = rows.iter().filter(|r| r.t < killed_s).filter_map(|r| r.v_ref).fold(0.0, f64::max);
    assert!(drove > 0.19, "the commander drove the robot: v_ref up to {drove} m/s");
    // Timeout 0.5 s, then braking from 0.2 m/s within the envelope's
    // acceleration and jerk (0.4 + 0.25 s at 0.5 m/s², 2 m/s³) and the lean
    // filter's settling (a triple pole at 10 rad/s, ~0.6 s to 2 %).
    let stopped_by = killed_s + 0.5 + 1.5;
    let stop = at(stopped_by);
    let (x_stop, y_stop) = (stop.x_ref.unwrap(), stop.y_ref.unwrap());
    assert!(stop.v_ref.unwrap().abs() < 5e-3, "the reference has stopped by {stopped_by:.2} s: {:?}", stop.v_ref);
    let worst =
        rows.iter().filter(|r| r.t >= stopped_by).map(|r| (r.x - x_stop).hypot(r.y - y_stop)).fold(0.0, f64::max);
    println!("commander killed at plant time {killed_s:.2} s; stopped by {stopped_by:.2} s; held within {worst:.4} m");
    assert!(worst < 0.05, "held within {worst} m of where it stopped");
    let ctrl: ControllerStatsFile = common::read_toml(&out.join(cout::STATS_TOML));
    assert!(ctrl.stats.counters.deadman_stops >= 1, "the deadman stopped it");
}

#[test]
fn a_second_commander_is_refused() {
    let dir = tempfile::tempdir().unwrap();
    let script = write(dir.path(), "script.toml", SCRIPT);
    let inst = common::unique_instance("second");
    let mut first = common::spawn("balbot", &["drive", "--script", &script, "--plant-time", "--instance", &inst]);
    std::thread::sleep(Duration::from_millis(500));
    let o = balbot(&["drive", "--script", &script, "--plant-time", "--instance", &inst]);
    common::kill9(&mut first);
    assert_eq!(o.status.code(), Some(2));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("another commander") && err.contains(&inst), "{err}");
}

fn refused(args: &[&str], names: &[&str]) {
    let o = balbot(args);
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{args:?}: {err}");
    for n in names {
        assert!(err.contains(n), "{args:?}: the error should name `{n}`: {err}");
    }
}

#[test]
fn bad_motion_tables_and_scripts_are_refused_by_file_and_key() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let cases = [
        ("unknown.toml", HOLD_FOR_DRIVE.replace("[motion]\n", "[motion]\nspeed = 1.0\n"), "speed"),
        ("nan.toml", HOLD_FOR_DRIVE.replace("position = 0.8", "position = nan"), "motion.gains.position"),
        ("fast.toml", format!("{HOLD_FOR_DRIVE}commands = [ {{ at_s = 1.0, v_m_s = 3.0 }} ]\n"), "commands[0].v_m_s"),
        (
            "order.toml",
            format!("{HOLD_FOR_DRIVE}commands = [ {{ at_s = 2.0, v_m_s = 0.1 }}, {{ at_s = 1.0, hold = true }} ]\n"),
            "commands[1].at_s",
        ),
    ];
    for (file, text, key) in &cases {
        let path = write(d, file, text);
        refused(&["sim", &path, "--out", d.join("out").to_str().unwrap()], &[file, key]);
    }
    let target = write(d, "target.toml", HOLD_FOR_DRIVE);
    let scripts = [
        ("s-unknown.toml", "commands = [ { at_s = 1.0, speed = 0.1 } ]\n", "speed"),
        ("s-inf.toml", "commands = [ { at_s = 1.0, v_m_s = inf } ]\n", "commands[0].v_m_s"),
        ("s-fast.toml", "commands = [ { at_s = 1.0, v_m_s = 0.9 } ]\n", "commands[0].v_m_s"),
        (
            "s-order.toml",
            "commands = [ { at_s = 2.0, v_m_s = 0.1 }, { at_s = 1.0, v_m_s = 0.0 } ]\n",
            "commands[1].at_s",
        ),
    ];
    for (file, text, key) in scripts {
        let path = write(d, file, text);
        refused(&["drive", "--script", &path, "--scenario", &target, "--instance", "never-started"], &[file, key]);
    }
}

/// A foreign commander holds the commander slot and drives the robot at
/// 0.2 m/s, keeping its goal alive: `balbot stop` stops it anyway, shaped,
/// and it holds within 5 cm of where it stopped while the foreign
/// commander goes on sending (its commands are no longer obeyed).
#[test]
fn balbot_stop_stops_and_holds_a_robot_a_foreign_commander_drives() {
    let dir = tempfile::tempdir().unwrap();
    let scenario = write(dir.path(), "target.toml", &HOLD_FOR_DRIVE.replace("duration_s = 6.0", "duration_s = 9.0"));
    let inst = common::unique_instance("opstop");
    let out = dir.path().join("run");
    let run = common::spawn("balbot", &["run", &scenario, "--rt", "--instance", &inst, "--out", out.to_str().unwrap()]);
    let mut tick = common::Tick::attach(&inst);
    assert!(common::wait_until(Duration::from_secs(20), || tick.poll().is_some()), "the robot runs");
    let names = balbot_wire::services::ServiceNames::new(&inst).unwrap();
    let commander = balbot_wire::ports::CommanderPorts::open("foreign-commander", &names).unwrap();
    let drive = balbot_model::Goal::Velocity { v_m_s: 0.2, omega_rad_s: 0.0 };
    let mut seq = 0;
    let send = |seq: &mut u64| {
        *seq += 1;
        commander.command.send_copy(balbot_observe::drive::link::command(&drive, *seq, 0)).unwrap();
    };
    let mut stop_at = None;
    let started = std::time::Instant::now();
    while started.elapsed() < Duration::from_secs(60) {
        send(&mut seq);
        let Some(s) = tick.poll() else { continue };
        let t = s.plant_time_s();
        if stop_at.is_none() && t > 3.0 {
            let o = balbot(&["stop", "--instance", &inst]);
            assert_ok("balbot stop", &o);
            println!("{}", String::from_utf8_lossy(&o.stdout).trim());
            stop_at = Some(t);
        }
        if s.has(balbot_wire::state_flags::FINAL) || t > 8.5 {
            break;
        }
        std::thread::sleep(Duration::from_millis(50));
    }
    drop(commander);
    common::assert_completed("balbot run", &common::finish(run, Duration::from_secs(60)));
    let stop_s = stop_at.expect("the stop was sent");
    let rows = trajectory::read_csv(&out.join(pout::TRAJECTORY_CSV)).unwrap();
    let drove = rows.iter().filter(|r| r.t < stop_s).filter_map(|r| r.v_ref).fold(0.0, f64::max);
    assert!(drove > 0.19, "the foreign commander drove the robot: v_ref up to {drove} m/s");
    // Braking from 0.2 m/s within the envelope and the lean filter's settling, as for the deadman.
    let stopped_by = stop_s + 1.5;
    let stop = rows.iter().find(|r| r.t >= stopped_by).unwrap();
    let (x_stop, y_stop) = (stop.x_ref.unwrap(), stop.y_ref.unwrap());
    assert!(stop.v_ref.unwrap().abs() < 5e-3, "the reference has stopped by {stopped_by:.2} s: {:?}", stop.v_ref);
    let worst =
        rows.iter().filter(|r| r.t >= stopped_by).map(|r| (r.x - x_stop).hypot(r.y - y_stop)).fold(0.0, f64::max);
    let ctrl: ControllerStatsFile = common::read_toml(&out.join(cout::STATS_TOML));
    println!(
        "stopped at plant time {stop_s:.2} s with the foreign commander sending ({} of its commands dropped); held within {worst:.4} m",
        ctrl.stats.revoked_commands
    );
    assert!(worst < 0.05, "held within {worst} m of where it stopped");
    assert_eq!(ctrl.stats.counters.operator_stops, 1);
    assert!(ctrl.stats.revoked_commands > 10, "the foreign commander kept sending and was not obeyed");
}
