//! The controller's rules as one pure state machine: which states reach
//! the law, which are answered with zero torque and a flag and which are
//! ignored, what a new plant session or an outage resets, which motion
//! commands are taken and when the deadman stops the robot, and every
//! counter. No clock, no IPC, no allocation: the receive time is an
//! argument, so the controller process, lockstep, `balbot sim` and a
//! recorded timeline drive the very same rules.
//!
//! A driver hands every state it takes to [`ControllerTick::on_state`]
//! (publishing the answer it returns, stamped with its publish time), and
//! when no state is waiting calls [`ControllerTick::on_silence`], waking by
//! [`ControllerTick::outage_deadline_ns`] at the latest. What it should
//! print comes out of [`ControllerTick::drain`].

use crate::control::controller::Controller;
use crate::control::counters::ControllerCounters;
use crate::control::law::{LawOutput, LawStatus};
use crate::control::motion::{Intake, Rejection};
use crate::control::screen::{gap, screen, Screening};
use crate::outbox::Outbox;
use balbot_model::RobotState;
use balbot_wire::{state_flags, torque_flags, MotionCommand, StateSample, TorqueCommand};

/// The longest outage after which the outer loops keep their goal [ns].
pub const GOAL_MEMORY_NS: u64 = 1_000_000_000;

/// The rules' settings.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ControllerRules {
    /// |α| beyond which the robot is down: zero torque [rad].
    pub fall_limit_rad: f64,
    /// No state for this many periods counts as an outage (plant gone) ...
    pub state_timeout_periods: u32,
    /// ... and for at least this long [ns]: an outage means the plant is
    /// gone, not that the host stalled a few milliseconds (which the plant's
    /// watchdog rides out).
    pub min_outage_ns: u64,
    /// Deadman: a commander silent this long (plant time) stops the robot [s].
    pub command_timeout_s: f64,
}

impl ControllerRules {
    /// The rules a controller launched without options runs (and `balbot sim`).
    pub const DEFAULT: Self = Self {
        fall_limit_rad: balbot_model::DEFAULT_FALL_LIMIT_RAD,
        state_timeout_periods: 20,
        min_outage_ns: 20_000_000,
        command_timeout_s: 0.5,
    };
}

/// Commands one state takes at most: the subscriber's whole buffer, so a
/// burst never outlives one tick and the work per tick stays bounded.
pub const MAX_COMMANDS_PER_STATE: usize = balbot_wire::COMMAND_BUFFER;

/// Events one call can produce, with room to spare.
const OUTBOX: usize = 8;

/// The answer to one state; `publish_time_ns` is the driver's to stamp.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Answer {
    pub command: TorqueCommand,
    pub screening: Screening,
}

/// Something the controller has to say, off the loop.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum ControllerEvent {
    #[default]
    Nothing,
    /// No state for `periods` periods (at least `limit_ns`) after `last_seq`: the `count`-th outage.
    Outage { last_seq: u64, periods: u32, limit_ns: u64, count: u64 },
    /// States again, at `seq`, after `gap_ns` without one.
    Resumed { seq: u64, gap_ns: u64 },
    /// A new plant publishes states (the `count`-th new session).
    NewSession { count: u64 },
    /// A motion command was rejected (the `count`-th).
    CommandRejected { seq: u64, why: Rejection, count: u64 },
    /// The commander went silent: the robot stops and holds.
    Deadman { plant_time_ns: u64, count: u64 },
    /// The operator stopped the robot at plant time `plant_time_ns`.
    OperatorStop { plant_time_ns: u64 },
    /// States from a publisher the controller is not paired with (its
    /// process `pid`, 0 unknown): never answered. Told once per intrusion.
    Intruder { pid: i32 },
    /// A peer was refused by one of the instance's services and said so
    /// (`balbot_wire::refusal`): without this line the controller would
    /// just wait.
    PeerRefused(balbot_wire::refusal::Refusal),
}

impl ControllerEvent {
    /// The line the writer prints (None: not worth one).
    pub fn describe(&self) -> Option<String> {
        match *self {
            ControllerEvent::Nothing => None,
            // The first few and then every hundredth, so a flapping link cannot flood the log.
            ControllerEvent::Outage { count, .. } if count > 3 && !count.is_multiple_of(100) => None,
            ControllerEvent::CommandRejected { count, .. } if count > 3 && !count.is_multiple_of(100) => None,
            ControllerEvent::CommandRejected { seq, why, count } => Some(format!(
                "motion command {seq} rejected ({why:?}); the previous goal holds ({count} rejected so far)"
            )),
            ControllerEvent::Deadman { plant_time_ns, count } => Some(format!(
                "no motion command for the command timeout at plant time {:.3} s: stopping and holding \
                 where the robot stops ({count} deadman stop(s) so far)",
                balbot_wire::ns_to_s(plant_time_ns)
            )),
            ControllerEvent::Outage { last_seq, periods, limit_ns, count } => Some(format!(
                "no state for {periods} periods ({:.1} ms) after state {last_seq} (plant gone?): holding, will \
                 re-initialise on the next state ({count} outage(s) so far)",
                limit_ns as f64 / 1e6
            )),
            ControllerEvent::Resumed { seq, gap_ns } => {
                Some(format!("states again from seq {seq} after {:.1} ms", gap_ns as f64 / 1e6))
            }
            ControllerEvent::NewSession { count } => {
                Some(format!("a new plant publishes states (session {count}): η_r restarts from its state"))
            }
            ControllerEvent::OperatorStop { plant_time_ns } => Some(format!(
                "operator's stop at plant time {:.3} s: stopping and holding; the commander that drove is \
                 no longer obeyed",
                balbot_wire::ns_to_s(plant_time_ns)
            )),
            ControllerEvent::Intruder { pid } => {
                Some(format!("states from a publisher this controller is not paired with (pid {pid}): not answered"))
            }
            ControllerEvent::PeerRefused(r) => Some(format!(
                "a peer of wire version {} was refused by the `{}` service ({}); this controller speaks wire \
                 version {}: {}",
                r.wire_version,
                r.service.name(),
                r.reason.describe(),
                balbot_wire::WIRE_VERSION,
                match r.reason {
                    balbot_wire::refusal::RefusalReason::Types => "start a plant built against the same balbot version",
                    _ => "one of the two was built with other service settings, or the service is not balbot's",
                }
            )),
        }
    }
}

/// The controller's rules. See the module docs for the calling order.
#[derive(Debug, Clone)]
pub struct ControllerTick {
    rules: ControllerRules,
    controller: Controller,
    intake: Option<Intake>,
    counters: ControllerCounters,
    last_seq: Option<u64>,
    last_origin: Option<u128>,
    last_receive_ns: Option<u64>,
    last_period_ns: u64,
    /// The last trusted state was a lockstep one: no clock, so no outage.
    lockstep: bool,
    in_outage: bool,
    /// The operator asked for a stop, taken at the next accepted state.
    stop_requested: bool,
    /// The commander that drove when the operator stopped: no longer obeyed.
    revoked: Option<u128>,
    /// Commands from it, dropped since the start.
    revoked_commands: u64,
    /// Intruder states came since the last paired one.
    intrusion: bool,
    intruder_states: u64,
    /// Commands given and not yet taken (they are taken at an accepted
    /// state), oldest first; full, the oldest goes — as the command
    /// service's own buffer of as many drops its oldest.
    pending: Pending,
    outbox: Outbox<ControllerEvent, OUTBOX>,
}

/// A fixed ring of the commands waiting for an accepted state.
#[derive(Debug, Clone)]
struct Pending {
    slots: [MotionCommand; MAX_COMMANDS_PER_STATE],
    head: usize,
    len: usize,
}

impl Pending {
    fn new() -> Self {
        Self { slots: [MotionCommand::default(); MAX_COMMANDS_PER_STATE], head: 0, len: 0 }
    }

    fn push(&mut self, command: MotionCommand) {
        if self.len == MAX_COMMANDS_PER_STATE {
            self.head = (self.head + 1) % MAX_COMMANDS_PER_STATE;
            self.len -= 1;
        }
        self.slots[(self.head + self.len) % MAX_COMMANDS_PER_STATE] = command;
        self.len += 1;
    }

    fn pop(&mut self) -> Option<MotionCommand> {
        if self.len == 0 {
            return None;
        }
        let command = self.slots[self.head];
        self.head = (self.head + 1) % MAX_COMMANDS_PER_STATE;
        self.len -= 1;
        Some(command)
    }
}

impl ControllerTick {
    pub fn new(rules: ControllerRules, controller: Controller) -> Self {
        let intake = controller.motion().map(|m| Intake::new(rules.command_timeout_s, *m.limits()));
        Self {
            rules,
            controller,
            intake,
            counters: ControllerCounters::default(),
            last_seq: None,
            last_origin: None,
            last_receive_ns: None,
            last_period_ns: 0,
            lockstep: false,
            in_outage: false,
            stop_requested: false,
            revoked: None,
            revoked_commands: 0,
            intrusion: false,
            intruder_states: 0,
            pending: Pending::new(),
            outbox: Outbox::default(),
        }
    }

    pub fn controller(&self) -> &Controller {
        &self.controller
    }

    pub fn counters(&self) -> &ControllerCounters {
        &self.counters
    }

    /// The process was told to end (SIGINT, SIGTERM) before the run did.
    pub fn on_terminated(&mut self) {
        self.counters.stopped_by_signal = true;
    }

    /// The driver's event ring dropped `dropped` records so far.
    pub fn on_records_dropped(&mut self, dropped: u64) {
        self.counters.dropped_records = dropped;
    }

    /// The operator's stop: at the next accepted state the robot stops
    /// (shaped) and holds. It can only stop: goals waiting are dropped, and
    /// nothing here moves the robot. `commander`, the publisher connected
    /// to the command service now, is no longer obeyed (a new one may
    /// drive again).
    pub fn request_stop(&mut self, commander: Option<u128>) {
        self.stop_requested = true;
        self.revoked = commander.or(self.revoked);
    }

    /// A motion command from publisher `origin`, taken at the next accepted
    /// state; dropped if the operator's stop revoked its commander.
    pub fn on_command(&mut self, origin: u128, command: &MotionCommand) {
        if self.revoked == Some(origin) {
            self.revoked_commands += 1;
            return;
        }
        self.pending.push(*command);
    }

    /// Commands dropped because the operator's stop revoked their commander.
    pub fn revoked_commands(&self) -> u64 {
        self.revoked_commands
    }

    /// A state from a publisher the pairing rule refused (its process
    /// `pid`, 0 unknown): counted, never answered; told once per
    /// intrusion (until a paired state comes again).
    pub fn on_intruder(&mut self, pid: i32) {
        self.intruder_states += 1;
        if !self.intrusion {
            self.intrusion = true;
            self.emit(ControllerEvent::Intruder { pid });
        }
    }

    /// States from publishers the pairing rule refused. Outside the
    /// counters, which the plant's timeline replays without them.
    pub fn intruder_states(&self) -> u64 {
        self.intruder_states
    }

    /// The outer loops run: motion commands are taken.
    pub fn takes_commands(&self) -> bool {
        self.intake.is_some()
    }

    pub fn in_outage(&self) -> bool {
        self.in_outage
    }

    /// When silence since the last state becomes an outage [ns]; None
    /// before the first state, during an outage, and in lockstep (where a
    /// slow peer is no fault: the plant waits for every answer).
    pub fn outage_deadline_ns(&self) -> Option<u64> {
        let last = self.last_receive_ns.filter(|_| !self.in_outage && !self.lockstep)?;
        let limit = self.last_period_ns.saturating_mul(u64::from(self.rules.state_timeout_periods));
        Some(last.saturating_add(limit.max(self.rules.min_outage_ns)))
    }

    /// No state waiting at `now_ns`: past the outage limit the plant is
    /// gone or stalled. Nothing is published meanwhile; the next state
    /// re-initialises η_r.
    pub fn on_silence(&mut self, now_ns: u64) {
        let Some(deadline) = self.outage_deadline_ns() else { return };
        if now_ns > deadline {
            self.in_outage = true;
            self.counters.outages += 1;
            self.emit(ControllerEvent::Outage {
                last_seq: self.last_seq.unwrap_or(0),
                periods: self.rules.state_timeout_periods,
                limit_ns: deadline.saturating_sub(self.last_receive_ns.unwrap_or(deadline)),
                count: self.counters.outages,
            });
        }
    }

    /// One state, received at `receive_ns` from publisher `origin`:
    /// screened, the commands given since taken (accepted states only),
    /// the law run. None for a stale state (not answered).
    pub fn on_state(&mut self, receive_ns: u64, origin: u128, sample: &StateSample) -> Option<Answer> {
        self.intrusion = false;
        self.counters.states_received += 1;
        let screening = self.admit(sample, origin, receive_ns)?;
        let (out, flags) = self.evaluate(sample, screening, receive_ns);
        let command = self.answer(sample, receive_ns, &out, flags);
        self.counters.torques_published += 1;
        self.counters.final_seen |= sample.has(state_flags::FINAL);
        Some(Answer { command, screening })
    }

    /// Hand every event since the last drain to `f`, oldest first.
    pub fn drain(&mut self, f: impl FnMut(ControllerEvent)) {
        self.outbox.drain(f);
    }

    fn emit(&mut self, event: ControllerEvent) {
        self.outbox.push(event);
    }

    /// A new plant (restarted, or a hardware adapter taking over) starts a
    /// new session: its seq restarts, and η_r must start from its state.
    fn follow_session(&mut self, origin: u128) {
        if self.last_origin.is_some_and(|o| o != origin) {
            self.counters.new_sessions += 1;
            self.last_seq = None;
            self.controller.reset();
            self.emit(ControllerEvent::NewSession { count: self.counters.new_sessions });
        }
        self.last_origin = Some(origin);
    }

    /// A state after silence: end the outage. η_r restarts from this state;
    /// the outer loops keep their goal (the place the robot holds, the
    /// path it follows) when the same plant is back within
    /// [`GOAL_MEMORY_NS`] — a host that stalled 30 ms must not move the
    /// robot's spot — and start afresh from where it is after longer.
    fn end_outage(&mut self, seq: u64, receive_ns: u64) {
        let gap_ns = self.last_receive_ns.map_or(0, |last| receive_ns.saturating_sub(last));
        if self.in_outage {
            self.in_outage = false;
            if gap_ns <= GOAL_MEMORY_NS {
                self.controller.reset_law();
            } else {
                self.controller.reset();
            }
            self.counters.longest_outage_ns = self.counters.longest_outage_ns.max(gap_ns);
            self.emit(ControllerEvent::Resumed { seq, gap_ns });
        }
        self.last_receive_ns = Some(receive_ns);
    }

    /// The bookkeeping of one state: its session, its screening, the seq it
    /// advances to, the end of an outage. None for a stale state.
    fn admit(&mut self, sample: &StateSample, origin: u128, receive_ns: u64) -> Option<Screening> {
        self.follow_session(origin);
        let verdict = screen(sample, receive_ns, self.last_seq, self.rules.fall_limit_rad);
        if verdict == Screening::Stale {
            self.counters.stale_states += 1;
            return None;
        }
        let (lost, skipped) = gap(sample, self.last_seq);
        self.counters.seq_gaps += lost;
        self.counters.skipped_ticks += skipped;
        self.last_seq = Some(sample.seq);
        self.end_outage(sample.seq, receive_ns);
        if verdict.is_trusted() {
            self.last_period_ns = sample.period_ns;
            self.lockstep = sample.has(state_flags::LOCKSTEP);
        }
        if sample.has(state_flags::SAFE_MODE) {
            // The drives ignore us and the state drifts: restart η_r from each
            // state, so tracking resumes from where the robot is. The outer
            // loops keep their goal: a few ticks of safe mode must not move
            // the place the robot holds (a new session, or an outage longer
            // than GOAL_MEMORY_NS, resets them).
            self.counters.safe_mode_states += 1;
            self.controller.reset_law();
        }
        Some(verdict)
    }

    /// The law on an accepted state, zero torque otherwise: its output and
    /// the torque flags that say why.
    fn evaluate(&mut self, sample: &StateSample, verdict: Screening, receive_ns: u64) -> (LawOutput, u32) {
        let mut flags = 0;
        let was_initialised = self.controller.is_initialised();
        let out = match verdict {
            Screening::Accept => {
                let state = RobotState::from_arrays(&sample.q, &sample.eta, sample.alpha_dot);
                self.take_commands(sample, receive_ns);
                if core::mem::take(&mut self.stop_requested) {
                    self.controller.stop();
                    self.counters.operator_stops += 1;
                    self.emit(ControllerEvent::OperatorStop { plant_time_ns: sample.plant_time_ns });
                }
                self.controller.step(&state, sample.plant_time_s())
            }
            Screening::Down => {
                self.counters.fallen_states += 1;
                self.controller.reset();
                flags |= torque_flags::STOOD_DOWN;
                LawOutput::default()
            }
            rejected => {
                match rejected {
                    Screening::NonFinite => self.counters.rejected_states += 1,
                    Screening::FromFuture => self.counters.future_states += 1,
                    _ => self.counters.bad_period_states += 1,
                }
                flags |= torque_flags::INPUT_REJECTED;
                LawOutput::default()
            }
        };
        flags |= match out.status {
            LawStatus::Ok => 0,
            LawStatus::Singular => torque_flags::SINGULAR,
            LawStatus::NonFiniteInput => torque_flags::INPUT_REJECTED,
            LawStatus::NonFiniteOutput => torque_flags::OUTPUT_INVALID,
        };
        if matches!(out.status, LawStatus::Singular | LawStatus::NonFiniteOutput) {
            self.counters.law_flags += 1;
        }
        if !was_initialised && self.controller.is_initialised() {
            flags |= torque_flags::REINITIALISED;
            self.counters.reinitialisations += 1;
        }
        (out, flags)
    }

    /// Every waiting motion command into the outer loops, then the deadman.
    fn take_commands(&mut self, sample: &StateSample, receive_ns: u64) {
        let (Some(intake), Some(motion)) = (&mut self.intake, self.controller.motion_mut()) else { return };
        let t_s = sample.plant_time_s();
        let mut told = 0;
        while let Some(cmd) = self.pending.pop() {
            if let Err(why) = intake.take(&cmd, receive_ns, t_s, motion) {
                // The first few of a burst are worth a line; the count says the rest.
                if told < MAX_REJECTIONS_TOLD {
                    self.outbox.push(ControllerEvent::CommandRejected { seq: cmd.seq, why, count: intake.rejected });
                    told += 1;
                }
            }
        }
        if intake.watch(t_s, motion) {
            self.outbox
                .push(ControllerEvent::Deadman { plant_time_ns: sample.plant_time_ns, count: intake.deadman_stops });
        }
        self.counters.commands_taken = intake.taken;
        self.counters.commands_rejected = intake.rejected;
        self.counters.deadman_stops = intake.deadman_stops;
    }

    /// The torque command answering `sample`. Whatever happened before,
    /// only finite torques leave the controller.
    fn answer(&self, sample: &StateSample, receive_ns: u64, out: &LawOutput, flags: u32) -> TorqueCommand {
        let zero = flags & torque_flags::ZERO_TORQUE != 0;
        let tau =
            if !zero && out.tau_nm.iter().all(|v| v.is_finite()) { out.tau_nm } else { nalgebra::Vector2::zeros() };
        let motion = self.controller.motion_output().filter(|_| !zero);
        let flags = flags | if motion.is_some() { torque_flags::MOTION } else { 0 };
        let reference = motion.map(|m| m.reference).unwrap_or_default();
        let capped_commands = self.controller.motion().map_or(0, |m| m.capped_commands());
        let rejected_commands = self.intake.as_ref().map_or(0, |c| c.rejected.min(u64::from(u32::MAX)) as u32);
        TorqueCommand {
            seq: sample.seq,
            tau_nm: tau.into(),
            receive_time_ns: receive_ns,
            publish_time_ns: 0,
            alpha_d_rad: out.alpha_d_rad,
            e_alpha_rad: out.e_alpha_rad,
            e_eta_rad_s: out.e_eta_rad_s.into(),
            flags,
            capped_commands,
            x_ref_m: reference.x_m,
            y_ref_m: reference.y_m,
            theta_ref_rad: reference.theta_rad,
            v_ref_m_s: reference.v_m_s,
            omega_ref_rad_s: reference.omega_rad_s,
            rejected_commands,
            reserved: 0,
        }
    }
}

/// Rejections one intake tells of (then the deadman, if it trips).
const MAX_REJECTIONS_TOLD: usize = 3;
