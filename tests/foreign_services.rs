//! Services someone else created are not balbot's: a state, torque or
//! command service pre-created with a second publisher slot, or without
//! balbot's attribute, is refused by the plant and the controller before
//! any torque flows, with a message naming the setting (exit 2).

mod common;

use balbot_wire::services::{
    ServiceNames, COMMAND_BUFFER, HISTORY_SIZE, MAX_NODES, MAX_SUBSCRIBERS, SUBSCRIBER_BUFFER, WIRE_ATTRIBUTE_KEY,
    WIRE_ATTRIBUTE_VALUE,
};
use balbot_wire::{MotionCommand, StateSample, TorqueCommand};
use iceoryx2::prelude::*;
use iceoryx2::service::port_factory::publish_subscribe::PortFactory;
use std::time::Duration;

/// A squatter's service: balbot's payload type and QoS (`buffer` as the
/// service has it), but two publisher slots, and (when `attribute`)
/// balbot's attribute, so only the slot count tells.
fn squat<T: core::fmt::Debug + ZeroCopySend>(
    node: &Node<ipc::Service>,
    name: &str,
    buffer: usize,
    attribute: bool,
) -> PortFactory<ipc::Service, T, ()> {
    let builder = node
        .service_builder(&name.try_into().unwrap())
        .publish_subscribe::<T>()
        .max_publishers(2)
        .max_subscribers(MAX_SUBSCRIBERS)
        .history_size(if buffer == COMMAND_BUFFER { COMMAND_BUFFER } else { HISTORY_SIZE })
        .subscriber_max_buffer_size(buffer)
        .enable_safe_overflow(true)
        .max_nodes(MAX_NODES);
    let mut spec = AttributeSpecifier::new();
    if attribute {
        spec = spec.define(&WIRE_ATTRIBUTE_KEY.try_into().unwrap(), &WIRE_ATTRIBUTE_VALUE.try_into().unwrap()).unwrap();
    }
    builder.create_with_attributes(&spec).unwrap()
}

fn refused(binary: &str, args: &[&str], setting: &str, service: &str) {
    let child = common::spawn(binary, args);
    let o = common::finish(child, Duration::from_secs(30));
    let err = common::stderr(&o);
    println!("{binary}: {}", err.trim());
    assert_eq!(o.status.code(), Some(2), "{binary} should refuse: {err}");
    assert!(
        err.contains(setting) && err.contains(service),
        "{binary}: the message names {setting} on {service}: {err}"
    );
}

#[test]
fn services_precreated_with_a_second_publisher_slot_are_refused_by_name() {
    let node = NodeBuilder::new().config(balbot_wire::iceoryx::config().unwrap()).create::<ipc::Service>().unwrap();
    for which in ["state", "torque", "command"] {
        let inst = common::unique_instance(&format!("squat-{which}"));
        let names = ServiceNames::new(&inst).unwrap();
        let _held: Box<dyn std::any::Any> = match which {
            "state" => Box::new(squat::<StateSample>(&node, &names.state, SUBSCRIBER_BUFFER, true)),
            "torque" => Box::new(squat::<TorqueCommand>(&node, &names.torque, SUBSCRIBER_BUFFER, true)),
            _ => Box::new(squat::<MotionCommand>(&node, &names.command, COMMAND_BUFFER, true)),
        };
        let service = format!("balbot/{inst}/{which}");
        // The controller opens the command service when it runs outer loops.
        let scenario = if which == "command" { "velocity-steps" } else { "balance-body" };
        refused("balbot-controller", &[scenario, "--instance", &inst], "max_publishers = 2", &service);
        if which != "command" {
            // The command service is the controller's alone; the plant never opens it.
            refused(
                "balbot-plant",
                &["balance-body", "--instance", &inst, "--startup-timeout", "5", "--no-trajectory"],
                "max_publishers = 2",
                &service,
            );
        }
    }
}

/// A standalone controller facing a squatted state service (made by
/// another program: no balbot attribute) never answers it.
#[test]
fn a_standalone_controller_refuses_a_state_service_it_did_not_make() {
    let node = NodeBuilder::new().config(balbot_wire::iceoryx::config().unwrap()).create::<ipc::Service>().unwrap();
    let inst = common::unique_instance("squat-attr");
    let names = ServiceNames::new(&inst).unwrap();
    let state = squat::<StateSample>(&node, &names.state, SUBSCRIBER_BUFFER, false);
    let publisher = state.publisher_builder().create().unwrap();
    publisher.send_copy(StateSample::default()).unwrap();
    refused("balbot-controller", &["balance-body", "--instance", &inst], "balbot attribute", &names.state);
}

/// A `balbot run` whose `victim` was SIGKILLed while its launcher is held
/// still (SIGSTOP): nothing restarts the victim until SIGCONT, so a
/// foreign process can take its slot without a race.
struct Halted {
    run: std::process::Child,
    dir: tempfile::TempDir,
    out: std::path::PathBuf,
    launcher: i32,
    names: ServiceNames,
}

fn halted_after_death(tag: &str, victim: &str) -> Halted {
    let inst = common::unique_instance(tag);
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("run");
    let run = common::spawn(
        "balbot",
        &["run", "balance-body", "--duration", "8", "--instance", &inst, "--out", out.to_str().unwrap()],
    );
    assert!(common::Tick::attach(&inst).wait_for(1500, Duration::from_secs(30)), "the run never reached tick 1500");
    let launcher = run.id() as i32;
    let pid = common::pid_of(victim, &inst).unwrap_or_else(|| panic!("{victim} runs"));
    balbot_harness::child::signal_pid(launcher, libc::SIGSTOP);
    balbot_harness::child::signal_pid(pid, libc::SIGKILL);
    Halted { run, dir, out, launcher, names: ServiceNames::new(&inst).unwrap() }
}

/// The dead process's ports, once iceoryx2 has freed its slot.
fn take_slot<T, E: std::fmt::Display>(open: impl Fn() -> Result<T, E>) -> T {
    let start = std::time::Instant::now();
    loop {
        match open() {
            Ok(p) => return p,
            Err(_) if start.elapsed() < Duration::from_secs(10) => std::thread::sleep(Duration::from_millis(1)),
            Err(e) => panic!("the dead process's slot never came free: {e}"),
        }
    }
}

/// A foreign process takes the torque slot right after the controller's
/// death (the launcher held still meanwhile, so nothing races it) and
/// answers every state with 0.3 N·m: the plant applies none of it, stays
/// safe, pairs with the controller the launcher restarts, resumes; the
/// report names the intrusion and `balbot run` exits 3.
#[test]
fn a_foreign_torque_publisher_after_the_controllers_death_is_never_obeyed() {
    let Halted { run, dir, out, launcher, names } = halted_after_death("intruder", "balbot-controller");
    // The intruder: the freed torque slot, 300 answers of 0.3 N·m.
    let start = std::time::Instant::now();
    let ports = take_slot(|| balbot_wire::ports::ControllerPorts::open("intruder", &names));
    let mut sent = 0;
    while sent < 300 && start.elapsed() < Duration::from_secs(20) {
        while let Ok(Some(s)) = ports.state.receive() {
            let now = balbot_wire::clock::monotonic_ns();
            let t = TorqueCommand { seq: s.seq, tau_nm: [0.3, 0.3], publish_time_ns: now, ..Default::default() };
            ports.torque.send_copy(t).unwrap();
            ports.torque_ready.notify().unwrap();
            sent += 1;
        }
        std::thread::sleep(Duration::from_micros(200));
    }
    drop(ports);
    balbot_harness::child::signal_pid(launcher, libc::SIGCONT);
    let o = common::finish(run, Duration::from_secs(60));
    let report = String::from_utf8_lossy(&o.stdout).to_string();
    println!("{report}\n{}", common::stderr(&o));
    assert_eq!(o.status.code(), Some(3), "balbot run exits 3 after an intrusion");
    assert!(report.contains("INTRUSION") && report.contains("foreign publisher"), "the report names it");

    let plant = balbot_files::files::PlantStatsFile::read(&out.join(balbot_files::files::STATS_TOML)).unwrap();
    let c = &plant.stats.counters;
    println!(
        "intruder samples {}, sent {sent}; safe-mode entries {}, exits {}",
        c.intruder_torques, c.safe_mode_entries, c.safe_mode_exits
    );
    assert!(c.intruder_torques > 0 && c.intruder_torques <= sent, "{c:?}");
    assert!(
        c.safe_mode_entries >= 1 && c.safe_mode_exits >= 1,
        "safe, then resumed with the restarted controller: {c:?}"
    );
    assert_eq!(plant.stats.repairs, 1, "the plant paired once more: with the restarted controller");
    // Not one tick delivered the intruder's torque: from the safe-mode entry
    // to the restarted controller's resume the drives held zero.
    let events = balbot_files::files::read_events(&out.join(balbot_files::files::EVENTS_CSV)).unwrap();
    let intruder = events.iter().find(|e| e.event == "intruder").expect("an intruder event");
    // The safe-mode interval the intrusion fell in (a busy machine may add others).
    let entered = events.iter().rev().find(|e| e.event == "safe-mode-entered" && e.tick <= intruder.tick).unwrap().tick;
    let left = events.iter().find(|e| e.event == "safe-mode-left" && e.tick > intruder.tick).unwrap().tick;
    assert!(entered <= intruder.tick && intruder.tick < left, "the intrusion fell in safe mode: {events:?}");
    let rows = balbot_files::trajectory::read_csv(&out.join(balbot_files::files::TRAJECTORY_CSV)).unwrap();
    let period_s = 1e-3;
    let during: Vec<_> =
        rows.iter().filter(|r| r.t >= entered as f64 * period_s && r.t < (left as f64 - 0.5) * period_s).collect();
    assert!(during.len() > 100, "{} rows in safe mode", during.len());
    assert!(during.iter().all(|r| r.tau1 == 0.0 && r.tau2 == 0.0), "a torque was applied in safe mode");
    assert_eq!(intruder.count, Some(std::process::id() as u64), "it names the intruder's process");
    // The timeline carries the intrusion: the run replays to the bit.
    let timeline = out.join("sessions/plant-0/plant-timeline.csv");
    let replay = common::run(
        "balbot",
        &[
            "sim",
            "balance-body",
            "--timeline",
            timeline.to_str().unwrap(),
            "--out",
            dir.path().join("replayed").to_str().unwrap(),
        ],
    );
    println!("{}", String::from_utf8_lossy(&replay.stdout));
    assert!(replay.status.success(), "the replay differs: {}", common::stderr(&replay));
}

/// A foreign process takes the state slot right after the plant's death
/// (the launcher held still) and publishes states: the controller answers
/// none, serves the plant the launcher restarts, and the run exits 3.
#[test]
fn a_foreign_state_publisher_after_the_plants_death_is_never_answered() {
    let Halted { run, dir: _dir, out, launcher, names } = halted_after_death("fake-plant", "balbot-plant");
    let ports = take_slot(|| balbot_wire::ports::PlantPorts::open("fake-plant", &names));
    let (mut published, mut answered) = (0u64, 0u64);
    for seq in 0..300u64 {
        let state = StateSample {
            seq,
            plant_time_ns: seq * 1_000_000,
            period_ns: 1_000_000,
            publish_time_ns: balbot_wire::clock::monotonic_ns(),
            ..Default::default()
        };
        ports.state.send_copy(state).unwrap();
        ports.state_ready.notify().unwrap();
        published += 1;
        std::thread::sleep(Duration::from_millis(1));
        while let Ok(Some(_)) = ports.torque.receive() {
            answered += 1;
        }
    }
    drop(ports);
    balbot_harness::child::signal_pid(launcher, libc::SIGCONT);
    let o = common::finish(run, Duration::from_secs(60));
    let report = String::from_utf8_lossy(&o.stdout).to_string();
    println!("{report}\n{}", common::stderr(&o));
    println!("fake plant: {published} states published, {answered} answered");
    assert_eq!(answered, 0, "the controller answered a foreign plant");
    assert_eq!(o.status.code(), Some(3), "balbot run exits 3 after an intrusion");
    assert!(report.contains("INTRUSION") && report.contains("not paired"), "the report names it");
    let ctrl: balbot_controller::output::ControllerStatsFile =
        common::read_toml(&out.join(balbot_controller::output::STATS_TOML));
    assert!(ctrl.stats.intruder_states > 0 && ctrl.stats.intruder_states <= published, "{:?}", ctrl.stats);
    let restarted = out.join("sessions/plant-1").join(balbot_files::files::STATS_TOML);
    let plant = balbot_files::files::PlantStatsFile::read(&restarted).expect("the launcher restarted the plant");
    assert!(plant.stats.counters.answered_in_time > 100, "the restarted plant was served: {:?}", plant.stats.counters);
}

/// A foreign process still holds the torque slot when the launcher
/// restarts its controller: the new controller exits 6 naming the holder,
/// the launcher says the slot is held and retries with back-off (not a
/// configuration error), and once the holder is gone the next controller
/// pairs and the run goes on to its end (the holder published nothing, so
/// no intrusion; the robot may fall while it has no controller).
#[test]
fn a_held_torque_slot_is_retried_until_the_holder_is_gone() {
    use std::io::BufRead;
    let inst = common::unique_instance("held");
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("run");
    let mut run = common::spawn(
        "balbot",
        &[
            "run",
            "balance-body",
            "--duration",
            "8",
            "--respawn",
            "6",
            "--instance",
            &inst,
            "--out",
            out.to_str().unwrap(),
        ],
    );
    let stderr = run.stderr.take().unwrap();
    let (tx, lines) = std::sync::mpsc::channel::<String>();
    let reader = std::thread::spawn(move || {
        let mut all = String::new();
        for line in std::io::BufReader::new(stderr).lines().map_while(Result::ok) {
            all.push_str(&line);
            all.push('\n');
            let _ = tx.send(line);
        }
        all
    });
    assert!(common::Tick::attach(&inst).wait_for(1500, Duration::from_secs(30)), "the run never reached tick 1500");
    let launcher = run.id() as i32;
    let pid = common::pid_of("balbot-controller", &inst).expect("the controller runs");
    balbot_harness::child::signal_pid(launcher, libc::SIGSTOP);
    balbot_harness::child::signal_pid(pid, libc::SIGKILL);
    let names = ServiceNames::new(&inst).unwrap();
    let holder = take_slot(|| balbot_wire::ports::ControllerPorts::open("holder", &names));
    balbot_harness::child::signal_pid(launcher, libc::SIGCONT);
    let held = lines.iter().any(|l| l.contains("publisher slot is held by another process"));
    assert!(held, "the launcher said the slot is held");
    drop(holder);
    let status = run.wait().unwrap();
    let said = reader.join().unwrap();
    let stdout = std::io::read_to_string(run.stdout.take().unwrap()).unwrap();
    println!("{said}\n{stdout}");
    assert!(said.contains(&format!("(pid {})", std::process::id())), "the controller named the holder: {said}");
    assert!(!said.contains("refused its configuration"), "a held slot is not a configuration error: {said}");
    assert!(balbot_harness::exit::run_completed(&status), "the run went on to its end: {status}");
    let plant = balbot_files::files::PlantStatsFile::read(&out.join(balbot_files::files::STATS_TOML)).unwrap();
    assert_eq!(plant.stats.repairs, 1, "the plant paired with the controller that finally started");
}

/// A peer of another wire version: a Python-kit plant whose state type is
/// `balbot::StateSample::v2` and whose kit says wire version 2.
const OLD_PLANT: &str = r#"
import sys, ctypes
sys.path.insert(0, sys.argv[1])
import balbot_wire as bw
class OldState(ctypes.Structure):
    _fields_ = [("seq", ctypes.c_uint64)]
    @staticmethod
    def type_name():
        return "balbot::StateSample::v2"
bw.WIRE_VERSION = 2
names = bw.ServiceNames(sys.argv[2])
node = bw.create_node("plant", names)
try:
    bw._sample_service(node, names.state, OldState)
except Exception as e:
    print("refused:", type(e).__name__)
    sys.exit(2)
print("opened")
"#;

/// A controller started first, then a plant of another wire version: the
/// plant is refused (iceoryx2: another payload type) and exits; the
/// controller, instead of waiting silently, says which version was turned
/// away from which service — and keeps serving the instance.
#[test]
fn a_controller_says_so_when_a_peer_of_another_wire_version_is_refused() {
    use iceoryx2::service::port_factory::PortFactory as _;
    use std::io::BufRead;
    let inst = common::unique_instance("old-wire");
    let names = ServiceNames::new(&inst).unwrap();
    let mut controller = common::spawn("balbot-controller", &["balance-body", "--instance", &inst]);
    let node = balbot_wire::services::create_node("test", &names).unwrap();
    let torque = balbot_wire::services::torque_service(&node, &names).unwrap();
    assert!(
        common::wait_until(Duration::from_secs(30), || torque.dynamic_config().number_of_publishers() > 0),
        "the controller never opened its torque publisher"
    );
    let (tx, lines) = std::sync::mpsc::channel();
    let pipe = controller.stderr.take().unwrap();
    let reader = std::thread::spawn(move || {
        for line in std::io::BufReader::new(pipe).lines().map_while(Result::ok) {
            let _ = tx.send(line);
        }
    });
    let kit = concat!(env!("CARGO_MANIFEST_DIR"), "/python");
    let old = std::process::Command::new("python3").args(["-c", OLD_PLANT, kit, &inst]).output().expect("python3 runs");
    let said = String::from_utf8_lossy(&old.stdout);
    assert_eq!(old.status.code(), Some(2), "the old plant is refused: {said}{}", String::from_utf8_lossy(&old.stderr));
    let told = (0..)
        .map_while(|_| lines.recv_timeout(Duration::from_secs(30)).ok())
        .find(|l| l.contains("was refused"))
        .expect("the controller says a peer was refused");
    println!("controller: {told}");
    assert!(told.contains("wire version 2") && told.contains("`state` service"), "{told}");
    assert!(told.contains("another payload type"), "{told}");
    assert!(told.contains(&format!("speaks wire version {}", balbot_wire::WIRE_VERSION)), "{told}");
    assert!(controller.try_wait().unwrap().is_none(), "the controller keeps serving the instance");
    common::sigterm(&controller);
    let status = controller.wait().unwrap();
    let _ = reader.join();
    assert!(status.success(), "the controller stops cleanly: {status}");
}
