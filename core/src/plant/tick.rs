//! The plant's rules as one pure state machine: which answer pairs with
//! which state, when an answer is late, what an overrun skips, when the
//! watchdog trips and when safe mode ends, which torques are refused or
//! clamped, what the next state's flags say, and every counter. No clock,
//! no IPC, no threads, no allocation: time is an argument (ros2_control's
//! `update(time, period)`), so the real-time process, lockstep, `balbot sim`
//! and a recorded timeline drive the very same rules.
//!
//! A driver calls, per tick, in this order:
//!
//! 1. [`PlantTick::tick_due`] when it woke for [`PlantTick::next_tick_ns`];
//! 2. [`PlantTick::wait`] until it says [`Wait::Settled`], feeding every
//!    torque sample it takes to [`PlantTick::on_torque`] (next-tick: the
//!    previous state's answer);
//! 3. [`PlantTick::state_read`] with the backend's state: the header of the
//!    state to publish, then [`PlantTick::published`];
//! 4. [`PlantTick::wait`] again (same-tick: this state's answer), then
//!    [`PlantTick::decide`]: the torque for the drives;
//! 5. [`PlantTick::applied`] with what the drives delivered.
//!
//! After the final tick ([`PlantTick::is_done`]), [`PlantTick::wait`] and
//! [`PlantTick::finish`] collect the last answer, and [`PlantTick::close`]
//! the counts. What the driver should record or measure comes out of
//! [`PlantTick::drain`] after each call.

use crate::outbox::Outbox;
use crate::plant::command::{judge, Verdict};
use crate::plant::counters::PlantCounters;
use crate::plant::log::{PlantEvent, TickRecord};
use crate::plant::trace::ControlTrace;
use crate::plant::watchdog::{Transition, Watchdog, WatchdogConfig};
use crate::plant::Applied;
use balbot_model::{ApplyMode, RobotState};
use balbot_wire::{plant_time_ns, state_flags, torque_flags, StateSample, TorqueCommand, NO_COMMAND};
use nalgebra::Vector2;

/// The rules' settings: the scenario's, passed down once.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct TickConfig {
    pub period_ns: u64,
    /// Ticks after tick 0; the run publishes states 0..=ticks (the last one
    /// FINAL). None: until stopped.
    pub ticks: Option<u64>,
    pub apply: ApplyMode,
    /// `same-tick`: the answer is due this long after the tick's scheduled start [ns].
    pub deadline_ns: u64,
    /// `next-tick`: the answer is due this long before the next tick [ns].
    pub apply_margin_ns: u64,
    /// Every answer awaited, no deadline, no overrun: as fast as both sides go.
    pub lockstep: bool,
    /// |α| beyond which the robot counts as fallen [rad].
    pub fall_limit_rad: f64,
    pub watchdog: WatchdogConfig,
    /// Commands beyond ±this are clamped to it, as a drive does [N·m].
    pub command_limit_nm: Option<f64>,
}

/// `same-tick`: the answer is due this share of the period after the
/// tick, unless told otherwise.
pub const DEFAULT_DEADLINE_FRAC: f64 = 0.5;
/// `next-tick`: the answer to state k must be in by tick k + 1 less this
/// margin, unless told otherwise (capped at a twentieth of the period) [ns].
/// It leaves the plant time to take the sample before the tick it applies at.
pub const DEFAULT_APPLY_MARGIN_NS: u64 = 20_000;

impl TickConfig {
    /// The scenario's rules with every default: what `balbot sim` runs and
    /// a plant launched without options.
    pub fn for_scenario(scenario: &balbot_model::Scenario, lockstep: bool) -> Self {
        let period_ns = scenario.period_ns();
        Self {
            period_ns,
            ticks: scenario.ticks(),
            apply: scenario.apply(),
            deadline_ns: (period_ns as f64 * DEFAULT_DEADLINE_FRAC) as u64,
            apply_margin_ns: DEFAULT_APPLY_MARGIN_NS.min(period_ns / 20),
            lockstep,
            fall_limit_rad: balbot_model::DEFAULT_FALL_LIMIT_RAD,
            watchdog: WatchdogConfig::default(),
            command_limit_nm: scenario.command_limit_nm(),
        }
    }

    /// When the answer to the state of the tick scheduled at `scheduled_ns`
    /// must have been published.
    pub fn answer_deadline_ns(&self, scheduled_ns: u64) -> u64 {
        match self.apply {
            ApplyMode::SameTick => scheduled_ns + self.deadline_ns,
            ApplyMode::NextTick => scheduled_ns + self.period_ns - self.apply_margin_ns.min(self.period_ns),
        }
    }
}

/// What the driver does about the answer the rules wait for.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Wait {
    /// Go on: answered, past its deadline, or nothing awaited now.
    Settled,
    /// Take torque samples until this time [ns], then ask again.
    Until(u64),
    /// Lockstep: take torque samples until the answer comes.
    Indefinitely,
}

/// The tick a wake-up runs.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct TickStart {
    pub seq: u64,
    pub scheduled_ns: u64,
    pub is_final: bool,
}

/// Everything of a state sample but what the backend measured and when it
/// went out.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StateHeader {
    pub seq: u64,
    pub plant_time_ns: u64,
    pub period_ns: u64,
    pub flags: u32,
    pub applied_seq: u64,
    pub delivered_tau_nm: [f64; 2],
}

impl StateHeader {
    /// The sample to publish: this header, the state, its publish time and
    /// the drives' status word.
    pub fn sample(&self, state: &RobotState, publish_time_ns: u64, drive_status: u32) -> StateSample {
        StateSample {
            seq: self.seq,
            plant_time_ns: self.plant_time_ns,
            publish_time_ns,
            q: state.q.into(),
            eta: state.eta.into(),
            alpha_dot: state.alpha_dot,
            period_ns: self.period_ns,
            applied_seq: self.applied_seq,
            delivered_tau_nm: self.delivered_tau_nm,
            flags: self.flags,
            drive_status,
        }
    }
}

/// What the drives get for the coming period.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Decision {
    pub command_nm: Vector2<f64>,
    /// The seq of the state whose answer it is; [`NO_COMMAND`] for the
    /// drives' own torque (zero before the first answer, safe torque).
    pub seq: u64,
}

impl Default for Decision {
    fn default() -> Self {
        Self { command_nm: Vector2::zeros(), seq: NO_COMMAND }
    }
}

/// What the driver records or measures.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Output {
    /// A tick's row for `trajectory.csv` (next-tick: one tick late, with
    /// its answer's trace).
    Row(TickRecord),
    Event(PlantEvent),
    /// Wake-up − the tick's scheduled start [ns].
    Jitter(u64),
    /// State publish → answer (same-tick: taken by the plant; next-tick:
    /// published by the controller) [ns].
    RoundTrip(u64),
    /// When the plant settled an unanswered deadline − the deadline [ns].
    Overshoot(u64),
}

/// Outputs one call can produce, with room to spare (at most four do).
const OUTBOX: usize = 8;

/// The answer to a published state, being collected.
#[derive(Debug, Clone, Copy)]
struct Awaited {
    seq: u64,
    publish_ns: u64,
    /// None in lockstep.
    deadline_ns: Option<u64>,
    answer: Option<(TorqueCommand, u64)>,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Phase {
    /// Before the clock started, or between two ticks.
    Between,
    /// Woke for a tick, its state not yet read.
    Due,
    /// This tick's state is out.
    Published,
    /// The drives have their torque; `applied` is next.
    Decided,
    /// The final tick was applied.
    Done,
}

/// The plant's rules. See the module docs for the calling order.
#[derive(Debug, Clone)]
pub struct PlantTick {
    cfg: TickConfig,
    counters: PlantCounters,
    phase: Phase,
    start_ns: u64,
    seq: u64,
    now_ns: u64,
    final_seq: Option<u64>,
    last_published: Option<u64>,
    held_tau: Vector2<f64>,
    held_seq: u64,
    /// What the drives did over the period that ends at the next tick.
    last_applied: (u64, Vector2<f64>),
    /// Flags the next state carries (decided or applied since the last one).
    next_flags: u32,
    watchdog: Watchdog,
    invalid_streak: u64,
    last_valid_tick: Option<u64>,
    awaited: Option<Awaited>,
    decision: Decision,
    trace: Option<ControlTrace>,
    measured: RobotState,
    recorded: RobotState,
    /// next-tick: the previous tick's row, waiting for its answer's trace.
    pending_row: Option<TickRecord>,
    /// Intruder samples came since the last valid answer.
    intrusion: bool,
    outbox: Outbox<Output, OUTBOX>,
}

impl PlantTick {
    pub fn new(cfg: TickConfig) -> Self {
        Self {
            cfg,
            counters: PlantCounters::default(),
            phase: Phase::Between,
            start_ns: 0,
            seq: 0,
            now_ns: 0,
            final_seq: cfg.ticks,
            last_published: None,
            held_tau: Vector2::zeros(),
            held_seq: NO_COMMAND,
            last_applied: (NO_COMMAND, Vector2::zeros()),
            next_flags: 0,
            watchdog: Watchdog::new(cfg.watchdog),
            invalid_streak: 0,
            last_valid_tick: None,
            awaited: None,
            decision: Decision::default(),
            trace: None,
            measured: RobotState::default(),
            recorded: RobotState::default(),
            pending_row: None,
            intrusion: false,
            outbox: Outbox::new(Output::Jitter(0)),
        }
    }

    pub fn config(&self) -> &TickConfig {
        &self.cfg
    }

    pub fn counters(&self) -> &PlantCounters {
        &self.counters
    }

    /// Whether the watchdog holds the drives in safe mode.
    pub fn is_safe(&self) -> bool {
        self.watchdog.is_safe()
    }

    /// Start the clock: tick 0 is scheduled one period after `now_ns`
    /// (the controller is connected and warm). Returns tick 0's time.
    pub fn start(&mut self, now_ns: u64) -> u64 {
        self.start_ns = now_ns + self.cfg.period_ns;
        self.emit(Output::Event(PlantEvent::ClockStarted { clock_start_ns: self.start_ns }));
        self.start_ns
    }

    /// When the next tick is scheduled (after the final one: when it would
    /// be, the final answer's last chance in next-tick mode) [ns].
    pub fn next_tick_ns(&self) -> u64 {
        let seq = if self.phase == Phase::Done { self.seq + 1 } else { self.seq };
        self.start_ns + seq * self.cfg.period_ns
    }

    /// The driver woke at `now_ns` for the next tick; `stop` makes this
    /// tick the last one. One or more whole periods late (not in lockstep),
    /// the missed ticks are skipped — never past the final one — and the
    /// next state says SKIPPED.
    pub fn tick_due(&mut self, now_ns: u64, stop: bool) -> TickStart {
        if stop && !self.is_final(self.seq) {
            self.final_seq = Some(self.seq);
            self.counters.stopped_by_signal = true;
        }
        let period = self.cfg.period_ns;
        let mut scheduled = self.next_tick_ns();
        if !self.cfg.lockstep {
            let late = now_ns.saturating_sub(scheduled) / period;
            let skip = match self.final_seq {
                Some(f) => late.min(f.saturating_sub(self.seq)),
                None => late,
            };
            if skip > 0 {
                self.counters.overruns += 1;
                self.counters.skipped_ticks += skip;
                self.next_flags |= state_flags::SKIPPED;
                self.seq += skip;
                scheduled = self.next_tick_ns();
                self.emit(Output::Event(PlantEvent::Overrun { tick: self.seq, skipped: skip }));
            }
            self.emit(Output::Jitter(now_ns.saturating_sub(scheduled)));
        }
        self.now_ns = now_ns;
        self.phase = Phase::Due;
        TickStart { seq: self.seq, scheduled_ns: scheduled, is_final: self.is_final(self.seq) }
    }

    /// What to do about the awaited answer at `now_ns`: in same-tick mode
    /// this tick's (after its state is out), in next-tick mode the previous
    /// tick's (before this tick's state is read). `stop` ends a lockstep
    /// wait on any tick but the final one.
    pub fn wait(&self, now_ns: u64, stop: bool) -> Wait {
        let waits_now = match self.cfg.apply {
            ApplyMode::SameTick => self.phase == Phase::Published,
            ApplyMode::NextTick => matches!(self.phase, Phase::Due | Phase::Done),
        };
        let Some(a) = self.awaited.filter(|a| waits_now && a.answer.is_none()) else {
            return Wait::Settled;
        };
        match a.deadline_ns {
            Some(d) if now_ns >= d => Wait::Settled,
            Some(d) => Wait::Until(d),
            None if stop && !self.is_final(a.seq) => Wait::Settled,
            None => Wait::Indefinitely,
        }
    }

    /// A torque sample taken at `now_ns`. The first answer to the awaited
    /// state is kept (judged at its decision); an answer to an older state
    /// is late, a second one a duplicate, one to a state never published
    /// foreign: counted and ignored.
    pub fn on_torque(&mut self, now_ns: u64, command: &TorqueCommand) {
        match &mut self.awaited {
            Some(a) if command.seq == a.seq => match a.answer {
                Some(_) => self.counters.duplicate_answers += 1,
                None => a.answer = Some((*command, now_ns)),
            },
            Some(a) if command.seq < a.seq => self.counters.late_answers += 1,
            None if self.last_published.is_some_and(|last| command.seq <= last) => {
                self.counters.late_answers += 1;
            }
            _ => self.counters.foreign_answers += 1,
        }
    }

    /// A torque sample from a publisher the plant is not paired with (its
    /// process `pid`; 0 when unknown): counted, never judged or applied —
    /// for the rules it never came. The first after a valid answer is an
    /// event (an intrusion); the rest only count.
    pub fn on_intruder(&mut self, pid: i32) {
        self.counters.intruder_torques += 1;
        if !self.intrusion {
            self.intrusion = true;
            self.emit(Output::Event(PlantEvent::Intruder { tick: self.seq, pid }));
        }
    }

    /// The backend's state for this tick: `measured` as the wire carries
    /// it, `recorded` the truth where the backend knows it. In next-tick
    /// mode the previous answer is judged here (its deadline has passed).
    /// Returns the header of the state to publish.
    pub fn state_read(&mut self, measured: &RobotState, recorded: &RobotState) -> StateHeader {
        self.measured = *measured;
        self.recorded = *recorded;
        if self.cfg.apply == ApplyMode::NextTick {
            // Before the first answer the drives hold zero.
            self.decision = match self.awaited.take() {
                Some(a) => self.judge(a),
                None => Decision::default(),
            };
        }
        let mut flags = core::mem::take(&mut self.next_flags);
        if self.cfg.lockstep {
            flags |= state_flags::LOCKSTEP;
        }
        if measured.alpha().abs() > self.cfg.fall_limit_rad {
            flags |= state_flags::FALLEN;
        }
        if self.is_final(self.seq) {
            flags |= state_flags::FINAL;
        }
        StateHeader {
            seq: self.seq,
            plant_time_ns: plant_time_ns(self.seq, self.cfg.period_ns),
            period_ns: self.cfg.period_ns,
            flags,
            applied_seq: self.last_applied.0,
            delivered_tau_nm: self.last_applied.1.into(),
        }
    }

    /// This tick's state went out at `publish_ns`: its answer is awaited.
    pub fn published(&mut self, publish_ns: u64) {
        self.counters.states_published += 1;
        self.last_published = Some(self.seq);
        let scheduled = self.start_ns + self.seq * self.cfg.period_ns;
        let deadline_ns = (!self.cfg.lockstep).then(|| self.cfg.answer_deadline_ns(scheduled));
        self.awaited = Some(Awaited { seq: self.seq, publish_ns, deadline_ns, answer: None });
        self.phase = Phase::Published;
    }

    /// The torque for the coming period, settled at `now_ns`: same-tick,
    /// this state's answer is judged now; next-tick, the previous one's was.
    pub fn decide(&mut self, now_ns: u64) -> Decision {
        self.now_ns = now_ns;
        if self.cfg.apply == ApplyMode::SameTick {
            if let Some(a) = self.awaited.take() {
                self.decision = self.judge(a);
            }
        }
        self.phase = Phase::Decided;
        self.decision
    }

    /// Ask a latched watchdog to resume on the next valid command (SIGUSR1).
    pub fn request_rearm(&mut self) {
        self.watchdog.request_rearm();
    }

    /// What the drives delivered over the coming period. Ends the tick.
    pub fn applied(&mut self, applied: &Applied) {
        if self.measured.alpha().abs() > self.cfg.fall_limit_rad {
            self.counters.fallen_ticks += 1;
        }
        if applied.saturated {
            self.next_flags |= state_flags::SATURATED;
            self.counters.saturated_ticks += 1;
        }
        self.last_applied = (self.decision.seq, applied.tau_nm);
        let row = TickRecord {
            t_s: balbot_wire::ns_to_s(plant_time_ns(self.seq, self.cfg.period_ns)),
            state: self.recorded,
            tau_nm: applied.tau_nm,
            trace: None,
            alpha_measured_rad: self.measured.alpha(),
        };
        match self.cfg.apply {
            ApplyMode::SameTick => self.emit(Output::Row(TickRecord { trace: self.trace, ..row })),
            // The row waits for the trace of this state's answer.
            ApplyMode::NextTick => self.pending_row = Some(row),
        }
        if self.is_final(self.seq) {
            self.phase = Phase::Done;
        } else {
            self.seq += 1;
            self.phase = Phase::Between;
        }
    }

    /// The final tick was applied: the run's ticks are over.
    pub fn is_done(&self) -> bool {
        self.phase == Phase::Done
    }

    /// After the final tick, once [`Self::wait`] settled at `now_ns`:
    /// next-tick, the final state's answer is judged — counted and
    /// recorded, never applied.
    pub fn finish(&mut self, now_ns: u64) {
        self.now_ns = now_ns;
        if let Some(a) = self.awaited.take() {
            self.judge(a);
        }
    }

    /// Answers still to come for states published: late ones are worth
    /// collecting for a few periods after the run.
    pub fn answers_outstanding(&self) -> bool {
        let c = &self.counters;
        c.answered_in_time + c.late_answers < c.states_published
    }

    /// The run is over: what never got an answer at all.
    pub fn close(&mut self) {
        let c = &mut self.counters;
        c.seq_gaps = c.states_published.saturating_sub(c.answered_in_time + c.late_answers);
    }

    /// Hand every output since the last drain to `f`, oldest first.
    pub fn drain(&mut self, f: impl FnMut(Output)) {
        self.outbox.drain(f);
    }

    fn emit(&mut self, output: Output) {
        self.outbox.push(output);
    }

    fn is_final(&self, seq: u64) -> bool {
        self.final_seq.is_some_and(|f| seq >= f)
    }

    /// Judge an awaited answer (or its absence), run the watchdog: the
    /// decision for the coming period, and the flags the next state carries.
    fn judge(&mut self, a: Awaited) -> Decision {
        let mut flags = 0;
        let mut valid = false;
        self.trace = None;
        let in_time = a.answer.filter(|(c, _)| a.deadline_ns.is_none_or(|d| c.publish_time_ns <= d));
        if a.answer.is_some() && in_time.is_none() {
            self.counters.late_answers += 1;
        }
        match in_time {
            Some((c, receive_ns)) => {
                self.counters.answered_in_time += 1;
                let answered_ns = match self.cfg.apply {
                    ApplyMode::SameTick => receive_ns,
                    ApplyMode::NextTick => c.publish_time_ns,
                };
                self.emit(Output::RoundTrip(answered_ns.saturating_sub(a.publish_ns)));
                match judge(&c, receive_ns, self.cfg.command_limit_nm) {
                    Verdict::Apply { tau_nm, clamped } => {
                        if clamped {
                            self.counters.clamped_commands += 1;
                            flags |= state_flags::SATURATED;
                        }
                        self.held_tau = tau_nm;
                        self.held_seq = c.seq;
                        valid = true;
                        self.intrusion = false;
                    }
                    Verdict::NonFinite => self.counters.rejected_commands += 1,
                    Verdict::FromFuture => self.counters.future_commands += 1,
                }
                if c.flags & torque_flags::ZERO_TORQUE != 0 {
                    self.counters.flagged_commands += 1;
                }
                self.trace = Some(ControlTrace::of_command(&c));
            }
            None => {
                self.counters.deadline_misses += 1;
                self.counters.first_miss_tick.get_or_insert(a.seq);
                flags |= state_flags::DEADLINE_MISSED;
                if let Some(d) = a.deadline_ns {
                    self.emit(Output::Overshoot(self.now_ns.saturating_sub(d)));
                }
            }
        }
        if valid {
            self.invalid_streak = 0;
            self.last_valid_tick = Some(a.seq);
        } else {
            self.invalid_streak += 1;
            self.counters.longest_invalid_streak = self.counters.longest_invalid_streak.max(self.invalid_streak);
        }
        match self.watchdog.tick(valid) {
            Transition::EnteredSafeMode => {
                self.counters.safe_mode_entries += 1;
                self.counters.first_safe_tick.get_or_insert(a.seq);
                let last_valid_tick = self.last_valid_tick;
                self.emit(Output::Event(PlantEvent::SafeModeEntered { tick: a.seq, last_valid_tick }));
            }
            Transition::Resumed { good_streak } => {
                self.counters.safe_mode_exits += 1;
                self.counters.last_resume_tick = Some(a.seq);
                let first_valid_tick = a.seq + 1 - u64::from(good_streak).min(a.seq + 1);
                self.emit(Output::Event(PlantEvent::SafeModeLeft { tick: a.seq, first_valid_tick }));
            }
            Transition::None => {}
        }
        let decision = if self.watchdog.is_safe() {
            flags |= state_flags::SAFE_MODE;
            self.counters.safe_mode_ticks += 1;
            Decision { command_nm: self.watchdog.safe_torque(&self.measured), seq: NO_COMMAND }
        } else {
            Decision { command_nm: self.held_tau, seq: self.held_seq }
        };
        // DEADLINE_MISSED on state k says the answer to state k − 1 missed,
        // in either apply mode: the next state published carries them.
        self.next_flags |= flags;
        if let Some(row) = self.pending_row.take() {
            self.emit(Output::Row(TickRecord { trace: self.trace, ..row }));
        }
        decision
    }
}
