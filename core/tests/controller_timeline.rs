//! The controller's behaviour, as a specification: each test drives the
//! tick core through scripted states (receive times in nanoseconds, no
//! clock, no IPC) and checks the answer and the counters. Each test is one
//! row of the controller's behaviour table in docs/wire.md (C-rows).

use balbot_core::control::screen::Screening;
use balbot_core::control::tick::{ControllerEvent, ControllerRules, ControllerTick};
use balbot_core::control::Controller;
use balbot_model::Scenario;
use balbot_wire::{motion_mode, state_flags as sf, torque_flags as tf, MotionCommand, StateSample};

const PERIOD: u64 = 1_000_000;
const PLANT: u128 = 1;
const COMMANDER: u128 = 2;

fn core(scenario: &str) -> ControllerTick {
    let scenario = Scenario::load(scenario).unwrap();
    ControllerTick::new(ControllerRules::DEFAULT, Controller::for_scenario(&scenario).unwrap().unwrap())
}

/// State `seq` of an upright robot at rest, published at its plant time.
fn state(seq: u64) -> StateSample {
    StateSample {
        seq,
        plant_time_ns: seq * PERIOD,
        publish_time_ns: seq * PERIOD,
        period_ns: PERIOD,
        applied_seq: balbot_wire::NO_COMMAND,
        ..StateSample::default()
    }
}

fn serve(c: &mut ControllerTick, s: &StateSample) -> Option<balbot_core::control::tick::Answer> {
    c.on_state(s.publish_time_ns + 10_000, PLANT, s)
}

fn events(c: &mut ControllerTick) -> Vec<ControllerEvent> {
    let mut v = vec![];
    c.drain(|e| v.push(e));
    v
}

#[test]
fn c01_the_first_state_initialises_eta_r_and_says_so() {
    let mut c = core("balance-body");
    let a = serve(&mut c, &state(0)).unwrap();
    assert_eq!(a.screening, Screening::Accept);
    assert!(a.command.flags & tf::REINITIALISED != 0);
    assert_eq!((a.command.seq, a.command.receive_time_ns), (0, 10_000));
    let b = serve(&mut c, &state(1)).unwrap();
    assert_eq!(b.command.flags & tf::REINITIALISED, 0);
    assert_eq!(c.counters().reinitialisations, 1);
}

#[test]
fn c02_a_repeated_or_backwards_seq_is_not_answered() {
    let mut c = core("balance-body");
    serve(&mut c, &state(5)).unwrap();
    assert!(serve(&mut c, &state(5)).is_none());
    assert!(serve(&mut c, &state(3)).is_none());
    assert_eq!((c.counters().stale_states, c.counters().torques_published), (2, 1));
}

#[test]
fn c03_a_jump_in_seq_is_a_gap_unless_the_plant_says_skipped() {
    let mut c = core("balance-body");
    serve(&mut c, &state(0)).unwrap();
    serve(&mut c, &state(3)).unwrap();
    serve(&mut c, &StateSample { flags: sf::SKIPPED, ..state(7) }).unwrap();
    assert_eq!((c.counters().seq_gaps, c.counters().skipped_ticks), (2, 3));
}

#[test]
fn c04_a_non_finite_state_gets_zero_torque_and_input_rejected() {
    let mut c = core("balance-body");
    let mut s = state(0);
    s.q[5] = f64::NAN;
    let a = serve(&mut c, &s).unwrap();
    assert_eq!((a.screening, a.command.tau_nm), (Screening::NonFinite, [0.0, 0.0]));
    assert!(a.command.flags & tf::INPUT_REJECTED != 0);
    assert_eq!(c.counters().rejected_states, 1);
}

#[test]
fn c05_a_state_stamped_from_the_future_or_with_a_bad_period_is_rejected() {
    let mut c = core("balance-body");
    let s = StateSample { publish_time_ns: 10 * PERIOD, ..state(0) };
    let a = c.on_state(0, PLANT, &s).unwrap();
    assert_eq!(a.screening, Screening::FromFuture);
    let a = serve(&mut c, &StateSample { period_ns: 10, ..state(1) }).unwrap();
    assert_eq!(a.screening, Screening::BadPeriod);
    assert_eq!((c.counters().future_states, c.counters().bad_period_states), (1, 1));
}

#[test]
fn c06_a_fallen_robot_gets_zero_torque_stood_down_and_a_fresh_start() {
    let mut c = core("balance-body");
    serve(&mut c, &state(0)).unwrap();
    let mut s = state(1);
    s.q[5] = 1.6;
    let a = serve(&mut c, &s).unwrap();
    assert_eq!((a.screening, a.command.tau_nm), (Screening::Down, [0.0, 0.0]));
    assert!(a.command.flags & tf::STOOD_DOWN != 0);
    let b = serve(&mut c, &state(2)).unwrap();
    assert!(b.command.flags & tf::REINITIALISED != 0, "η_r restarts once the robot is up");
}

#[test]
fn c07_eta_r_is_reinitialised_on_every_safe_mode_state() {
    let mut c = core("balance-body");
    serve(&mut c, &state(0)).unwrap();
    for seq in 1..4 {
        let a = serve(&mut c, &StateSample { flags: sf::SAFE_MODE, ..state(seq) }).unwrap();
        assert!(a.command.flags & tf::REINITIALISED != 0, "state {seq}");
    }
    assert!(serve(&mut c, &state(4)).unwrap().command.flags & tf::REINITIALISED == 0);
    assert_eq!((c.counters().safe_mode_states, c.counters().reinitialisations), (3, 4));
}

#[test]
fn c08_a_new_plant_starts_a_new_session_its_seq_from_anywhere() {
    let mut c = core("balance-body");
    serve(&mut c, &state(100)).unwrap();
    let a = c.on_state(10_000, PLANT + 1, &state(0)).unwrap();
    assert!(a.command.flags & tf::REINITIALISED != 0);
    assert_eq!(c.counters().new_sessions, 1);
    assert_eq!(events(&mut c), vec![ControllerEvent::NewSession { count: 1 }]);
}

#[test]
fn c09_silence_past_the_outage_limit_is_an_outage_and_the_next_state_restarts_eta_r() {
    let mut c = core("balance-body");
    serve(&mut c, &state(0)).unwrap();
    let limit = c.outage_deadline_ns().unwrap();
    assert_eq!(limit, 10_000 + 20_000_000, "20 periods, at least 20 ms");
    c.on_silence(limit);
    assert!(!c.in_outage(), "at the limit exactly: not yet");
    c.on_silence(limit + 1);
    assert!(c.in_outage());
    assert_eq!(c.outage_deadline_ns(), None, "one outage at a time");
    let a = serve(&mut c, &state(30)).unwrap();
    assert!(a.command.flags & tf::REINITIALISED != 0);
    assert_eq!((c.counters().outages, c.counters().longest_outage_ns), (1, 30 * PERIOD));
}

/// A robot holding its place, `offset_m` off it after an outage of
/// `gap_ns`: the answer to its first state after, and a fresh controller's
/// answer to the same state (which takes that place as its spot).
fn after_outage(gap_ns: u64, offset_m: f64) -> ([f64; 2], [f64; 2]) {
    let mut c = core("hold-position-real");
    for k in 0..5 {
        serve(&mut c, &state(k)).unwrap();
    }
    c.on_silence(c.outage_deadline_ns().unwrap() + 1);
    assert!(c.in_outage());
    let back = 5 + gap_ns / PERIOD;
    let mut moved = state(back);
    moved.q[0] = offset_m;
    let a = serve(&mut c, &moved).unwrap();
    assert!(a.command.flags & tf::REINITIALISED != 0, "η_r restarts after any outage");
    let mut fresh = core("hold-position-real");
    (a.command.tau_nm, serve(&mut fresh, &moved).unwrap().command.tau_nm)
}

#[test]
fn c09b_after_a_short_outage_the_robot_keeps_its_spot_after_a_long_one_it_takes_a_new_one() {
    // 30 ms (a stalled host): 5 cm off its spot, it is driven back — the
    // answer differs from a fresh start's, which would hold where it is.
    let (kept, fresh) = after_outage(30 * PERIOD, 0.05);
    assert!((kept[0] - fresh[0]).abs() > 1e-6, "the spot is kept: {kept:?} vs a fresh start {fresh:?}");
    // 2 s (the plant was gone): the spot is where the robot is now.
    let (renewed, fresh) = after_outage(2_000 * PERIOD, 0.05);
    assert_eq!(renewed, fresh, "a new spot after a long outage");
}

#[test]
fn c10_lockstep_has_no_outage_however_long_the_silence() {
    let mut c = core("balance-body");
    serve(&mut c, &StateSample { flags: sf::LOCKSTEP, ..state(0) }).unwrap();
    assert_eq!(c.outage_deadline_ns(), None);
    c.on_silence(u64::MAX);
    assert!(!c.in_outage());
}

fn velocity(seq: u64, v: f64, publish_ns: u64) -> MotionCommand {
    MotionCommand { seq, mode: motion_mode::VELOCITY, v_m_s: v, publish_time_ns: publish_ns, ..Default::default() }
}

#[test]
fn c11_commands_are_taken_on_accepted_states_and_a_repeated_or_stale_one_is_rejected() {
    let mut c = core("hold-position-real");
    assert!(c.takes_commands());
    for command in [velocity(1, 0.1, 1000), velocity(1, 0.1, 1000), velocity(0, 0.1, 500)].iter() {
        c.on_command(COMMANDER, command);
    }
    c.on_state(10_000, PLANT, &state(0)).unwrap();
    assert_eq!((c.counters().commands_taken, c.counters().commands_rejected), (1, 2));
    let e = events(&mut c);
    assert!(matches!(e[0], ControllerEvent::CommandRejected { seq: 1, .. }), "{e:?}");
}

#[test]
fn c12_the_deadman_stops_the_robot_at_exactly_its_timeout_in_plant_time() {
    let mut c = core("hold-position-real");
    let timeout_ticks = (ControllerRules::DEFAULT.command_timeout_s * 1e9) as u64 / PERIOD;
    c.on_command(COMMANDER, &velocity(1, 0.1, 1000));
    c.on_state(10_000, PLANT, &state(0)).unwrap();
    for seq in 1..=timeout_ticks {
        c.on_state(seq * PERIOD + 10_000, PLANT, &state(seq)).unwrap();
    }
    assert_eq!(c.counters().deadman_stops, 0, "silent for exactly the timeout: not yet");
    let t = timeout_ticks + 1;
    c.on_state(t * PERIOD + 10_000, PLANT, &state(t)).unwrap();
    assert_eq!(c.counters().deadman_stops, 1);
    assert!(events(&mut c).iter().any(|e| matches!(e, ControllerEvent::Deadman { .. })));
}

#[test]
fn c13_only_finite_torques_leave_the_controller() {
    let mut c = core("balance-body");
    for seq in 0..50 {
        let mut s = state(seq);
        s.q[5] = if seq % 7 == 3 { f64::INFINITY } else { 0.01 * seq as f64 };
        let a = serve(&mut c, &s).unwrap();
        assert!(a.command.tau_nm.iter().all(|t| t.is_finite()), "state {seq}");
    }
}

#[test]
fn c14_after_the_operators_stop_its_commander_is_no_longer_obeyed_and_a_new_one_is() {
    let mut c = core("hold-position-real");
    c.on_command(COMMANDER, &velocity(1, 0.2, 1000));
    c.on_state(10_000, PLANT, &state(0)).unwrap();
    assert_eq!(c.counters().commands_taken, 1);
    c.request_stop(Some(COMMANDER));
    c.on_command(COMMANDER, &velocity(2, 0.2, PERIOD + 1000));
    c.on_state(PERIOD + 10_000, PLANT, &state(1)).unwrap();
    assert_eq!((c.counters().commands_taken, c.counters().operator_stops, c.revoked_commands()), (1, 1, 1));
    c.on_command(COMMANDER + 1, &velocity(3, 0.1, 2 * PERIOD + 1000));
    c.on_state(2 * PERIOD + 10_000, PLANT, &state(2)).unwrap();
    assert_eq!((c.counters().commands_taken, c.revoked_commands()), (2, 1), "a new commander drives again");
}

#[test]
fn c15_a_command_waits_through_a_rejected_state_for_an_accepted_one() {
    let mut c = core("hold-position-real");
    c.on_command(COMMANDER, &velocity(1, 0.1, 1000));
    let mut bad = state(0);
    bad.q[5] = f64::NAN;
    c.on_state(10_000, PLANT, &bad).unwrap();
    assert_eq!(c.counters().commands_taken, 0, "not taken on a rejected state");
    c.on_state(PERIOD + 10_000, PLANT, &state(1)).unwrap();
    assert_eq!(c.counters().commands_taken, 1, "taken at the next accepted one");
}

#[test]
fn c16_an_intruders_states_are_counted_told_once_per_intrusion_and_change_nothing() {
    let mut c = core("balance-body");
    let first = serve(&mut c, &state(0)).unwrap();
    events(&mut c);
    for _ in 0..60 {
        c.on_intruder(4321);
    }
    let told: Vec<_> = events(&mut c);
    assert_eq!(told, [ControllerEvent::Intruder { pid: 4321 }], "told once for 60 states");
    assert_eq!(c.intruder_states(), 60);
    assert_eq!(c.counters().states_received, 1, "an intruder's state is no state of the session");
    // The paired plant again: the law goes on as if nothing came between.
    let mut clean = core("balance-body");
    serve(&mut clean, &state(0)).unwrap();
    let (a, b) = (serve(&mut c, &state(1)).unwrap(), serve(&mut clean, &state(1)).unwrap());
    assert_eq!(a.command.tau_nm, b.command.tau_nm);
    assert!(first.command.tau_nm.iter().all(|t| t.is_finite()));
    // A second intrusion is told again.
    events(&mut c);
    c.on_intruder(99);
    assert_eq!(events(&mut c), [ControllerEvent::Intruder { pid: 99 }]);
}
