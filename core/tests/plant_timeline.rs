//! The plant's behaviour, as a specification: each test drives the tick
//! core through a scripted timeline (nanosecond times, no clock, no IPC) and
//! checks what the next state says (flags, `applied_seq`, delivered torque),
//! what the drives get and what is counted. Each test is one row of the
//! behaviour table in docs/wire.md; the row's number is in the test's name.

use balbot_core::plant::log::PlantEvent;
use balbot_core::plant::tick::{Output, PlantTick, StateHeader, TickConfig, Wait};
use balbot_core::plant::watchdog::{Resume, WatchdogConfig};
use balbot_core::plant::Applied;
use balbot_model::{ApplyMode, RobotState};
use balbot_wire::{state_flags as sf, torque_flags, TorqueCommand, FUTURE_TOLERANCE_NS, NO_COMMAND};
use nalgebra::Vector2;

const PERIOD: u64 = 1_000_000;
const DEADLINE: u64 = 500_000;
const MARGIN: u64 = 20_000;
const LIMIT_NM: f64 = 1.0;

fn config(apply: ApplyMode, ticks: u64) -> TickConfig {
    TickConfig {
        period_ns: PERIOD,
        ticks: Some(ticks),
        apply,
        deadline_ns: DEADLINE,
        apply_margin_ns: MARGIN,
        lockstep: false,
        fall_limit_rad: std::f64::consts::FRAC_PI_2,
        watchdog: WatchdogConfig::default(),
        command_limit_nm: Some(LIMIT_NM),
    }
}

/// An answer to `seq` with torque `tau` on both wheels, published at `at_ns`.
fn answer(seq: u64, tau: f64, at_ns: u64) -> TorqueCommand {
    TorqueCommand { seq, tau_nm: [tau, tau], publish_time_ns: at_ns, receive_time_ns: at_ns, ..Default::default() }
}

/// One tick as the script has it: how late the plant wakes, and the answer
/// to this tick's state (its torque and delay after the publish), if any.
#[derive(Clone, Copy)]
struct Step {
    wake_late_ns: u64,
    answer: Option<(f64, u64)>,
}

fn on_time(tau: f64) -> Step {
    Step { wake_late_ns: 0, answer: Some((tau, 100_000)) }
}

fn silent() -> Step {
    Step { wake_late_ns: 0, answer: None }
}

/// A driver with a scripted clock, keeping what each tick said and did.
struct Script {
    core: PlantTick,
    state: RobotState,
    headers: Vec<StateHeader>,
    commands: Vec<(u64, Vector2<f64>)>,
    outputs: Vec<Output>,
}

impl Script {
    fn new(cfg: TickConfig) -> Self {
        let mut core = PlantTick::new(cfg);
        core.start(0);
        Self { core, state: RobotState::default(), headers: vec![], commands: vec![], outputs: vec![] }
    }

    fn keep(&mut self) {
        let out = &mut self.outputs;
        self.core.drain(|o| out.push(o));
    }

    /// Run one tick of the script; the answer goes to the core when it
    /// comes, the decision when the core settles (as a driver does).
    fn step(&mut self, s: Step) -> u64 {
        let now = self.core.next_tick_ns() + s.wake_late_ns;
        let tick = self.core.tick_due(now, false);
        assert_eq!(self.core.wait(now, false), Wait::Settled, "next-tick: the previous deadline has passed");
        let header = self.core.state_read(&self.state, &self.state);
        self.headers.push(header);
        self.core.published(now);
        let answer_at = s.answer.map(|(_, delay)| now + delay);
        if let Some((tau, _)) = s.answer {
            let at = answer_at.unwrap_or(now);
            self.core.on_torque(at, &answer(tick.seq, tau, at));
        }
        // Same-tick: the plant settles when the answer is in or at the deadline.
        let settle = match self.core.wait(now, false) {
            Wait::Until(d) => d,
            _ => answer_at.unwrap_or(now).max(now),
        };
        let decision = self.core.decide(settle);
        self.commands.push((decision.seq, decision.command_nm));
        self.core.applied(&Applied { tau_nm: decision.command_nm, saturated: false });
        self.keep();
        tick.seq
    }

    /// Wake on time for the next tick and publish its state; returns the time.
    fn publish(&mut self) -> u64 {
        let now = self.core.next_tick_ns();
        self.core.tick_due(now, false);
        self.core.state_read(&self.state, &self.state);
        self.core.published(now);
        now
    }

    fn run(&mut self, steps: &[Step]) {
        for s in steps {
            self.step(*s);
        }
    }

    /// The header of the state published at tick `seq`.
    fn header(&self, seq: u64) -> StateHeader {
        *self.headers.iter().find(|h| h.seq == seq).expect("tick was run")
    }

    fn events(&self) -> Vec<PlantEvent> {
        self.outputs.iter().filter_map(|o| if let Output::Event(e) = o { Some(*e) } else { None }).collect()
    }
}

fn has(h: &StateHeader, flag: u32) -> bool {
    h.flags & flag != 0
}

// --- same-tick deadlines ---------------------------------------------------

#[test]
fn row01_an_answer_published_1_ns_before_its_deadline_is_applied_at_its_own_tick() {
    let mut s = Script::new(config(ApplyMode::SameTick, 5));
    s.step(on_time(0.1));
    s.step(Step { wake_late_ns: 0, answer: Some((0.2, DEADLINE - 1)) });
    assert_eq!(s.commands[1], (1, Vector2::repeat(0.2)));
    s.step(silent());
    let h = s.header(2);
    assert!(!has(&h, sf::DEADLINE_MISSED));
    assert_eq!((h.applied_seq, h.delivered_tau_nm), (1, [0.2, 0.2]));
    assert_eq!(s.core.counters().answered_in_time, 2);
}

#[test]
fn row02_an_answer_published_exactly_at_its_deadline_is_in_time() {
    let mut s = Script::new(config(ApplyMode::SameTick, 5));
    s.step(Step { wake_late_ns: 0, answer: Some((0.3, DEADLINE)) });
    assert_eq!(s.commands[0], (0, Vector2::repeat(0.3)));
    assert_eq!(s.core.counters().deadline_misses, 0);
}

#[test]
fn row03_an_answer_1_ns_after_its_deadline_is_late_and_the_previous_torque_is_held() {
    let mut s = Script::new(config(ApplyMode::SameTick, 5));
    s.step(on_time(0.1));
    s.step(Step { wake_late_ns: 0, answer: Some((0.2, DEADLINE + 1)) });
    s.step(on_time(0.3));
    assert_eq!(s.commands[1], (0, Vector2::repeat(0.1)), "held: the answer to state 0");
    let h = s.header(2);
    assert!(has(&h, sf::DEADLINE_MISSED), "state k + 1 says the answer to k missed");
    assert_eq!(h.applied_seq, 0, "holding after a miss, applied_seq names the held command");
    let c = s.core.counters();
    assert_eq!((c.deadline_misses, c.late_answers, c.first_miss_tick), (1, 1, Some(1)));
}

#[test]
fn row04_no_answer_is_a_miss_and_the_overshoot_is_measured_from_the_deadline() {
    let mut s = Script::new(config(ApplyMode::SameTick, 5));
    s.step(on_time(0.1));
    s.step(silent());
    assert!(s.outputs.contains(&Output::Overshoot(0)), "settled at the deadline exactly");
    assert_eq!(s.core.counters().deadline_misses, 1);
}

// --- the watchdog ----------------------------------------------------------

#[test]
fn row05_the_watchdog_trips_on_the_third_consecutive_miss() {
    let mut s = Script::new(config(ApplyMode::SameTick, 10));
    s.run(&[on_time(0.1), silent(), silent()]);
    assert!(!s.core.is_safe(), "two misses ride through");
    s.step(silent());
    assert!(s.core.is_safe());
    assert_eq!(s.commands[3], (NO_COMMAND, Vector2::zeros()), "safe torque (zero) at the third miss");
    s.step(silent());
    let h = s.header(4);
    assert!(has(&h, sf::SAFE_MODE) && has(&h, sf::DEADLINE_MISSED));
    assert_eq!(h.applied_seq, NO_COMMAND);
    assert_eq!(s.events()[1], PlantEvent::SafeModeEntered { tick: 3, last_valid_tick: Some(0) });
    let c = s.core.counters();
    assert_eq!((c.safe_mode_entries, c.first_safe_tick, c.longest_invalid_streak), (1, Some(3), 4));
}

#[test]
fn row06_the_watchdog_is_not_armed_before_the_first_valid_answer() {
    let mut s = Script::new(config(ApplyMode::SameTick, 10));
    s.run(&[silent(); 6]);
    assert!(!s.core.is_safe());
    assert_eq!(s.core.counters().deadline_misses, 6);
    assert_eq!(s.commands[5], (NO_COMMAND, Vector2::zeros()), "the drives hold zero before the first answer");
}

#[test]
fn row07_safe_mode_ends_after_three_good_answers_and_applies_the_third_only() {
    let mut s = Script::new(config(ApplyMode::SameTick, 12));
    s.run(&[on_time(0.1), silent(), silent(), silent()]);
    s.run(&[on_time(0.2), on_time(0.3)]);
    assert!(s.core.is_safe(), "good answers in the resume window are not applied");
    assert_eq!(s.commands[5], (NO_COMMAND, Vector2::zeros()));
    s.step(on_time(0.4));
    assert!(!s.core.is_safe());
    assert_eq!(s.commands[6], (6, Vector2::repeat(0.4)));
    assert!(has(&s.header(6), sf::SAFE_MODE), "states in the resume window say SAFE_MODE");
    s.step(on_time(0.5));
    assert!(!has(&s.header(7), sf::SAFE_MODE));
    assert_eq!(s.events()[2], PlantEvent::SafeModeLeft { tick: 6, first_valid_tick: 4 });
    let c = s.core.counters();
    assert_eq!((c.safe_mode_exits, c.safe_mode_ticks, c.last_resume_tick), (1, 3, Some(6)));
}

#[test]
fn row08_a_latched_watchdog_resumes_only_after_a_rearm_and_one_valid_answer() {
    let cfg = TickConfig {
        watchdog: WatchdogConfig { resume: Resume::Latched, ..WatchdogConfig::default() },
        ..config(ApplyMode::SameTick, 20)
    };
    let mut s = Script::new(cfg);
    s.run(&[on_time(0.1), silent(), silent(), silent()]);
    s.run(&[on_time(0.2); 5]);
    assert!(s.core.is_safe());
    s.core.request_rearm();
    s.step(on_time(0.3));
    assert!(!s.core.is_safe());
    assert_eq!(s.commands[9], (9, Vector2::repeat(0.3)));
}

// --- refused and clamped answers -------------------------------------------

#[test]
fn row09_a_non_finite_answer_is_refused_the_torque_held_and_it_is_no_miss() {
    let mut s = Script::new(config(ApplyMode::SameTick, 5));
    s.step(on_time(0.1));
    s.step(on_time(f64::NAN));
    s.step(on_time(0.2));
    assert_eq!(s.commands[1], (0, Vector2::repeat(0.1)));
    assert!(!has(&s.header(2), sf::DEADLINE_MISSED), "refused, not missed");
    let c = s.core.counters();
    assert_eq!((c.rejected_commands, c.deadline_misses, c.answered_in_time), (1, 0, 3));
}

#[test]
fn row10_refused_answers_count_toward_the_watchdog_once_it_is_armed() {
    let mut s = Script::new(config(ApplyMode::SameTick, 10));
    s.run(&[on_time(f64::NAN); 4]);
    assert!(!s.core.is_safe(), "refused before the watchdog arms: no safe mode");
    s.run(&[on_time(0.1), on_time(f64::NAN), on_time(f64::NAN), on_time(f64::NAN)]);
    assert!(s.core.is_safe(), "three refused in a row after a valid one");
    assert_eq!(s.core.counters().rejected_commands, 7);
}

#[test]
fn row11_an_answer_stamped_from_the_future_is_refused() {
    // A deadline beyond the tolerance, so the stamp is in time but a lie.
    let mut s = Script::new(TickConfig { deadline_ns: 2 * FUTURE_TOLERANCE_NS, ..config(ApplyMode::SameTick, 5) });
    s.step(on_time(0.1));
    let now = s.publish();
    let lie = TorqueCommand { publish_time_ns: now + FUTURE_TOLERANCE_NS + 2, ..answer(1, 0.5, now) };
    s.core.on_torque(now + 1, &lie);
    assert_eq!(s.core.decide(now + 1).seq, 0, "held");
    assert_eq!(s.core.counters().future_commands, 1);
}

#[test]
fn row12_a_torque_beyond_the_peak_is_clamped_and_the_next_state_says_saturated() {
    let mut s = Script::new(config(ApplyMode::SameTick, 5));
    s.step(on_time(5.0));
    assert_eq!(s.commands[0], (0, Vector2::repeat(LIMIT_NM)));
    s.step(silent());
    assert!(has(&s.header(1), sf::SATURATED));
    s.step(silent());
    assert!(!has(&s.header(2), sf::SATURATED), "a held clamped torque is not flagged again");
    assert_eq!(s.core.counters().clamped_commands, 1);
}

#[test]
fn row13_a_command_the_controller_flagged_is_applied_and_counted() {
    let mut s = Script::new(config(ApplyMode::SameTick, 5));
    let now = s.publish();
    s.core.on_torque(now + 10, &TorqueCommand { flags: torque_flags::STOOD_DOWN, ..answer(0, 0.0, now + 10) });
    assert_eq!(s.core.decide(now + 10).seq, 0);
    assert_eq!(s.core.counters().flagged_commands, 1);
}

// --- which answers count ---------------------------------------------------

#[test]
fn row14_answers_to_older_states_are_late_to_unpublished_ones_foreign_repeats_duplicates() {
    let mut s = Script::new(config(ApplyMode::SameTick, 5));
    s.run(&[on_time(0.1), on_time(0.2)]);
    let now = s.publish();
    s.core.on_torque(now + 1, &answer(0, 9.0, now + 1));
    s.core.on_torque(now + 2, &answer(7, 9.0, now + 2));
    s.core.on_torque(now + 3, &answer(2, 0.3, now + 3));
    s.core.on_torque(now + 4, &answer(2, 0.9, now + 4));
    assert_eq!(s.core.decide(now + 4), balbot_core::plant::tick::Decision { command_nm: Vector2::repeat(0.3), seq: 2 });
    let c = s.core.counters();
    assert_eq!((c.late_answers, c.foreign_answers, c.duplicate_answers), (1, 1, 1));
}

#[test]
fn row15_an_answer_after_its_tick_was_decided_is_late() {
    let mut s = Script::new(config(ApplyMode::SameTick, 5));
    s.run(&[on_time(0.1), silent()]);
    let late = s.core.next_tick_ns() - 1;
    s.core.on_torque(late, &answer(1, 0.2, late));
    assert_eq!(s.core.counters().late_answers, 1);
}

#[test]
fn row16_states_never_answered_are_seq_gaps_late_answers_are_not() {
    let mut s = Script::new(config(ApplyMode::SameTick, 3));
    s.run(&[on_time(0.1), silent(), Step { wake_late_ns: 0, answer: Some((0.1, DEADLINE + 5)) }, on_time(0.1)]);
    assert!(s.core.is_done());
    s.core.finish(s.core.next_tick_ns());
    assert!(s.core.answers_outstanding());
    s.core.close();
    let c = s.core.counters();
    assert_eq!((c.states_published, c.answered_in_time, c.late_answers, c.seq_gaps), (4, 2, 1, 1));
}

// --- overruns ----------------------------------------------------------------

#[test]
fn row17_a_wake_up_three_periods_late_skips_three_ticks_and_says_skipped() {
    let mut s = Script::new(config(ApplyMode::SameTick, 20));
    s.run(&[on_time(0.1), on_time(0.1)]);
    let seq = s.step(Step { wake_late_ns: 3 * PERIOD + 10, answer: Some((0.1, 1000)) });
    assert_eq!(seq, 5, "ticks 2, 3, 4 were not run");
    let h = s.header(5);
    assert!(has(&h, sf::SKIPPED));
    assert_eq!(h.plant_time_ns, 5 * PERIOD);
    assert!(s.events().contains(&PlantEvent::Overrun { tick: 5, skipped: 3 }));
    assert!(s.outputs.contains(&Output::Jitter(10)), "jitter from the skipped-to tick");
    let c = s.core.counters();
    assert_eq!((c.overruns, c.skipped_ticks, c.deadline_misses), (1, 3, 0));
}

#[test]
fn row18_a_wake_up_less_than_a_period_late_skips_nothing() {
    let mut s = Script::new(config(ApplyMode::SameTick, 5));
    let seq = s.step(Step { wake_late_ns: PERIOD - 1, answer: None });
    assert_eq!(seq, 0);
    assert_eq!(s.core.counters().overruns, 0);
    assert!(s.outputs.contains(&Output::Jitter(PERIOD - 1)));
}

#[test]
fn row19_an_overrun_never_skips_past_the_final_tick() {
    let mut s = Script::new(config(ApplyMode::SameTick, 3));
    s.step(on_time(0.1));
    let seq = s.step(Step { wake_late_ns: 10 * PERIOD, answer: Some((0.1, 1000)) });
    assert_eq!(seq, 3);
    assert!(has(&s.header(3), sf::FINAL));
    assert!(s.core.is_done());
    assert_eq!(s.core.counters().skipped_ticks, 2);
}

// --- next-tick pairing -------------------------------------------------------

#[test]
fn row20_next_tick_applies_the_answer_to_state_k_at_tick_k_plus_1() {
    let mut s = Script::new(config(ApplyMode::NextTick, 5));
    s.run(&[on_time(0.1), on_time(0.2), on_time(0.3)]);
    assert_eq!(s.commands[0], (NO_COMMAND, Vector2::zeros()), "before the first answer the drives hold zero");
    assert_eq!(s.commands[1], (0, Vector2::repeat(0.1)));
    assert_eq!(s.commands[2], (1, Vector2::repeat(0.2)));
    let h = s.header(2);
    assert_eq!((h.applied_seq, h.delivered_tau_nm), (0, [0.1, 0.1]), "state k reports what ran over k-1..k");
}

#[test]
fn row21_next_tick_an_answer_is_due_by_the_next_tick_less_the_margin() {
    let mut s = Script::new(config(ApplyMode::NextTick, 5));
    s.step(Step { wake_late_ns: 0, answer: Some((0.1, PERIOD - MARGIN)) });
    s.step(Step { wake_late_ns: 0, answer: Some((0.2, PERIOD - MARGIN + 1)) });
    s.step(silent());
    assert_eq!(s.commands[1], (0, Vector2::repeat(0.1)), "published exactly at the deadline: in time");
    assert_eq!(s.commands[2], (0, Vector2::repeat(0.1)), "1 ns past it: late, held");
    assert!(has(&s.header(2), sf::DEADLINE_MISSED), "the state of the tick that judged it says so");
    assert!(!has(&s.header(1), sf::DEADLINE_MISSED));
    assert_eq!(s.core.counters().late_answers, 1);
}

#[test]
fn row22_next_tick_an_answer_in_time_before_an_overrun_is_applied_after_the_skip() {
    let mut s = Script::new(config(ApplyMode::NextTick, 20));
    s.run(&[on_time(0.1), on_time(0.2)]);
    let seq = s.step(Step { wake_late_ns: 2 * PERIOD + 5, answer: Some((0.3, 1000)) });
    assert_eq!(seq, 4);
    assert_eq!(s.commands[2], (1, Vector2::repeat(0.2)), "the answer to state 1, judged at tick 4");
    let h = s.header(4);
    assert!(has(&h, sf::SKIPPED) && !has(&h, sf::DEADLINE_MISSED));
    s.step(on_time(0.4));
    assert_eq!(s.commands[3], (4, Vector2::repeat(0.3)));
}

#[test]
fn row23_next_tick_the_final_answer_is_counted_and_recorded_never_applied() {
    let mut s = Script::new(config(ApplyMode::NextTick, 2));
    s.run(&[on_time(0.1), on_time(0.2), on_time(0.3)]);
    assert!(s.core.is_done());
    let rows_before = s.outputs.iter().filter(|o| matches!(o, Output::Row(_))).count();
    assert_eq!(rows_before, 2, "the final row waits for its answer's trace");
    s.core.finish(s.core.next_tick_ns());
    s.keep();
    let rows: Vec<_> = s.outputs.iter().filter_map(|o| if let Output::Row(r) = o { Some(*r) } else { None }).collect();
    assert_eq!(rows.len(), 3);
    assert_eq!(rows[2].tau_nm, Vector2::repeat(0.2), "the final tick ran the answer to state 1");
    assert!(rows[2].trace.is_some(), "with its own answer's trace");
    assert_eq!(s.core.counters().answered_in_time, 3);
}

#[test]
fn row24_next_tick_a_missing_answer_waits_only_at_the_start_of_the_next_tick() {
    let mut s = Script::new(config(ApplyMode::NextTick, 5));
    let now = s.publish();
    assert_eq!(s.core.wait(now, false), Wait::Settled, "no wait after the publish: the answer is for the next tick");
}

// --- same-tick wait ----------------------------------------------------------

#[test]
fn row25_same_tick_the_plant_waits_for_the_answer_until_the_deadline() {
    let mut s = Script::new(config(ApplyMode::SameTick, 5));
    let now = s.publish();
    assert_eq!(s.core.wait(now, false), Wait::Until(now + DEADLINE));
    assert_eq!(s.core.wait(now + DEADLINE, false), Wait::Settled);
    s.core.on_torque(now + 5, &answer(0, 0.1, now + 5));
    assert_eq!(s.core.wait(now + 6, false), Wait::Settled);
}

// --- lockstep ----------------------------------------------------------------

#[test]
fn row26_lockstep_waits_for_every_answer_and_never_skips() {
    let mut s = Script::new(TickConfig { lockstep: true, ..config(ApplyMode::SameTick, 5) });
    let now = s.core.next_tick_ns() + 50 * PERIOD;
    let tick = s.core.tick_due(now, false);
    assert_eq!(tick.seq, 0, "no clock: no overrun");
    let h = s.core.state_read(&RobotState::default(), &RobotState::default());
    assert!(has(&h, sf::LOCKSTEP));
    s.core.published(now);
    assert_eq!(s.core.wait(now + 10 * PERIOD, false), Wait::Indefinitely);
    s.core.on_torque(now + 10 * PERIOD, &answer(0, 0.1, now + 10 * PERIOD));
    assert_eq!(s.core.decide(now + 10 * PERIOD).seq, 0, "in time, however late");
}

#[test]
fn row27_a_stop_ends_a_lockstep_wait_as_a_miss_and_makes_the_next_tick_final() {
    let mut s = Script::new(TickConfig { lockstep: true, ticks: None, ..config(ApplyMode::SameTick, 0) });
    let now = s.publish();
    assert_eq!(s.core.wait(now, true), Wait::Settled);
    s.core.decide(now);
    s.core.applied(&Applied::default());
    let tick = s.core.tick_due(now + PERIOD, true);
    assert!(tick.is_final);
    let h = s.core.state_read(&RobotState::default(), &RobotState::default());
    assert!(has(&h, sf::FINAL) && has(&h, sf::DEADLINE_MISSED));
    assert!(s.core.counters().stopped_by_signal);
}

// --- what a state says -------------------------------------------------------

#[test]
fn row28_fallen_is_said_and_counted_when_alpha_is_beyond_the_fall_limit() {
    let mut s = Script::new(config(ApplyMode::SameTick, 5));
    s.state.q[5] = -1.6;
    s.step(on_time(0.1));
    assert!(has(&s.header(0), sf::FALLEN));
    s.state.q[5] = 1.5;
    s.step(on_time(0.1));
    assert!(!has(&s.header(1), sf::FALLEN));
    assert_eq!(s.core.counters().fallen_ticks, 1);
}

#[test]
fn row29_a_drive_that_limited_the_torque_makes_the_next_state_say_saturated() {
    let mut s = Script::new(config(ApplyMode::SameTick, 5));
    let now = s.publish();
    s.core.decide(now + DEADLINE);
    s.core.applied(&Applied { tau_nm: Vector2::zeros(), saturated: true });
    s.core.tick_due(now + PERIOD, false);
    let h = s.core.state_read(&s.state, &s.state);
    assert!(has(&h, sf::SATURATED));
    assert_eq!(s.core.counters().saturated_ticks, 1);
}

#[test]
fn row30_the_final_state_says_final_and_plant_time_is_seq_times_period() {
    let mut s = Script::new(config(ApplyMode::SameTick, 2));
    s.run(&[on_time(0.1), on_time(0.1), on_time(0.1)]);
    assert!(!has(&s.header(1), sf::FINAL));
    let h = s.header(2);
    assert!(has(&h, sf::FINAL));
    assert_eq!((h.plant_time_ns, h.period_ns), (2 * PERIOD, PERIOD));
    assert!(s.core.is_done());
}

#[test]
fn row31_the_round_trip_is_publish_to_taken_same_tick_and_publish_to_published_next_tick() {
    let mut s = Script::new(config(ApplyMode::SameTick, 3));
    s.step(Step { wake_late_ns: 0, answer: Some((0.1, 123_000)) });
    assert!(s.outputs.contains(&Output::RoundTrip(123_000)));
    let mut n = Script::new(config(ApplyMode::NextTick, 3));
    let now = n.publish();
    n.core.on_torque(now + 700_000, &answer(0, 0.1, now + 70_000));
    n.core.decide(now);
    n.core.applied(&Applied::default());
    n.step(silent());
    assert!(n.outputs.contains(&Output::RoundTrip(70_000)), "the controller's publish stamp counts");
}

#[test]
fn row32_the_clock_starts_one_period_after_it_is_started() {
    let mut core = PlantTick::new(config(ApplyMode::SameTick, 3));
    assert_eq!(core.start(7), 7 + PERIOD);
    assert_eq!(core.next_tick_ns(), 7 + PERIOD);
    let mut out = vec![];
    core.drain(|o| out.push(o));
    assert_eq!(out, vec![Output::Event(PlantEvent::ClockStarted { clock_start_ns: 7 + PERIOD })]);
}

#[test]
fn row33_an_intruders_samples_count_but_never_answer_nor_resume_safe_mode() {
    let mut s = Script::new(config(ApplyMode::SameTick, 20));
    s.step(on_time(0.1));
    for _ in 0..3 {
        s.step(silent());
    }
    assert!(s.core.is_safe(), "three misses: safe");
    // The intruder answers every state; the driver hands its samples over as such.
    for _ in 0..5 {
        let now = s.publish();
        s.core.on_intruder(4242);
        s.core.on_intruder(4242);
        let decision = s.core.decide(now + DEADLINE);
        s.core.applied(&Applied { tau_nm: decision.command_nm, saturated: false });
        s.keep();
        assert_eq!(decision.command_nm, Vector2::zeros(), "nothing of the intruder's is applied");
    }
    assert!(s.core.is_safe(), "an intruder's answers never count toward resume");
    assert_eq!(s.core.counters().intruder_torques, 10);
    let intrusions: Vec<_> = s.events().into_iter().filter(|e| matches!(e, PlantEvent::Intruder { .. })).collect();
    assert_eq!(intrusions, vec![PlantEvent::Intruder { tick: 4, pid: 4242 }], "one event per intrusion");
    // The paired controller answers again: resume after three, and a later intrusion is a new event.
    for _ in 0..3 {
        s.step(on_time(0.2));
    }
    assert!(!s.core.is_safe());
    s.core.on_intruder(7);
    s.keep();
    assert_eq!(s.events().iter().filter(|e| matches!(e, PlantEvent::Intruder { .. })).count(), 2);
}
