//! Fault injection on real processes: kill either one and restart it, feed
//! each kind of bad sample through the real services, start a second
//! controller, run two robots side by side, meet a peer of another wire
//! version, hand the binaries bad configuration. Across all of it, not one
//! non-finite torque may be published.

mod common;

use balbot_controller::output::ControllerStatsFile;
use balbot_files::files::PlantStatsFile;
use balbot_files::trajectory;
use balbot_wire::ports::{ControllerPorts, PlantPorts, Services};
use balbot_wire::services::{self, ServiceNames};
use balbot_wire::{plant_time_ns, state_flags, torque_flags, StateSample, TorqueCommand};
use common::*;
use iceoryx2::prelude::*;
use std::time::{Duration, Instant};

/// The controller dies (SIGKILL): the plant's watchdog puts the drives in
/// safe mode exactly `--watchdog-periods` periods after the last valid
/// torque; a new controller connects without any manual clean-up and the
/// plant resumes.
#[test]
fn controller_killed_plant_enters_safe_mode_and_resumes_after_restart() {
    let inst = unique_instance("kill-ctl");
    let dir = tempfile::tempdir().unwrap();
    let out = |n: &str| dir.path().join(n).to_str().unwrap().to_string();
    let monitor = Monitor::start(&inst);
    let mut first = spawn("balbot-controller", &["balance-body", "--instance", &inst, "--out", &out("c1")]);
    let plant = spawn(
        "balbot-plant",
        // This test is the launcher of both: its restarted controller is the plant's sibling.
        &[
            "balance-body",
            "--instance",
            &inst,
            "--duration",
            "6",
            "--watchdog-periods",
            "3",
            "--pair",
            "siblings",
            "--out",
            &out("p"),
        ],
    );
    assert!(Tick::attach(&inst).wait_for(2000, Duration::from_secs(30)), "the run never reached tick 2000");
    let kill_ns = balbot_wire::clock::monotonic_ns();
    kill9(&mut first);
    // The controller stays away for 300 ms: the injected fault, not a wait.
    std::thread::sleep(Duration::from_millis(300));
    let second = spawn("balbot-controller", &["balance-body", "--instance", &inst, "--out", &out("c2")]);
    let plant_out = finish(plant, Duration::from_secs(20));
    assert_success("plant", &plant_out);
    let second_out = finish(second, Duration::from_secs(10));
    assert_success("restarted controller (no manual clean-up of the dead one)", &second_out);
    let rec = monitor.stop();

    let stats = PlantStatsFile::read(&dir.path().join("p/plant-stats.toml")).unwrap().stats;
    assert!(stats.counters.safe_mode_entries >= 1, "{stats:?}");
    assert!(stats.counters.safe_mode_exits >= 1, "resumed after the restart: {stats:?}");
    // Read off the samples: state k + 1 carries the mode decided at tick k.
    let kill_tick = rec.states.iter().filter(|s| s.publish_time_ns < kill_ns).map(|s| s.seq).max().unwrap();
    let first_safe = rec
        .states
        .iter()
        .find(|s| s.seq > kill_tick && s.has(state_flags::SAFE_MODE))
        .expect("a SAFE_MODE state after the kill");
    let periods_to_safe = first_safe.seq - kill_tick - 1;
    let resumed = rec.states.iter().find(|s| s.seq > first_safe.seq && !s.has(state_flags::SAFE_MODE)).unwrap();
    let restarted_ns = rec.torques.iter().find(|t| t.seq > first_safe.seq).map(|t| t.publish_time_ns).unwrap();
    println!(
        "controller killed at tick {kill_tick}: safe mode from tick {} ({periods_to_safe} periods), \
         new controller's first torque {:.0} ms after the kill, resumed at tick {} \
         ({} ticks without a valid torque, {} in safe mode over the run)",
        first_safe.seq - 1,
        (restarted_ns - kill_ns) as f64 / 1e6,
        resumed.seq - 1,
        stats.counters.longest_invalid_streak,
        stats.counters.safe_mode_ticks,
    );
    // The plant's own account, whatever the machine's load: safe mode came
    // after exactly three judged ticks without a valid answer (ticks it
    // skipped while stalled were never judged).
    let events = balbot_files::files::read_events(&dir.path().join("p/plant-events.csv")).unwrap();
    let entered = events.iter().find(|e| e.event == "safe-mode-entered").expect("a safe-mode entry event");
    let last_valid = entered.related_tick.expect("a valid answer before the kill");
    let skipped: u64 = events
        .iter()
        .filter(|e| e.event == "overrun" && e.tick > last_valid && e.tick <= entered.tick)
        .filter_map(|e| e.count)
        .sum();
    let judged = entered.tick - last_valid - skipped;
    println!(
        "safe mode at tick {} after valid tick {last_valid}: {judged} judged ticks ({skipped} skipped)",
        entered.tick
    );
    assert_eq!(judged, 3, "the watchdog trips on its third judged miss");
    let last = rec.states.last().unwrap();
    assert!(last.has(state_flags::FINAL) && !last.has(state_flags::SAFE_MODE), "ends running: {last:?}");
    let traj = trajectory::read_csv(&dir.path().join("p/trajectory.csv")).unwrap();
    assert!(traj.iter().all(|r| r.tau1.is_finite() && r.tau2.is_finite()));
    let worst = traj.iter().map(|r| r.alpha.abs()).fold(0.0, f64::max);
    println!("max |alpha| over the run: {worst:.3} rad (zero torque while the controller was away)");
    assert_all_torques_finite(&rec);
}

/// The plant dies (SIGKILL): the controller reports the outage, publishes
/// nothing meanwhile, and serves the restarted plant from its first state,
/// η_r re-initialised.
#[test]
fn plant_killed_controller_holds_and_resumes_after_restart() {
    let inst = unique_instance("kill-plant");
    let dir = tempfile::tempdir().unwrap();
    let out = |n: &str| dir.path().join(n).to_str().unwrap().to_string();
    let monitor = Monitor::start(&inst);
    // This test is the launcher of both: the restarted plant is the controller's sibling.
    let controller =
        spawn("balbot-controller", &["balance-body", "--instance", &inst, "--pair", "siblings", "--out", &out("c")]);
    let mut first =
        spawn("balbot-plant", &["balance-body", "--instance", &inst, "--duration", "30", "--out", &out("p1")]);
    assert!(Tick::attach(&inst).wait_for(1500, Duration::from_secs(30)), "the run never reached tick 1500");
    kill9(&mut first);
    let killed_at = Instant::now();
    // The plant stays away for 500 ms: the injected fault, not a wait.
    std::thread::sleep(Duration::from_millis(500));
    let second = spawn("balbot-plant", &["balance-body", "--instance", &inst, "--duration", "2", "--out", &out("p2")]);
    let second_out = finish(second, Duration::from_secs(20));
    assert_success("restarted plant (no manual clean-up of the dead one)", &second_out);
    let restart_s = killed_at.elapsed().as_secs_f64();
    let controller_out = finish(controller, Duration::from_secs(10));
    assert_success("controller", &controller_out);
    let rec = monitor.stop();

    let c = ControllerStatsFile::read(&dir.path().join("c/controller-stats.toml")).unwrap().stats;
    let p2 = PlantStatsFile::read(&dir.path().join("p2/plant-stats.toml")).unwrap().stats;
    println!(
        "plant killed: controller saw {} outage(s), longest {:.1} ms, {} new session(s), {} re-initialisations; \
         restarted plant: {} states, {} answered in time, {} seq gaps (restart took {restart_s:.2} s)",
        c.counters.outages,
        c.counters.longest_outage_ns as f64 / 1e6,
        c.counters.new_sessions,
        c.counters.reinitialisations,
        p2.counters.states_published,
        p2.counters.answered_in_time,
        p2.counters.seq_gaps
    );
    assert!(stderr(&controller_out).contains("no state for 20 periods"), "{}", stderr(&controller_out));
    // A stall of the VM longer than 20 periods would also count as an outage.
    assert!(c.counters.outages >= 1, "{c:?}");
    assert_eq!(c.counters.new_sessions, 1);
    assert!(c.counters.reinitialisations >= 2, "first state and after the restart: {c:?}");
    assert!(c.counters.longest_outage_ns as f64 >= 0.5e9, "{c:?}");
    assert_eq!(p2.counters.states_published + p2.counters.skipped_ticks, 2001);
    assert_eq!(p2.counters.seq_gaps, 0);
    assert_eq!(c.counters.seq_gaps, 0);
    // The first answer to the new plant starts η_r afresh.
    let first_new = rec.torques.iter().rev().find(|t| t.seq == 0).expect("an answer to the new plant's seq 0");
    assert!(first_new.has(torque_flags::REINITIALISED));
    assert!(first_new.e_eta_rad_s == [0.0, 0.0]);
    assert_all_torques_finite(&rec);
}

/// A stand-in plant on the real services: it publishes what it is told and
/// collects the real controller's answers.
struct FakePlant {
    ports: PlantPorts,
}

impl FakePlant {
    fn new(inst: &str) -> Self {
        Self { ports: PlantPorts::open("fake-plant", &ServiceNames::new(inst).unwrap()).unwrap() }
    }

    fn wait_for_controller(&self) {
        assert!(wait_until(Duration::from_secs(10), || self.ports.services.controller_connected()));
    }

    fn send(&self, s: StateSample) {
        self.ports.state.send_copy(s).unwrap();
        self.ports.state_ready.notify().unwrap();
    }

    /// The answer with `seq`, or None within `limit`.
    fn answer(&self, seq: u64, limit: Duration) -> Option<TorqueCommand> {
        let start = Instant::now();
        while start.elapsed() < limit {
            while let Ok(Some(t)) = self.ports.torque.receive() {
                if t.seq == seq {
                    return Some(*t);
                }
            }
            std::thread::sleep(Duration::from_micros(100));
        }
        None
    }
}

fn state(seq: u64) -> StateSample {
    StateSample {
        seq,
        plant_time_ns: plant_time_ns(seq, 1_000_000),
        publish_time_ns: balbot_wire::clock::monotonic_ns(),
        q: [0.0, 0.0, 0.0, 0.0, 0.0, 0.02],
        period_ns: 1_000_000,
        ..Default::default()
    }
}

/// Each bad state kind is answered with zero torque and a flag (or ignored,
/// for a stale seq), counted, and never reaches the law; a seq jump is a
/// loss unless the plant flagged it SKIPPED.
fn bad_states_are_rejected(wait: &str) {
    let inst = unique_instance(&format!("bad-state-{wait}"));
    let dir = tempfile::tempdir().unwrap();
    let fake = FakePlant::new(&inst);
    let monitor = Monitor::start(&inst);
    let controller = spawn(
        "balbot-controller",
        &[
            "balance-body",
            "--instance",
            &inst,
            "--out",
            dir.path().to_str().unwrap(),
            "--fall-limit",
            "1.2",
            "--wait",
            wait,
            // Spin mode sleeps through half of each period: the guard must
            // run on the controller's clock, not on a sample's time stamp.
            "--spin-guard",
            "0.5",
        ],
    );
    fake.wait_for_controller();
    // Far longer than any answer takes; far shorter than the 5 s a spin
    // guard timed from a future stamp would sleep.
    let wait_for = Duration::from_secs(2);
    let quiet = Duration::from_millis(200);

    fake.send(state(0));
    let a = fake.answer(0, wait_for).expect("answer to a valid state");
    assert!(a.has(torque_flags::REINITIALISED) && a.flags & torque_flags::ZERO_TORQUE == 0, "{a:?}");

    let mut cases: Vec<(&str, StateSample, u32)> = Vec::new();
    let mut s = state(1);
    s.q[5] = f64::NAN;
    cases.push(("NaN alpha", s, torque_flags::INPUT_REJECTED));
    let mut s = state(2);
    s.eta[1] = f64::INFINITY;
    cases.push(("infinite eta", s, torque_flags::INPUT_REJECTED));
    let mut s = state(3);
    s.alpha_dot = f64::NEG_INFINITY;
    cases.push(("infinite alpha_dot", s, torque_flags::INPUT_REJECTED));
    let mut s = state(4);
    s.q[5] = 1.3;
    cases.push(("alpha beyond the fall limit", s, torque_flags::STOOD_DOWN));
    let mut s = state(5);
    s.flags = state_flags::FALLEN;
    cases.push(("flagged FALLEN", s, torque_flags::STOOD_DOWN));
    let mut s = state(6);
    s.publish_time_ns += 5_000_000_000;
    cases.push(("time stamp 5 s in the future", s, torque_flags::INPUT_REJECTED));
    let mut s = state(7);
    s.period_ns = u64::MAX;
    cases.push(("a period of 584 years", s, torque_flags::INPUT_REJECTED));
    for (what, sample, flag) in &cases {
        fake.send(*sample);
        let a = fake.answer(sample.seq, wait_for).unwrap_or_else(|| panic!("{wait}: no answer to {what} in time"));
        assert!(a.has(*flag), "{what}: flags {:#x}", a.flags);
        assert_eq!(a.tau_nm, [0.0, 0.0], "{what}");
        println!("{wait}: {what}: answered with zero torque, flags {:#x}", a.flags);
    }
    // Repeated and backwards seqs are stale: no answer.
    fake.send(state(7));
    assert!(fake.answer(7, quiet).is_none(), "a repeated seq must not be answered");
    fake.send(state(2));
    assert!(fake.answer(2, quiet).is_none(), "a backwards seq must not be answered");
    // Jumps: 8..=9 lost (no flag), 11..=14 skipped by the plant (flagged).
    fake.send(state(10));
    let a = fake.answer(10, wait_for).expect("answer after a jump");
    assert!(a.flags & torque_flags::ZERO_TORQUE == 0, "{a:?}");
    let mut skip = state(15);
    skip.flags = state_flags::SKIPPED;
    fake.send(skip);
    assert!(fake.answer(15, wait_for).is_some(), "answer after a flagged skip");
    // A valid state again: the law runs.
    let mut last = state(16);
    last.flags = state_flags::FINAL;
    fake.send(last);
    let a = fake.answer(16, wait_for).expect("answer after the bad ones");
    assert!(a.flags & torque_flags::ZERO_TORQUE == 0, "{a:?}");
    assert!(a.tau_nm.iter().all(|v| v.is_finite()) && a.tau_nm != [0.0, 0.0]);

    let out = finish(controller, Duration::from_secs(5));
    assert_success("controller", &out);
    let rec = monitor.stop();
    let c = ControllerStatsFile::read(&dir.path().join("controller-stats.toml")).unwrap().stats;
    assert_eq!(
        (
            c.counters.rejected_states,
            c.counters.future_states,
            c.counters.bad_period_states,
            c.counters.fallen_states,
            c.counters.stale_states
        ),
        (3, 1, 1, 2, 2),
        "{c:?}"
    );
    assert_eq!((c.counters.seq_gaps, c.counters.skipped_ticks), (2, 4), "a gap is a loss, a flagged one a skip: {c:?}");
    assert_all_torques_finite(&rec);
}

#[test]
fn bad_states_are_rejected_and_never_propagated() {
    bad_states_are_rejected("event");
}

#[test]
fn bad_states_are_rejected_by_a_spinning_controller_without_stalling_it() {
    bad_states_are_rejected("spin");
}

/// A stand-in controller answering the real plant (lockstep) with bad
/// torques: non-finite ones and future time stamps are refused (torque
/// held), out-of-range ones clamped to the drive's peak, wrong seqs ignored.
#[test]
fn bad_torques_are_refused_or_clamped_by_the_plant() {
    let inst = unique_instance("bad-torque");
    let dir = tempfile::tempdir().unwrap();
    let fake = ControllerPorts::open("fake-controller", &ServiceNames::new(&inst).unwrap()).unwrap();
    let (states, torques, wake) = (&fake.state, &fake.torque, &fake.torque_ready);
    let plant = spawn(
        "balbot-plant",
        &[
            "balance-body",
            "--instance",
            &inst,
            "--duration",
            "0.5",
            "--lockstep",
            "--out",
            dir.path().to_str().unwrap(),
        ],
    );
    let (mut nan, mut big, mut future, mut foreign) = (0, 0, 0, 0);
    let start = Instant::now();
    'serve: while start.elapsed() < Duration::from_secs(20) {
        while let Ok(Some(s)) = states.receive() {
            let now = balbot_wire::clock::monotonic_ns();
            let mut t =
                TorqueCommand { seq: s.seq, tau_nm: [0.001, 0.001], publish_time_ns: now, ..Default::default() };
            match s.seq % 6 {
                1 => {
                    t.tau_nm = [f64::NAN, 0.0];
                    nan += 1;
                }
                2 => {
                    t.tau_nm = [1e6, -1e6];
                    big += 1;
                }
                3 => {
                    t.publish_time_ns = now + 10_000_000_000;
                    future += 1;
                }
                4 => {
                    torques.send_copy(TorqueCommand { seq: s.seq + 1000, ..t }).unwrap();
                    foreign += 1;
                }
                _ => {}
            }
            torques.send_copy(t).unwrap();
            wake.notify().unwrap();
            if s.has(state_flags::FINAL) {
                break 'serve;
            }
        }
        std::thread::sleep(Duration::from_micros(50));
    }
    let out = finish(plant, Duration::from_secs(10));
    assert_success("plant", &out);
    let p = PlantStatsFile::read(&dir.path().join("plant-stats.toml")).unwrap().stats;
    println!(
        "plant refused {} non-finite and {} future-stamped torques, clamped {}, ignored {} foreign; safe-mode entries {}",
        p.counters.rejected_commands, p.counters.future_commands, p.counters.clamped_commands, p.counters.foreign_answers, p.counters.safe_mode_entries
    );
    assert_eq!(
        (p.counters.rejected_commands, p.counters.future_commands, p.counters.clamped_commands),
        (nan, future, big)
    );
    assert_eq!(p.counters.foreign_answers, foreign);
    assert_eq!(p.counters.safe_mode_entries, 0, "isolated bad commands do not trip the watchdog");
    let limit = balbot_model::RobotParams::nxtway_gs().drive.unwrap().max_torque_nm.unwrap();
    let traj = trajectory::read_csv(&dir.path().join("trajectory.csv")).unwrap();
    assert!(traj.iter().all(|r| r.tau1.is_finite() && r.tau2.is_finite()));
    assert!(traj.iter().all(|r| r.tau1.abs() <= limit && r.tau2.abs() <= limit));
}

/// One torque publisher and one state publisher per robot instance.
#[test]
fn second_controller_and_second_plant_are_refused() {
    let inst = unique_instance("second");
    let dir = tempfile::tempdir().unwrap();
    let out = |n: &str| dir.path().join(n).to_str().unwrap().to_string();
    let first =
        spawn("balbot-controller", &["balance-body", "--instance", &inst, "--keep-running", "--out", &out("c1")]);
    let probe = Services::open("probe", &ServiceNames::new(&inst).unwrap()).unwrap();
    assert!(wait_until(Duration::from_secs(10), || probe.controller_connected()));

    let o = run("balbot-controller", &["balance-body", "--instance", &inst, "--out", &out("c2")]);
    assert_eq!(o.status.code(), Some(balbot_harness::exit::Exit::SlotHeld.code()));
    let named = format!("another controller (pid {}) already publishes torques for robot instance", first.id());
    assert!(stderr(&o).contains(&named), "the holder is named: {}", stderr(&o));

    let plant = spawn("balbot-plant", &["balance-body", "--instance", &inst, "--duration", "3", "--out", &out("p1")]);
    assert!(wait_until(Duration::from_secs(10), || probe.plant_connected()));
    let o = run("balbot-plant", &["balance-body", "--instance", &inst, "--out", &out("p2")]);
    assert_eq!(o.status.code(), Some(balbot_harness::exit::Exit::SlotHeld.code()));
    let named = format!("another plant or hardware adapter (pid {}) already publishes state", plant.id());
    assert!(stderr(&o).contains(&named), "the holder is named: {}", stderr(&o));

    assert_success("first plant", &finish(plant, Duration::from_secs(20)));
    sigterm(&first);
    assert_success("first controller", &finish(first, Duration::from_secs(10)));
}

/// Two robots on one host: each run equals its own offline simulation.
#[test]
fn two_instances_run_side_by_side_without_crosstalk() {
    let dir = tempfile::tempdir().unwrap();
    let runs: Vec<_> = [("paper-fig3", "a"), ("balance-body", "b")]
        .iter()
        .map(|(scenario, tag)| {
            let out = dir.path().join(tag);
            let child = std::process::Command::new(env!("CARGO_BIN_EXE_balbot"))
                .args(["run", scenario, "--lockstep", "--duration", "2", "--instance", &unique_instance(tag)])
                .arg("--out")
                .arg(&out)
                .output_async();
            (scenario.to_string(), out, child)
        })
        .collect();
    for (scenario, out, child) in runs {
        let o = child.wait_with_output().unwrap();
        assert_success(&scenario, &o);
        let mut spec = balbot_model::Scenario::builtin(&scenario).unwrap().unwrap().spec;
        spec.mode = balbot_model::ControlMode::Sampled;
        spec.duration_s = 2.0;
        let offline =
            balbot_offline::offline::simulate(&balbot_model::Scenario::from_spec(spec, &scenario, None).unwrap())
                .unwrap();
        let got = trajectory::read_csv(&out.join("trajectory.csv")).unwrap();
        assert_eq!(got.len(), offline.len());
        let worst = got
            .iter()
            .zip(&offline)
            .map(|(a, b)| (a.alpha - b.alpha).abs().max((a.tau1 - b.tau1).abs()).max((a.eta1 - b.eta1).abs()))
            .fold(0.0, f64::max);
        assert!(worst <= 1e-12, "{scenario}: {worst:e} from its own offline run");
    }
}

trait OutputAsync {
    fn output_async(&mut self) -> std::process::Child;
}

impl OutputAsync for std::process::Command {
    fn output_async(&mut self) -> std::process::Child {
        self.stdout(std::process::Stdio::piped()).stderr(std::process::Stdio::piped()).spawn().unwrap()
    }
}

/// A state sample of the previous wire version (v1: 112 bytes) on the same service.
#[repr(C)]
#[derive(Debug, Clone, Copy, Default, ZeroCopySend)]
#[type_name("balbot::StateSample::v1")]
struct OldStateSample {
    seq: u64,
    plant_time_ns: u64,
    publish_time_ns: u64,
    q: [f64; 6],
    eta: [f64; 2],
    alpha_dot: f64,
    period_ns: u64,
    flags: u32,
    reserved: u32,
}

#[test]
fn a_peer_of_another_wire_version_is_named() {
    let inst = unique_instance("wire");
    let names = ServiceNames::new(&inst).unwrap();
    let node = services::create_node("old-peer", &names).unwrap();
    let _old = node
        .service_builder(&ServiceName::new(&names.state).unwrap())
        .publish_subscribe::<OldStateSample>()
        .open_or_create()
        .unwrap();
    let dir = tempfile::tempdir().unwrap();
    let o = run("balbot-controller", &["balance-body", "--instance", &inst, "--out", dir.path().to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2));
    let err = stderr(&o);
    assert!(err.contains("balbot::StateSample::v1") && err.contains(balbot_wire::STATE_TYPE_NAME), "{err}");
    assert!(err.contains("wire version"), "{err}");
}

/// Bad configuration exits non-zero, naming file, key and reason, before
/// any shared memory exists.
#[test]
fn config_errors_exit_before_any_shared_memory() {
    let inst = unique_instance("cfg");
    let dir = tempfile::tempdir().unwrap();
    let bad = dir.path().join("bad.toml");
    let text = balbot_model::builtin::scenario_text("balance-body").unwrap().replace("k_p = 100.0", "k_p = -5.0");
    std::fs::write(&bad, text).unwrap();
    let bad = bad.to_str().unwrap();
    let cases: Vec<(&str, Vec<&str>, Vec<&str>)> = vec![
        ("balbot-controller", vec![bad], vec!["bad.toml", "controller.gains.k_p", "> 0"]),
        ("balbot-plant", vec![bad], vec!["bad.toml", "controller.gains.k_p", "> 0"]),
        ("balbot-plant", vec!["balance-body", "--watchdog-periods", "0"], vec!["--watchdog-periods"]),
        ("balbot-plant", vec!["balance-body", "--rate", "0"], vec!["--rate"]),
        ("balbot-plant", vec!["balance-body", "--priority", "0"], vec!["--priority", "1..=99"]),
        ("balbot-controller", vec!["balance-body", "--priority", "255"], vec!["--priority"]),
        ("balbot-plant", vec!["balance-body", "--fall-limit=-1"], vec!["--fall-limit"]),
        ("balbot-plant", vec!["balance-body", "--safe-action", "coast"], vec!["--safe-action", "coast"]),
        ("balbot-controller", vec!["balance-body", "--state-timeout-periods", "0"], vec!["--state-timeout-periods"]),
    ];
    for (bin, mut args, needles) in cases {
        args.extend(["--instance", &inst]);
        let o = run(bin, &args);
        assert_eq!(o.status.code(), Some(2), "{bin} {args:?}");
        for n in needles {
            assert!(stderr(&o).contains(n), "{bin} {args:?}: stderr lacks {n:?}:\n{}", stderr(&o));
        }
    }
    let names = ServiceNames::new(&inst).unwrap();
    for service in [&names.state, &names.torque, &names.state_ready, &names.torque_ready] {
        let name = ServiceName::new(service).unwrap();
        for pattern in [MessagingPattern::PublishSubscribe, MessagingPattern::Event] {
            let exists = ipc::Service::does_exist(&name, balbot_wire::iceoryx::config().unwrap(), pattern).unwrap();
            assert!(!exists, "{service} was created despite the bad configuration");
        }
    }
}
