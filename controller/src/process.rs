//! The controller process's loop: wait for a state (event or spin), screen
//! it, run the law, publish the torque zero-copy, wake the plant.
//!
//! Node, services, ports, histograms and the event ring are created in
//! [`ControllerLoop::new`]; serving a state touches only preallocated
//! memory, the IPC and the clock. Messages (outages, new sessions) leave
//! through a lock-free ring and are printed by a writer thread, never from
//! the loop.

use crate::controller::Controller;
use crate::law::{LawOutput, LawStatus};
use crate::motion::{Intake, Rejection};
use crate::screen::{gap, screen, spin_resume_ns, Screening};
use balbot_model::RobotState;
use balbot_runtime::alloc_audit;
use balbot_runtime::cpu::CpuTime;
use balbot_runtime::latency::Latency;
use balbot_runtime::record::RecordSink;
use balbot_runtime::stats::TickTiming;
use balbot_runtime::WaitMode;
use balbot_wire::clock::{monotonic_ns, sleep_until_ns};
use balbot_wire::ports::{ControllerPorts, PortError};
use balbot_wire::services::CommandService;
use balbot_wire::services::ServiceNames;
use balbot_wire::wait::EventWait;
use balbot_wire::{state_flags, torque_flags, MotionCommand, StateSample, TorqueCommand};
use iceoryx2::identifiers::UniquePublisherId;
use iceoryx2::port::subscriber::Subscriber;
use iceoryx2::prelude::ipc;
use serde::{Deserialize, Serialize};
use std::sync::atomic::{AtomicBool, Ordering};

/// Longest single block on the wake-up event, so a stop request is seen.
const MAX_EVENT_WAIT_NS: u64 = 100_000_000;
/// Events the ring holds.
pub const EVENT_RING_CAPACITY: usize = 256;

#[derive(Debug, thiserror::Error)]
pub enum ControllerError {
    #[error(transparent)]
    Ports(#[from] PortError),
    #[error("iceoryx2 {what}: {detail}")]
    Ipc { what: &'static str, detail: String },
    #[error("starting a record writer: {0}")]
    Writer(#[from] std::io::Error),
}

fn ipc<E: core::fmt::Debug>(what: &'static str) -> impl FnOnce(E) -> ControllerError {
    move |e| ControllerError::Ipc { what, detail: format!("{e:?}") }
}

#[derive(Debug, Clone)]
pub struct ControllerConfig {
    pub names: ServiceNames,
    pub wait: WaitMode,
    /// Spin mode only: after taking a state, sleep through this share of its
    /// period, then spin for the next (0: spin all the time). Keeps a
    /// SCHED_FIFO spinner under the kernel's RT throttling budget.
    pub spin_guard_frac: f64,
    /// Exit after answering a state flagged FINAL.
    pub exit_on_final: bool,
    /// No state for this many periods counts as an outage (plant gone) ...
    pub state_timeout_periods: u32,
    /// ... and for at least this long [ns]: an outage means the plant is
    /// gone, not that the host stalled a few milliseconds (which the plant's
    /// watchdog rides out); at high rates this also keeps the wait coarse.
    pub min_outage_ns: u64,
    /// |α| beyond which the robot is down: zero torque [rad].
    pub fall_limit_rad: f64,
    /// Deadman: a commander silent this long (plant time) stops the robot [s].
    pub command_timeout_s: f64,
}

/// Commands a tick takes at most: the subscriber's whole buffer, so a
/// burst never outlives one tick and the work per tick stays bounded.
const MAX_COMMANDS_PER_TICK: usize = balbot_wire::services::COMMAND_BUFFER;

/// Counters of one run.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct ControllerStats {
    pub wait: String,
    pub states_received: u64,
    pub torques_published: u64,
    /// States never seen: jumps in the received seq the plant did not flag SKIPPED.
    pub seq_gaps: u64,
    /// Ticks the plant skipped (overruns it flagged): no state to answer.
    pub skipped_ticks: u64,
    /// States with a seq not above the last one (repeated or backwards).
    pub stale_states: u64,
    /// States with a non-finite value (answered with zero torque, flagged).
    pub rejected_states: u64,
    /// States with a publish time stamp from the future (zero torque, flagged).
    pub future_states: u64,
    /// States claiming a control period outside 1 µs..1 s (zero torque, flagged).
    pub bad_period_states: u64,
    /// States of a robot that is down (zero torque, flagged STOOD_DOWN).
    pub fallen_states: u64,
    /// States flagged SAFE_MODE by the plant (η_r re-initialised on each).
    pub safe_mode_states: u64,
    /// Law results flagged singular or overflowed (zero torque).
    pub law_flags: u64,
    /// Times η_r was (re-)initialised from a state.
    pub reinitialisations: u64,
    /// A new plant (another publisher) took over the state service.
    pub new_sessions: u64,
    /// Motion commands taken, rejected (the previous goal kept), and the
    /// deadman's stops (a commander gone silent).
    #[serde(default)]
    pub commands_taken: u64,
    #[serde(default)]
    pub commands_rejected: u64,
    #[serde(default)]
    pub deadman_stops: u64,
    /// Stretches of more than `state_timeout_periods` without a state.
    pub outages: u64,
    /// Longest gap between two states across an outage [ns].
    pub longest_outage_ns: u64,
    /// Messages the event ring had no room for.
    pub dropped_records: u64,
    pub final_seen: bool,
    pub stopped_by_signal: bool,
    /// CPU time of the loop thread and of the whole process over the run [ns].
    pub cpu_loop: CpuTime,
    pub cpu_process: CpuTime,
    /// Resident memory before and after the loop [kB].
    pub rss_start_kb: Option<u64>,
    pub rss_end_kb: Option<u64>,
}

impl ControllerStats {
    /// Add a later session's counters (the launcher's merged report).
    pub fn absorb(&mut self, later: &ControllerStats) {
        let sum = |a: &mut u64, b: u64| *a += b;
        sum(&mut self.states_received, later.states_received);
        sum(&mut self.torques_published, later.torques_published);
        sum(&mut self.seq_gaps, later.seq_gaps);
        sum(&mut self.skipped_ticks, later.skipped_ticks);
        sum(&mut self.stale_states, later.stale_states);
        sum(&mut self.rejected_states, later.rejected_states);
        sum(&mut self.future_states, later.future_states);
        sum(&mut self.bad_period_states, later.bad_period_states);
        sum(&mut self.fallen_states, later.fallen_states);
        sum(&mut self.safe_mode_states, later.safe_mode_states);
        sum(&mut self.law_flags, later.law_flags);
        sum(&mut self.reinitialisations, later.reinitialisations);
        sum(&mut self.new_sessions, later.new_sessions);
        sum(&mut self.commands_taken, later.commands_taken);
        sum(&mut self.commands_rejected, later.commands_rejected);
        sum(&mut self.deadman_stops, later.deadman_stops);
        sum(&mut self.outages, later.outages);
        sum(&mut self.dropped_records, later.dropped_records);
        self.longest_outage_ns = self.longest_outage_ns.max(later.longest_outage_ns);
        self.final_seen |= later.final_seen;
        self.stopped_by_signal |= later.stopped_by_signal;
        self.cpu_loop.add(&later.cpu_loop);
        self.cpu_process.add(&later.cpu_process);
        self.rss_end_kb = later.rss_end_kb;
    }
}

/// Latency histograms of the controller side [ns].
#[derive(Debug, Clone, Default)]
pub struct ControllerLatency {
    /// The law alone (`Controller::step`).
    pub compute: Latency,
    /// State taken → torque published (validation, law, loan, send, notify).
    pub receive_to_publish: Latency,
    /// Plant's state publish → controller takes it (IPC and wake-up).
    pub transport: Latency,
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
        }
    }
}

pub struct ControllerLoop {
    cfg: ControllerConfig,
    ports: ControllerPorts,
    controller: Controller,
    pub stats: ControllerStats,
    pub latency: ControllerLatency,
    events: RecordSink<ControllerEvent>,
    last_seq: Option<u64>,
    last_origin: Option<UniquePublisherId>,
    last_receive_ns: Option<u64>,
    last_period_ns: u64,
    in_outage: bool,
    spin_resume_ns: Option<u64>,
    cpu_start: Option<(CpuTime, CpuTime)>,
    /// Coarse while the outage limit is far, precise near it.
    event_wait: EventWait,
    /// Motion commands, when the controller runs outer loops.
    commands: Option<Commands>,
    /// Per-state timings to the stats service's writer.
    stats_sink: RecordSink<TickTiming>,
    last_compute_ns: u64,
}

/// A commander already connected gets to hand over what it has (a
/// script's planned goals, a teleop's current one) before the plant's clock
/// starts: set-up only, bounded, nothing consumed.
const COMMAND_HANDOVER_TIMEOUT: std::time::Duration = std::time::Duration::from_secs(1);

fn await_pending_commands(service: &CommandService, subscriber: &Subscriber<ipc::Service, MotionCommand, ()>) {
    use iceoryx2::prelude::PortFactory as _;
    if service.dynamic_config().number_of_publishers() == 0 {
        return;
    }
    let start = std::time::Instant::now();
    while !subscriber.has_samples().unwrap_or(true) && start.elapsed() < COMMAND_HANDOVER_TIMEOUT {
        std::thread::sleep(std::time::Duration::from_micros(200));
    }
}

/// The command subscriber and its screening.
struct Commands {
    subscriber: Subscriber<ipc::Service, MotionCommand, ()>,
    intake: Intake,
    _service: CommandService,
    _node: iceoryx2::node::Node<ipc::Service>,
}

/// What serving one state did.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Served {
    Answered { seq: u64, final_state: bool },
    Ignored,
}

/// What one step of the loop did.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Step {
    Served(Served),
    /// Nothing waiting: it waited (until a notification, the outage limit, or a timeout).
    Waited,
}

impl ControllerLoop {
    pub fn new(
        cfg: ControllerConfig,
        controller: Controller,
        events: RecordSink<ControllerEvent>,
    ) -> Result<Self, ControllerError> {
        // The command subscriber first, on a node of its own: it must exist
        // before the torque publisher (whose appearance starts the plant's
        // clock), so a commander's planned goals reach us before tick 0.
        let commands = match controller.motion() {
            Some(motion) => {
                let node =
                    balbot_wire::services::create_node("controller-commands", &cfg.names).map_err(PortError::from)?;
                let (service, subscriber) = balbot_wire::ports::command_subscriber(&node, &cfg.names)?;
                await_pending_commands(&service, &subscriber);
                Some(Commands {
                    subscriber,
                    intake: Intake::new(cfg.command_timeout_s, *motion.limits()),
                    _service: service,
                    _node: node,
                })
            }
            None => None,
        };
        let ports = ControllerPorts::open("controller", &cfg.names)?;
        let stats = ControllerStats { wait: cfg.wait.name().to_string(), ..ControllerStats::default() };
        let event_wait = EventWait::calibrated();
        Ok(Self {
            cfg,
            ports,
            controller,
            stats,
            latency: ControllerLatency::default(),
            events,
            last_seq: None,
            last_origin: None,
            last_receive_ns: None,
            last_period_ns: 0,
            in_outage: false,
            spin_resume_ns: None,
            cpu_start: None,
            event_wait,
            commands,
            stats_sink: RecordSink::discard(64)?,
            last_compute_ns: balbot_runtime::stats::NONE,
        })
    }

    pub fn controller(&self) -> &Controller {
        &self.controller
    }

    /// Serve states until `stop`, or until a FINAL state was answered.
    pub fn run(&mut self, stop: &AtomicBool) -> Result<(), ControllerError> {
        loop {
            if stop.load(Ordering::Relaxed) {
                self.stats.stopped_by_signal = true;
                break;
            }
            if let Step::Served(Served::Answered { final_state: true, .. }) = self.step()? {
                if self.cfg.exit_on_final {
                    break;
                }
            }
        }
        self.account_cpu();
        Ok(())
    }

    /// One step of the loop: answer the oldest waiting state, or wait for one.
    pub fn step(&mut self) -> Result<Step, ControllerError> {
        if self.cpu_start.is_none() {
            self.cpu_start = Some((CpuTime::thread(), CpuTime::process()));
        }
        if let Some(served) = self.serve_next()? {
            return Ok(Step::Served(served));
        }
        self.check_outage(monotonic_ns());
        self.wait_for_state();
        Ok(Step::Waited)
    }

    /// CPU used since the first step, into the stats.
    pub fn account_cpu(&mut self) {
        if let Some((thread, process)) = self.cpu_start {
            self.stats.cpu_loop = CpuTime::thread().since(&thread);
            self.stats.cpu_process = CpuTime::process().since(&process);
        }
    }

    /// Stop the event writer; returns its first write error.
    pub fn finish_records(&mut self) -> Option<String> {
        self.stats.dropped_records = self.events.dropped();
        self.events.finish().error
    }

    /// The outage limit: when silence since `last_receive_ns` becomes an outage [ns].
    fn outage_deadline_ns(&self) -> Option<u64> {
        let last = self.last_receive_ns?;
        let limit = self.last_period_ns.saturating_mul(u64::from(self.cfg.state_timeout_periods));
        Some(last.saturating_add(limit.max(self.cfg.min_outage_ns)))
    }

    /// No state for `state_timeout_periods`: the plant is gone or stalled.
    /// Nothing is published meanwhile; the next state re-initialises η_r.
    fn check_outage(&mut self, now_ns: u64) {
        if self.in_outage {
            return;
        }
        let Some(deadline) = self.outage_deadline_ns() else { return };
        if now_ns > deadline {
            self.in_outage = true;
            self.stats.outages += 1;
            self.events.push(ControllerEvent::Outage {
                last_seq: self.last_seq.unwrap_or(0),
                periods: self.cfg.state_timeout_periods,
                limit_ns: deadline.saturating_sub(self.last_receive_ns.unwrap_or(deadline)),
                count: self.stats.outages,
            });
        }
    }

    pub fn in_outage(&self) -> bool {
        self.in_outage
    }

    fn wait_for_state(&mut self) {
        match self.cfg.wait {
            WaitMode::Event => {
                // Wake by the outage limit at the latest, so an outage is seen in time.
                let now = monotonic_ns();
                let cap = now + MAX_EVENT_WAIT_NS;
                let until = match self.outage_deadline_ns() {
                    Some(d) if !self.in_outage => d.saturating_add(1).min(cap),
                    _ => cap,
                };
                self.event_wait.until(&self.ports.state_ready, until);
            }
            WaitMode::Spin => {
                // At most one period (a trusted one): a stop request is seen in time.
                if let Some(resume) = self.spin_resume_ns.take() {
                    sleep_until_ns(resume);
                }
                core::hint::spin_loop();
            }
        }
    }

    /// Take the oldest waiting state, if any, and answer it. States are
    /// answered in order, none skipped: a late answer is the plant's to
    /// discard, and η_r integrates over every interval.
    pub fn serve_next(&mut self) -> Result<Option<Served>, ControllerError> {
        let (sample, origin) = match self.ports.state.receive() {
            Ok(Some(sample)) => (*sample, sample.origin()),
            Ok(None) => return Ok(None),
            Err(e) => return Err(ControllerError::Ipc { what: "receive state", detail: format!("{e:?}") }),
        };
        let receive_ns = monotonic_ns();
        self.stats.states_received += 1;
        self.serve(&sample, origin, receive_ns).map(Some)
    }

    /// A new plant (restarted, or a hardware adapter taking over) starts a
    /// new session: its seq restarts, and η_r must start from its state.
    fn follow_session(&mut self, origin: UniquePublisherId) {
        if self.last_origin.is_some_and(|o| o != origin) {
            self.stats.new_sessions += 1;
            self.last_seq = None;
            self.controller.reset();
            self.events.push(ControllerEvent::NewSession { count: self.stats.new_sessions });
        }
        self.last_origin = Some(origin);
    }

    /// A state after silence: end the outage (η_r restarts from this state).
    fn end_outage(&mut self, seq: u64, receive_ns: u64) {
        let gap_ns = self.last_receive_ns.map_or(0, |last| receive_ns.saturating_sub(last));
        if self.in_outage {
            self.in_outage = false;
            self.controller.reset();
            self.stats.longest_outage_ns = self.stats.longest_outage_ns.max(gap_ns);
            self.events.push(ControllerEvent::Resumed { seq, gap_ns });
        }
        self.last_receive_ns = Some(receive_ns);
    }

    /// Screen one state, run the law, publish and notify.
    pub fn serve(
        &mut self,
        sample: &StateSample,
        origin: UniquePublisherId,
        receive_ns: u64,
    ) -> Result<Served, ControllerError> {
        self.latency.transport.record_ns(receive_ns.saturating_sub(sample.publish_time_ns));
        let Some(verdict) = self.admit(sample, origin, receive_ns) else {
            return Ok(Served::Ignored);
        };
        let (out, flags) = self.evaluate(sample, verdict);
        self.publish(sample, receive_ns, &out, flags)?;
        // Spin mode: sleep through the first part of the wait for the next
        // state — timed from our own clock, only after a trusted state.
        if self.cfg.wait == WaitMode::Spin && verdict.is_trusted() && !sample.has(state_flags::LOCKSTEP) {
            self.spin_resume_ns = spin_resume_ns(receive_ns, sample.period_ns, self.cfg.spin_guard_frac);
        }
        let final_state = sample.has(state_flags::FINAL);
        self.stats.final_seen |= final_state;
        Ok(Served::Answered { seq: sample.seq, final_state })
    }

    /// The bookkeeping of one state: its session, its screening, the seq it
    /// advances to, the end of an outage. None for a stale state (not answered).
    fn admit(&mut self, sample: &StateSample, origin: UniquePublisherId, receive_ns: u64) -> Option<Screening> {
        self.follow_session(origin);
        let verdict = screen(sample, receive_ns, self.last_seq, self.cfg.fall_limit_rad);
        if verdict == Screening::Stale {
            self.stats.stale_states += 1;
            return None;
        }
        let (lost, skipped) = gap(sample, self.last_seq);
        self.stats.seq_gaps += lost;
        self.stats.skipped_ticks += skipped;
        self.last_seq = Some(sample.seq);
        self.end_outage(sample.seq, receive_ns);
        if verdict.is_trusted() {
            self.last_period_ns = sample.period_ns;
        }
        if sample.has(state_flags::SAFE_MODE) {
            // The drives ignore us and the state drifts: restart η_r from each
            // state, so tracking resumes from where the robot is. The outer
            // loops keep their goal: a few ticks of safe mode must not move
            // the place the robot holds (a new session or an outage resets them).
            self.stats.safe_mode_states += 1;
            self.controller.reset_law();
        }
        Some(verdict)
    }

    /// The law on an accepted state, zero torque otherwise: its output and
    /// the torque flags that say why.
    fn evaluate(&mut self, sample: &StateSample, verdict: Screening) -> (LawOutput, u32) {
        let mut flags = 0;
        let was_initialised = self.controller.is_initialised();
        let t0 = monotonic_ns();
        let out = match verdict {
            Screening::Accept => {
                let state = RobotState::from_arrays(&sample.q, &sample.eta, sample.alpha_dot);
                self.take_commands(sample);
                self.controller.step(&state, sample.plant_time_s())
            }
            Screening::Down => {
                self.stats.fallen_states += 1;
                self.controller.reset();
                flags |= torque_flags::STOOD_DOWN;
                LawOutput::default()
            }
            rejected => {
                match rejected {
                    Screening::NonFinite => self.stats.rejected_states += 1,
                    Screening::FromFuture => self.stats.future_states += 1,
                    _ => self.stats.bad_period_states += 1,
                }
                flags |= torque_flags::INPUT_REJECTED;
                LawOutput::default()
            }
        };
        self.last_compute_ns = monotonic_ns().saturating_sub(t0);
        self.latency.compute.record_ns(self.last_compute_ns);
        flags |= match out.status {
            LawStatus::Ok => 0,
            LawStatus::Singular => torque_flags::SINGULAR,
            LawStatus::NonFiniteInput => torque_flags::INPUT_REJECTED,
            LawStatus::NonFiniteOutput => torque_flags::OUTPUT_INVALID,
        };
        if matches!(out.status, LawStatus::Singular | LawStatus::NonFiniteOutput) {
            self.stats.law_flags += 1;
        }
        if !was_initialised && self.controller.is_initialised() {
            flags |= torque_flags::REINITIALISED;
            self.stats.reinitialisations += 1;
        }
        (out, flags)
    }

    /// Send this state's timings to a stats writer (the process's main
    /// sets one up; tests leave the discarding one).
    pub fn with_stats(mut self, sink: RecordSink<TickTiming>) -> Self {
        self.stats_sink = sink;
        self
    }

    /// This state's compute time and the counters after it, to the stats
    /// writer (a copy into a ring: no work here).
    fn push_timing(&mut self) {
        let s = &self.stats;
        let t = TickTiming {
            compute_ns: self.last_compute_ns,
            ticks: s.states_received,
            answered: s.torques_published,
            skipped: s.skipped_ticks,
            safe_mode_ticks: s.safe_mode_states,
            rejected_inputs: s.rejected_states + s.future_states + s.bad_period_states + s.commands_rejected,
            restarts: s.new_sessions,
            ..TickTiming::default()
        };
        self.stats_sink.push(t);
        self.last_compute_ns = balbot_runtime::stats::NONE;
    }

    /// Every waiting motion command into the outer loops, then the deadman.
    fn take_commands(&mut self, sample: &StateSample) {
        let Some(cmds) = &mut self.commands else { return };
        let Some(motion) = self.controller.motion_mut() else { return };
        let t_s = sample.plant_time_s();
        for _ in 0..MAX_COMMANDS_PER_TICK {
            let cmd = match cmds.subscriber.receive() {
                Ok(Some(c)) => *c,
                Ok(None) | Err(_) => break,
            };
            if let Err(why) = cmds.intake.take(&cmd, monotonic_ns(), t_s, motion) {
                let count = cmds.intake.rejected;
                self.events.push(ControllerEvent::CommandRejected { seq: cmd.seq, why, count });
            }
        }
        if cmds.intake.watch(t_s, motion) {
            let count = cmds.intake.deadman_stops;
            self.events.push(ControllerEvent::Deadman { plant_time_ns: sample.plant_time_ns, count });
        }
        self.stats.commands_taken = cmds.intake.taken;
        self.stats.commands_rejected = cmds.intake.rejected;
        self.stats.deadman_stops = cmds.intake.deadman_stops;
    }

    /// Loan a torque sample, write it in place, send it, wake the plant.
    /// Whatever happened before, only finite torques leave this process.
    fn publish(
        &mut self,
        sample: &StateSample,
        receive_ns: u64,
        out: &LawOutput,
        flags: u32,
    ) -> Result<(), ControllerError> {
        let tau = if flags & torque_flags::ZERO_TORQUE == 0 && out.tau_nm.iter().all(|v| v.is_finite()) {
            out.tau_nm
        } else {
            nalgebra::Vector2::zeros()
        };
        let motion = self.controller.motion_output().filter(|_| flags & torque_flags::ZERO_TORQUE == 0);
        let flags = flags | if motion.is_some() { torque_flags::MOTION } else { 0 };
        let reference = motion.map(|m| m.reference).unwrap_or_default();
        let capped_commands = self.controller.motion().map_or(0, |m| m.capped_commands());
        let rejected_commands = self.commands.as_ref().map_or(0, |c| c.intake.rejected.min(u64::from(u32::MAX)) as u32);
        let torque_pub = &self.ports.torque;
        let command = alloc_audit::upstream(|| torque_pub.loan_uninit()).map_err(ipc("loan torque"))?;
        let command = command.write_payload(TorqueCommand {
            seq: sample.seq,
            tau_nm: tau.into(),
            receive_time_ns: receive_ns,
            publish_time_ns: monotonic_ns(),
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
        });
        command.send().map_err(ipc("send torque"))?;
        self.ports.torque_ready.notify().map_err(ipc("notify torque"))?;
        self.stats.torques_published += 1;
        self.latency.receive_to_publish.record_ns(monotonic_ns().saturating_sub(receive_ns));
        self.push_timing();
        Ok(())
    }
}
