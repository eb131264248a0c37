//! A robot beyond its machine: `balbot bridge` on loopback, and the remote
//! tools (`monitor`, `drive`, `stop`, a Python Zenoh client) in other
//! processes. Verdicts come from the robot's own states (a local probe, or
//! the trajectory it writes), in plant time, so a busy machine changes
//! nothing but how long the test takes.

mod common;

use balbot_controller::output::{self as cout, ControllerStatsFile};
use balbot_files::files as pout;
use balbot_files::{trajectory, TrajectoryRow};
use balbot_wire::ports::ReaderPorts;
use balbot_wire::services::ServiceNames;
use common::HOLD_FOR_DRIVE;
use std::path::Path;
use std::process::{Child, Output};
use std::sync::Mutex;
use std::time::Duration;

/// One robot at a time: each runs a real-time loop on a 2-core machine.
static ONE_ROBOT: Mutex<()> = Mutex::new(());

const BRIDGE_CONFIG: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/deploy/zenoh/bridge.json5");
const OPERATOR: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/deploy/zenoh/operator.json5");
const VIEWER: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/deploy/zenoh/viewer.json5");

fn one_robot() -> std::sync::MutexGuard<'static, ()> {
    ONE_ROBOT.lock().unwrap_or_else(|e| e.into_inner())
}

/// The processes a test started, killed if it panics (a failed test must
/// not leave a robot running into the next one).
#[derive(Default)]
struct Reaper(Vec<i32>);

impl Reaper {
    fn watch(&mut self, child: &Child) {
        self.0.push(child.id() as i32);
    }
}

impl Drop for Reaper {
    fn drop(&mut self) {
        if std::thread::panicking() {
            for &pid in &self.0 {
                common::signal_pid(pid, libc::SIGKILL);
            }
        }
    }
}

/// A loopback port nothing listens on now.
fn free_port() -> u16 {
    std::net::TcpListener::bind("127.0.0.1:0").unwrap().local_addr().unwrap().port()
}

/// A bridge with commanding on, listening on `tcp/127.0.0.1:<port>`; back
/// once it accepts connections.
fn bridge(instance: &str, extra: &[&str]) -> (Child, String) {
    let port = free_port();
    let endpoint = format!("tcp/127.0.0.1:{port}");
    let mut args = vec!["bridge", "--instance", instance, "--listen", &endpoint, "--zenoh-config", BRIDGE_CONFIG];
    args.push("--allow-commands");
    args.extend_from_slice(extra);
    let child = common::spawn("balbot", &args);
    let listening =
        common::wait_until(Duration::from_secs(30), || std::net::TcpStream::connect(("127.0.0.1", port)).is_ok());
    assert!(listening, "the bridge listens on {endpoint}");
    (child, endpoint)
}

fn write(dir: &Path, name: &str, text: &str) -> String {
    let p = dir.join(name);
    std::fs::write(&p, text).unwrap();
    p.to_str().unwrap().to_string()
}

fn ok(what: &str, o: &Output) {
    common::assert_success(what, o);
}

fn refused(what: &str, o: &Output, says: &str) {
    let err = common::stderr(o);
    assert_eq!(o.status.code(), Some(2), "{what}: exit 2 expected:\n{err}");
    assert!(err.contains(says), "{what} says `{says}`:\n{err}");
}

/// Wait until the robot's plant time passes `t_s`; its state then.
fn at_plant_time(tick: &mut common::Tick, t_s: f64) -> balbot_wire::StateSample {
    let mut last = None;
    let reached = common::wait_until(Duration::from_secs(120), || {
        last = tick.poll().or(last);
        last.is_some_and(|s| s.plant_time_s() >= t_s)
    });
    assert!(reached, "plant time {t_s} s reached (last {:?})", last.map(|s| s.plant_time_s()));
    last.unwrap()
}

/// The reference has stopped by `stopped_by` and the robot holds within
/// 5 cm of where it stopped, until plant time `until_s`.
fn assert_stopped_and_held(rows: &[TrajectoryRow], stopped_by: f64, until_s: f64) -> f64 {
    let stop = rows.iter().find(|r| r.t >= stopped_by).expect("the run went on past the stop");
    let (x_stop, y_stop) = (stop.x_ref.unwrap(), stop.y_ref.unwrap());
    assert!(stop.v_ref.unwrap().abs() < 5e-3, "the reference has stopped by {stopped_by:.2} s: {:?}", stop.v_ref);
    let worst = rows
        .iter()
        .filter(|r| r.t >= stopped_by && r.t < until_s)
        .map(|r| (r.x - x_stop).hypot(r.y - y_stop))
        .fold(0.0, f64::max);
    assert!(worst < 0.05, "held within {worst} m of where it stopped");
    worst
}

/// hold-position-real runs until stopped; a bridge beside it; `balbot
/// monitor --zenoh --once` prints α; `balbot drive --zenoh --script`
/// drives it at 0.2 m/s for 3 s: it moves ≥ 0.2 m, then stops and stays.
#[test]
fn a_robot_is_watched_and_driven_through_its_bridge() {
    let _one = one_robot();
    let dir = tempfile::tempdir().unwrap();
    let inst = common::unique_instance("zdrive");
    let out = dir.path().join("run");
    let mut reaper = Reaper::default();
    let run = common::spawn(
        "balbot",
        &["run", "hold-position-real", "--duration", "0", "--rt", "--instance", &inst, "--out", out.to_str().unwrap()],
    );
    reaper.watch(&run);
    let mut tick = common::Tick::attach(&inst);
    at_plant_time(&mut tick, 0.5);
    let (bridge, endpoint) = bridge(&inst, &[]);
    reaper.watch(&bridge);

    let watched = common::run(
        "balbot",
        &["monitor", "--zenoh", &endpoint, "--zenoh-config", VIEWER, "--instance", &inst, "--once"],
    );
    ok("balbot monitor --zenoh --once", &watched);
    let text = String::from_utf8_lossy(&watched.stdout).into_owned();
    let alpha: f64 = text
        .lines()
        .find_map(|l| l.strip_prefix("alpha"))
        .and_then(|l| l.split_whitespace().next())
        .and_then(|v| v.parse().ok())
        .unwrap_or_else(|| panic!("the snapshot shows α:\n{text}"));
    let here = tick.poll().unwrap().alpha_rad();
    println!("remote monitor: α = {alpha} rad (here, later: {here} rad)");
    assert!(alpha.abs() < 0.05 && (alpha - here).abs() < 0.05, "a balancing robot's α: {alpha} vs {here}");

    let script = write(
        dir.path(),
        "script.toml",
        "commands = [\n  { at_s = 0.5, v_m_s = 0.2 },\n  { at_s = 3.5, hold = true },\n]\n",
    );
    let mcap = dir.path().join("remote.mcap");
    let record = common::spawn(
        "balbot",
        &["record", "--zenoh", &endpoint, "--zenoh-config", VIEWER, "--instance", &inst, mcap.to_str().unwrap()],
    );
    reaper.watch(&record);
    let x0 = tick.poll().unwrap().q[0];
    let drove = common::finish(
        common::spawn(
            "balbot",
            &["drive", "--zenoh", &endpoint, "--zenoh-config", OPERATOR, "--instance", &inst, "--script", &script],
        ),
        Duration::from_secs(120),
    );
    ok("balbot drive --zenoh --script", &drove);
    let said = common::stderr(&drove);
    assert!(said.contains("2 command(s) sent") && said.contains("0 rejected"), "{said}");
    let end_s = tick.poll().unwrap().plant_time_s();
    let settled = at_plant_time(&mut tick, end_s + 2.0);
    let later = at_plant_time(&mut tick, end_s + 4.0);
    let moved = settled.q[0] - x0;
    let crept = (later.q[0] - settled.q[0]).hypot(later.q[1] - settled.q[1]);
    println!("driven over Zenoh: moved {moved:.3} m, then {crept:.4} m in the next 2 s of plant time");
    assert!(moved >= 0.2, "the robot moved {moved} m");
    assert!(crept < 0.02, "and stopped (holding): {crept} m after");

    // The recorder on "another machine" has the drive: the bridge's 50 Hz
    // states and every goal the robot was sent.
    common::sigterm(&record);
    ok("balbot record --zenoh", &common::finish(record, Duration::from_secs(30)));
    let rec = balbot_observe::record::reader::read(&mcap, false).unwrap();
    let span_s = rec.states.last().unwrap().plant_time_s() - rec.states[0].plant_time_s();
    println!("recorded over Zenoh: {} states over {span_s:.1} s, {} goals", rec.states.len(), rec.commands);
    assert!(rec.commands >= 2, "the drive's goals were recorded: {}", rec.commands);
    assert!(rec.metadata.get("source").is_some_and(|s| s.contains(&endpoint)), "{:?}", rec.metadata);
    let rate_hz = (rec.states.len() - 1) as f64 / span_s;
    // 50 Hz, less what a busy machine's Zenoh dropped (it never waits).
    assert!((25.0..=60.0).contains(&rate_hz), "the bridge's telemetry rate: {rate_hz} Hz");

    common::sigterm(&bridge);
    let bridged = common::finish(bridge, Duration::from_secs(30));
    ok("balbot bridge", &bridged);
    let summary = common::stderr(&bridged);
    // A keep-alive held up on a busy machine may be dropped as stale; none
    // may be invalid, out of range, from another commander or revoked.
    for none in ["invalid 0,", "out of range 0,", "another commander 0,", "revoked by a stop 0)"] {
        assert!(summary.contains(none), "{none} expected: {summary}");
    }
    common::sigterm(&run);
    common::assert_completed("balbot run", &common::finish(run, Duration::from_secs(60)));
}

/// A remote commander drives; the bridge is killed (`kill -9`): the
/// controller's deadman stops the robot within its timeout plus the
/// braking ramp, and it holds within 5 cm.
#[test]
fn the_deadman_stops_the_robot_when_its_bridge_dies() {
    let _one = one_robot();
    let dir = tempfile::tempdir().unwrap();
    let scenario = write(dir.path(), "target.toml", &HOLD_FOR_DRIVE.replace("duration_s = 6.0", "duration_s = 9.0"));
    let script = write(dir.path(), "script.toml", "commands = [ { at_s = 0.5, v_m_s = 0.2 } ]\n");
    let inst = common::unique_instance("zdeadman");
    let out = dir.path().join("run");
    let mut reaper = Reaper::default();
    let (mut bridge, endpoint) = bridge(&inst, &[]);
    reaper.watch(&bridge);
    let run = common::spawn("balbot", &["run", &scenario, "--rt", "--instance", &inst, "--out", out.to_str().unwrap()]);
    reaper.watch(&run);
    let mut tick = common::Tick::attach(&inst);
    at_plant_time(&mut tick, 0.2);
    let mut drive = common::spawn(
        "balbot",
        &["drive", "--zenoh", &endpoint, "--zenoh-config", OPERATOR, "--instance", &inst, "--script", &script],
    );
    reaper.watch(&drive);
    at_plant_time(&mut tick, 3.0);
    common::kill9(&mut bridge);
    // The plant time of the kill: read after it (a late test thread must
    // not move the kill past the time the verdict counts from).
    let killed_s = tick.poll().unwrap().plant_time_s();
    ok("balbot run", &common::finish(run, Duration::from_secs(120)));
    common::kill9(&mut drive);
    let rows = trajectory::read_csv(&out.join(pout::TRAJECTORY_CSV)).unwrap();
    let drove = rows.iter().filter(|r| r.t < killed_s).filter_map(|r| r.v_ref).fold(0.0, f64::max);
    assert!(drove > 0.19, "the remote commander drove the robot: v_ref up to {drove} m/s");
    // Timeout 0.5 s, then braking from 0.2 m/s (as the local deadman test).
    let stopped_by = killed_s + 0.5 + 1.5;
    let worst = assert_stopped_and_held(&rows, stopped_by, f64::INFINITY);
    println!("bridge killed at plant time {killed_s:.2} s; stopped by {stopped_by:.2} s; held within {worst:.4} m");
    let ctrl: ControllerStatsFile = common::read_toml(&out.join(cout::STATS_TOML));
    assert!(ctrl.stats.counters.deadman_stops >= 1, "the deadman stopped it");
}

/// Commands reach the command service only from an operator: a viewer's
/// never do (its `drive` says why and exits 2), a client without
/// credentials is not let in at all; the operator's do.
#[test]
fn only_an_authenticated_operator_commands() {
    let _one = one_robot();
    let dir = tempfile::tempdir().unwrap();
    let inst = common::unique_instance("zacl");
    let out = dir.path().join("run");
    let mut reaper = Reaper::default();
    let run = common::spawn(
        "balbot",
        &["run", "hold-position-real", "--duration", "0", "--instance", &inst, "--out", out.to_str().unwrap()],
    );
    reaper.watch(&run);
    let mut tick = common::Tick::attach(&inst);
    at_plant_time(&mut tick, 0.5);
    let (bridge, endpoint) = bridge(&inst, &[]);
    reaper.watch(&bridge);
    let ports = ReaderPorts::open("acl-check", &ServiceNames::new(&inst).unwrap()).unwrap();
    let commands_seen = || {
        let mut n = 0;
        while let Ok(Some(_)) = ports.command.receive() {
            n += 1;
        }
        n
    };
    let script =
        write(dir.path(), "script.toml", "commands = [ { at_s = 0.0, v_m_s = 0.1 }, { at_s = 1.0, hold = true } ]\n");
    let drive = |config: Option<&str>| {
        let mut args = vec!["drive", "--zenoh", &endpoint, "--instance", &inst, "--script", &script];
        if let Some(c) = config {
            args.extend_from_slice(&["--zenoh-config", c]);
        }
        common::finish(common::spawn("balbot", &args), Duration::from_secs(60))
    };
    let viewer = drive(Some(VIEWER));
    refused("a viewer's drive", &viewer, "no command of this client reached robot");
    assert_eq!(commands_seen(), 0, "a viewer's commands never reach the command service");
    let stranger = drive(None);
    refused("a drive without credentials", &stranger, "credentials");
    assert_eq!(commands_seen(), 0);
    let operator = drive(Some(OPERATOR));
    ok("an operator's drive", &operator);
    let seen = commands_seen();
    println!("commands on the command service: viewer 0, no credentials 0, operator {seen}");
    assert!(seen >= 2, "the operator's commands reach it: {seen}");
    common::sigterm(&bridge);
    ok("balbot bridge", &common::finish(bridge, Duration::from_secs(30)));
    common::sigterm(&run);
    common::assert_completed("balbot run", &common::finish(run, Duration::from_secs(60)));
}

/// Python's `eclipse-zenoh`, with the kit's structures and nothing else of
/// balbot, reads the state telemetry: every state it prints is one the
/// robot published, to the bit.
#[test]
fn a_python_zenoh_client_reads_the_robots_states() {
    let _one = one_robot();
    let dir = tempfile::tempdir().unwrap();
    let inst = common::unique_instance("zpython");
    let out = dir.path().join("run");
    let monitor = common::Monitor::start(&inst);
    let mut reaper = Reaper::default();
    let run = common::spawn(
        "balbot",
        &["run", "hold-position-real", "--duration", "0", "--instance", &inst, "--out", out.to_str().unwrap()],
    );
    reaper.watch(&run);
    let mut tick = common::Tick::attach(&inst);
    at_plant_time(&mut tick, 0.3);
    let (bridge, endpoint) = bridge(&inst, &[]);
    reaper.watch(&bridge);
    let client = concat!(env!("CARGO_MANIFEST_DIR"), "/python/examples/zenoh_client.py");
    let py = std::process::Command::new("python3")
        .args([client, "--connect", &endpoint, "--config", VIEWER, "--instance", &inst, "--states", "20"])
        .output()
        .expect("python3 runs");
    ok("python3 zenoh_client.py", &py);
    common::sigterm(&bridge);
    ok("balbot bridge", &common::finish(bridge, Duration::from_secs(30)));
    common::sigterm(&run);
    common::assert_completed("balbot run", &common::finish(run, Duration::from_secs(60)));
    let seen = monitor.stop();
    let lines: Vec<serde_json::Value> =
        String::from_utf8_lossy(&py.stdout).lines().map(|l| serde_json::from_str(l).unwrap()).collect();
    assert_eq!(lines.len(), 20);
    let mut seqs = Vec::new();
    for line in &lines {
        let seq = line["seq"].as_u64().unwrap();
        let here = seen.states.iter().find(|s| s.seq == seq).unwrap_or_else(|| panic!("state {seq} was published"));
        let q: Vec<f64> = line["q"].as_array().unwrap().iter().map(|v| v.as_f64().unwrap()).collect();
        assert_eq!(q, here.q, "state {seq}: Python read what the robot published");
        assert_eq!(line["plant_time_ns"].as_u64(), Some(here.plant_time_ns));
        seqs.push(seq);
    }
    // 50 Hz of a 1 kHz loop: every 20th state.
    let gaps: Vec<u64> = seqs.windows(2).map(|w| w[1] - w[0]).collect();
    println!("Python read states {}..{}, gaps {gaps:?}", seqs[0], seqs[seqs.len() - 1]);
    assert!(
        gaps.iter().all(|&g| g >= 1) && gaps.iter().filter(|&&g| g == 20).count() * 2 >= gaps.len(),
        "decimated to the telemetry rate: {gaps:?}"
    );
}

/// `balbot stop --zenoh` (an operator) while a remote commander drives:
/// the robot stops and holds, and that commander is no longer obeyed.
#[test]
fn an_operators_stop_through_the_bridge_stops_a_remotely_driven_robot() {
    let _one = one_robot();
    let dir = tempfile::tempdir().unwrap();
    let scenario = write(dir.path(), "target.toml", &HOLD_FOR_DRIVE.replace("duration_s = 6.0", "duration_s = 9.0"));
    let script = write(dir.path(), "script.toml", "commands = [ { at_s = 0.5, v_m_s = 0.2 } ]\n");
    let inst = common::unique_instance("zstop");
    let out = dir.path().join("run");
    let mut reaper = Reaper::default();
    let (bridge, endpoint) = bridge(&inst, &[]);
    reaper.watch(&bridge);
    let run = common::spawn("balbot", &["run", &scenario, "--rt", "--instance", &inst, "--out", out.to_str().unwrap()]);
    reaper.watch(&run);
    let mut tick = common::Tick::attach(&inst);
    at_plant_time(&mut tick, 0.2);
    let mut drive = common::spawn(
        "balbot",
        &["drive", "--zenoh", &endpoint, "--zenoh-config", OPERATOR, "--instance", &inst, "--script", &script],
    );
    reaper.watch(&drive);
    at_plant_time(&mut tick, 3.0);
    let stopped =
        common::run("balbot", &["stop", "--zenoh", &endpoint, "--zenoh-config", OPERATOR, "--instance", &inst]);
    let stop_s = tick.poll().unwrap().plant_time_s();
    ok("balbot stop --zenoh", &stopped);
    // The stopped commander goes on sending (revoked); then it is gone, and
    // a new commander through the same bridge drives again.
    let again_s = at_plant_time(&mut tick, stop_s + 2.5).plant_time_s();
    common::kill9(&mut drive);
    let x_held = tick.poll().unwrap().q[0];
    let again =
        write(dir.path(), "again.toml", "commands = [ { at_s = 0.0, v_m_s = 0.2 }, { at_s = 1.5, hold = true } ]\n");
    let drove_again = common::finish(
        common::spawn(
            "balbot",
            &["drive", "--zenoh", &endpoint, "--zenoh-config", OPERATOR, "--instance", &inst, "--script", &again],
        ),
        Duration::from_secs(60),
    );
    ok("a new commander after the stop", &drove_again);
    let moved_again = tick.poll().unwrap().q[0] - x_held;
    ok("balbot run", &common::finish(run, Duration::from_secs(120)));
    common::sigterm(&bridge);
    let bridged = common::finish(bridge, Duration::from_secs(30));
    let rows = trajectory::read_csv(&out.join(pout::TRAJECTORY_CSV)).unwrap();
    let worst = assert_stopped_and_held(&rows, stop_s + 1.5, again_s);
    println!("a new commander after the stop moved the robot {moved_again:.3} m");
    assert!(moved_again > 0.1, "a new commander drives after the stop: {moved_again} m");
    let summary = common::stderr(&bridged);
    println!("stopped at plant time {stop_s:.2} s, held within {worst:.4} m; {summary}");
    assert!(summary.contains("1 stop(s)"), "{summary}");
    let revoked: u64 = summary
        .split("revoked by a stop ")
        .nth(1)
        .and_then(|r| r.trim_end_matches(|c: char| !c.is_ascii_digit()).parse().ok())
        .unwrap_or(0);
    assert!(revoked > 0, "the commander's keep-alives after the stop were dropped: {summary}");
}

/// Bad input is named and exits 2: an unreadable Zenoh configuration, a
/// malformed endpoint, a port in use, commanding without authentication.
#[test]
fn a_bridge_refuses_bad_input_by_name() {
    let dir = tempfile::tempdir().unwrap();
    let inst = common::unique_instance("zbad");
    let missing = dir.path().join("missing.json5");
    let garbled = write(dir.path(), "garbled.json5", "{ transport: { auth: [ }");
    let held = std::net::TcpListener::bind("127.0.0.1:0").unwrap();
    let in_use = format!("tcp/127.0.0.1:{}", held.local_addr().unwrap().port());
    let bridge = |args: &[&str]| {
        let mut all = vec!["bridge", "--instance", &inst];
        all.extend_from_slice(args);
        common::run("balbot", &all)
    };
    refused("an unreadable configuration", &bridge(&["--zenoh-config", missing.to_str().unwrap()]), "missing.json5");
    refused("a garbled configuration", &bridge(&["--zenoh-config", &garbled]), "garbled.json5");
    refused(
        "a malformed endpoint",
        &bridge(&["--listen", "tcp/127.0.0.1"]),
        "malformed Zenoh endpoint `tcp/127.0.0.1`: no port",
    );
    refused("a port in use", &bridge(&["--listen", &in_use]), "Address already in use");
    refused("commanding without authentication", &bridge(&["--allow-commands"]), "needs --zenoh-config");
    refused(
        "a remote monitor with nowhere to go",
        &common::run("balbot", &["monitor", "--zenoh", "tcp/127.0.0.1", "--once", "--instance", &inst]),
        "malformed Zenoh endpoint",
    );
}

/// `--ros2`, checked against rmw_zenoh's conventions with independent
/// tools (Python's `eclipse-zenoh`, `rosbags` for CDR and type hashes; no
/// ROS 2 here): the graph's liveliness tokens name the node, its four
/// publishers and its `cmd_vel` subscription; JointState and Odometry
/// decode to the robot's own numbers; a CDR Twist on `cmd_vel`, with
/// rmw_zenoh's attachment, drives the robot.
#[test]
fn a_ros2_client_over_rmw_zenoh_conventions_reads_and_drives_the_robot() {
    let _one = one_robot();
    let dir = tempfile::tempdir().unwrap();
    let inst = common::unique_instance("zros2");
    let out = dir.path().join("run");
    let monitor = common::Monitor::start(&inst);
    let mut reaper = Reaper::default();
    let run = common::spawn(
        "balbot",
        &["run", "hold-position-real", "--duration", "0", "--rt", "--instance", &inst, "--out", out.to_str().unwrap()],
    );
    reaper.watch(&run);
    let mut tick = common::Tick::attach(&inst);
    at_plant_time(&mut tick, 0.3);
    let (bridge, endpoint) = bridge(&inst, &["--ros2"]);
    reaper.watch(&bridge);
    let x0 = tick.poll().unwrap().q[0];
    let client = concat!(env!("CARGO_MANIFEST_DIR"), "/python/examples/ros2_zenoh_client.py");
    let py = std::process::Command::new("python3")
        .args([client, "--connect", &endpoint, "--config", OPERATOR, "--read", "10", "--twist", "0.2", "--for-s", "2"])
        .output()
        .expect("python3 runs");
    ok("python3 ros2_zenoh_client.py", &py);
    let moved_by = tick.poll().unwrap().plant_time_s() + 2.0;
    let moved = at_plant_time(&mut tick, moved_by).q[0] - x0;
    common::sigterm(&bridge);
    ok("balbot bridge --ros2", &common::finish(bridge, Duration::from_secs(30)));
    common::sigterm(&run);
    common::assert_completed("balbot run", &common::finish(run, Duration::from_secs(60)));
    let seen = monitor.stop();
    let lines: Vec<serde_json::Value> =
        String::from_utf8_lossy(&py.stdout).lines().map(|l| serde_json::from_str(l).unwrap()).collect();

    let tokens: Vec<String> =
        lines[0]["tokens"].as_array().unwrap().iter().map(|t| t.as_str().unwrap().to_string()).collect();
    let hash = |t: &str| {
        let out = std::process::Command::new("python3")
            .args(["-c", &format!("from rosbags.typesys import Stores, get_typestore as g; print(g(Stores.ROS2_JAZZY).hash_rihs01('{t}'))")])
            .output()
            .unwrap();
        String::from_utf8_lossy(&out.stdout).trim().to_string()
    };
    assert!(tokens.iter().any(|t| t.ends_with("/0/0/NN/%/%/balbot_bridge")), "the node's token: {tokens:#?}");
    for (kind, topic, t, dds) in [
        ("MP", "joint_states", "sensor_msgs/msg/JointState", "sensor_msgs::msg::dds_::JointState_"),
        ("MP", "imu", "sensor_msgs/msg/Imu", "sensor_msgs::msg::dds_::Imu_"),
        ("MP", "odom", "nav_msgs/msg/Odometry", "nav_msgs::msg::dds_::Odometry_"),
        ("MP", "diagnostics", "diagnostic_msgs/msg/DiagnosticArray", "diagnostic_msgs::msg::dds_::DiagnosticArray_"),
        ("MS", "cmd_vel", "geometry_msgs/msg/Twist", "geometry_msgs::msg::dds_::Twist_"),
    ] {
        let tail = format!("/{kind}/%/%/balbot_bridge/%{topic}/{dds}/{}/::,:,:,:,,", hash(t));
        assert!(tokens.iter().any(|k| k.ends_with(&tail)), "a token ending {tail}: {tokens:#?}");
    }

    let published = |f: &dyn Fn(&balbot_wire::StateSample) -> bool| seen.states.iter().any(f);
    let (mut joints, mut odoms) = (0, 0);
    for line in &lines[1..] {
        let nums = |k: &str| -> Vec<f64> { line[k].as_array().unwrap().iter().map(|v| v.as_f64().unwrap()).collect() };
        match line["topic"].as_str() {
            Some("joint_states") => {
                let (p, v) = (nums("position"), nums("velocity"));
                assert!(
                    published(&|s| s.q[3..5] == p[..] && s.eta[..] == v[..]),
                    "a JointState is a state's wheels: {line}"
                );
                assert_eq!(line["name"], serde_json::json!(["wheel_right_joint", "wheel_left_joint"]));
                joints += 1;
            }
            Some("odom") => {
                let (x, y) = (line["x"].as_f64().unwrap(), line["y"].as_f64().unwrap());
                assert!(published(&|s| s.q[0] == x && s.q[1] == y), "an Odometry is a state's pose: {line}");
                assert_eq!((line["frame"].as_str(), line["child"].as_str()), (Some("odom"), Some("base_link")));
                odoms += 1;
            }
            _ => {}
        }
        if line.get("attachment_seq").is_some() {
            assert_eq!(line["gid_len"], 16, "rmw_zenoh's attachment: {line}");
        }
    }
    println!(
        "ROS 2: {} tokens, {joints} JointState and {odoms} Odometry matched; cmd_vel moved the robot {moved:.3} m",
        tokens.len()
    );
    assert!(joints >= 10 && odoms >= 10);
    assert!(moved > 0.2, "a Twist of 0.2 m/s for 2 s on cmd_vel drove the robot: {moved} m");
}

/// `--connect`: the bridge joins a Zenoh peer (a router's place) that is
/// not there yet, and when that peer goes and comes back, the bridge
/// reconnects by itself: a second peer on the same endpoint gets states
/// again, the bridge never restarted.
#[test]
fn a_connecting_bridge_reconnects_by_itself() {
    let _one = one_robot();
    let dir = tempfile::tempdir().unwrap();
    let inst = common::unique_instance("zreconnect");
    let out = dir.path().join("run");
    let mut reaper = Reaper::default();
    let run = common::spawn(
        "balbot",
        &["run", "hold-position-real", "--duration", "0", "--instance", &inst, "--out", out.to_str().unwrap()],
    );
    reaper.watch(&run);
    let mut tick = common::Tick::attach(&inst);
    at_plant_time(&mut tick, 0.3);
    let port = free_port();
    let endpoint = format!("tcp/127.0.0.1:{port}");
    let bridge = common::spawn("balbot", &["bridge", "--instance", &inst, "--connect", &endpoint]);
    reaper.watch(&bridge);
    // A peer listening where the bridge connects: it takes 5 states and goes.
    let peer = format!(
        "import json, time, zenoh\n\
         c = zenoh.Config()\n\
         c.insert_json5('mode', '\"peer\"')\n\
         c.insert_json5('listen/endpoints', json.dumps(['{endpoint}']))\n\
         c.insert_json5('scouting/multicast/enabled', 'false')\n\
         s = zenoh.open(c)\n\
         sub = s.declare_subscriber('balbot/{inst}/state')\n\
         n, end = 0, time.monotonic() + 60\n\
         while n < 5 and time.monotonic() < end:\n\
         \x20   n += sub.try_recv() is not None or (time.sleep(0.005) or 0)\n\
         print(n)\n\
         s.close()\n"
    );
    let states = |round: &str| {
        let o = std::process::Command::new("python3").args(["-c", &peer]).output().expect("python3 runs");
        ok(&format!("the {round} peer"), &o);
        String::from_utf8_lossy(&o.stdout).trim().parse::<u32>().unwrap_or(0)
    };
    let first = states("first");
    let second = states("second");
    println!("states received by the first peer {first}, by the second (the bridge reconnected) {second}");
    assert_eq!((first, second), (5, 5));
    common::sigterm(&bridge);
    ok("balbot bridge --connect", &common::finish(bridge, Duration::from_secs(30)));
    common::sigterm(&run);
    common::assert_completed("balbot run", &common::finish(run, Duration::from_secs(60)));
}

/// Mutual TLS instead of passwords (`deploy/zenoh/bridge-tls.json5`, the
/// certificates from `make-certs.sh`): the certificate's common name is the
/// role. A viewer's certificate watches but cannot command, an operator's
/// commands, a client without a certificate is not let in.
#[test]
fn over_mutual_tls_the_certificate_is_the_role() {
    let _one = one_robot();
    let dir = tempfile::tempdir().unwrap();
    let deploy = Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/deploy/zenoh"));
    let made = std::process::Command::new("sh")
        .arg(deploy.join("make-certs.sh"))
        .arg(dir.path().join("certs"))
        .output()
        .expect("sh runs");
    ok("make-certs.sh", &made);
    for f in ["bridge-tls.json5", "operator-tls.json5", "viewer-tls.json5"] {
        std::fs::copy(deploy.join(f), dir.path().join(f)).unwrap();
    }
    let conf = |f: &str| dir.path().join(f).to_str().unwrap().to_string();
    let inst = common::unique_instance("ztls");
    let out = dir.path().join("run");
    let mut reaper = Reaper::default();
    let run = common::spawn(
        "balbot",
        &["run", "hold-position-real", "--duration", "0", "--instance", &inst, "--out", out.to_str().unwrap()],
    );
    reaper.watch(&run);
    let mut tick = common::Tick::attach(&inst);
    at_plant_time(&mut tick, 0.3);
    let port = free_port();
    let listen = format!("tls/127.0.0.1:{port}");
    let bridge_config = conf("bridge-tls.json5");
    let bridge = common::spawn(
        "balbot",
        &["bridge", "--instance", &inst, "--listen", &listen, "--zenoh-config", &bridge_config, "--allow-commands"],
    );
    reaper.watch(&bridge);
    assert!(common::wait_until(Duration::from_secs(30), || std::net::TcpStream::connect(("127.0.0.1", port)).is_ok()));
    // The bridge's certificate is for localhost: the client checks the name.
    let endpoint = format!("tls/localhost:{port}");
    let script =
        write(dir.path(), "script.toml", "commands = [ { at_s = 0.0, v_m_s = 0.1 }, { at_s = 1.0, hold = true } ]\n");
    let tool = |args: &[&str], config: &str| {
        let mut all = args.to_vec();
        all.extend_from_slice(&["--zenoh", &endpoint, "--instance", &inst]);
        if !config.is_empty() {
            all.extend_from_slice(&["--zenoh-config", config]);
        }
        common::finish(common::spawn("balbot", &all), Duration::from_secs(60))
    };
    let (viewer, operator) = (conf("viewer-tls.json5"), conf("operator-tls.json5"));
    ok("a viewer's certificate watches", &tool(&["monitor", "--once"], &viewer));
    refused(
        "a viewer's certificate commands",
        &tool(&["drive", "--script", &script], &viewer),
        "no command of this client reached",
    );
    refused("no certificate", &tool(&["monitor", "--once"], ""), "credentials");
    let x0 = tick.poll().unwrap().q[0];
    ok("an operator's certificate commands", &tool(&["drive", "--script", &script], &operator));
    let moved = tick.poll().unwrap().q[0] - x0;
    println!("over mutual TLS: viewer watched, was refused commanding; no certificate, no entry; operator drove {moved:.3} m");
    assert!(moved > 0.02, "the operator's 0.1 m/s for 1 s moved the robot: {moved} m");
    common::sigterm(&bridge);
    ok("balbot bridge (TLS)", &common::finish(bridge, Duration::from_secs(30)));
    common::sigterm(&run);
    common::assert_completed("balbot run", &common::finish(run, Duration::from_secs(60)));
}
