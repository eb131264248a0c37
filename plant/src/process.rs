//! The plant process's loop: the robot's clock. Every tick k it reads the
//! backend, publishes state k (loaned in shared memory, written in place,
//! sent), wakes the controller, and applies a torque:
//!
//! - `same-tick`: the answer to state k, if it comes before the deadline (a
//!   share of the period), else the previous torque held (a miss);
//! - `next-tick`: the answer to state k − 1, which had until tick k (less a
//!   small margin) to come — a cyclic fieldbus drive's timing.
//!
//! The clock never waits on its peer: every wait for an answer ends at its
//! deadline within the OS timer's lateness (`wait::EventWait`),
//! answered or not. A wake-up one or more whole periods late skips the
//! missed ticks (counted, flagged SKIPPED on the next state) instead of
//! firing them back to back; the backend moves on over the real elapsed
//! time. Everything that allocates — node, services, ports, the record
//! rings — happens in [`PlantLoop::new`]; a tick only touches preallocated
//! memory, the IPC and the clock, and hands its record to a ring.

use crate::backend::{Backend, BackendError};
use crate::command::{judge, Verdict};
use crate::records::{PlantEvent, TickRecord};
use crate::trajectory::ControlTrace;
use crate::watchdog::{Transition, Watchdog, WatchdogConfig};
use balbot_model::{ApplyMode, RobotState};
use balbot_runtime::alloc_audit;
use balbot_runtime::cpu::CpuTime;
use balbot_runtime::latency::Latency;
use balbot_runtime::record::RecordSink;
use balbot_runtime::stats::TickTiming;
use balbot_runtime::WaitMode;
use balbot_wire::clock::{monotonic_ns, sleep_until_ns};
use balbot_wire::ports::{PlantPorts, PortError};
use balbot_wire::services::ServiceNames;
use balbot_wire::wait::{self, EventWait};
use balbot_wire::{plant_time_ns, state_flags, torque_flags, StateSample, TorqueCommand, NO_COMMAND};
use nalgebra::Vector2;
use serde::{Deserialize, Serialize};
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Duration;

/// How long lockstep mode waits for one answer before it declares the
/// controller gone.
const LOCKSTEP_ANSWER_TIMEOUT_NS: u64 = 5_000_000_000;
/// Spin mode: how long before a tick the plant stops sleeping and spins,
/// unless told otherwise (capped at a quarter period: longer spins measured
/// worse at 10 kHz on a 2-vCPU VM, and a SCHED_FIFO plant must stay under
/// the RT throttling budget) [ns]. Covers a VM's typical timer
/// wake-up latency.
pub const DEFAULT_SPIN_MARGIN_NS: u64 = 200_000;
/// `next-tick`: the answer to state k must be in by tick k + 1 less this
/// margin, unless told otherwise (capped at a twentieth of the period) [ns].
/// It leaves the plant time to take the sample before the tick it applies at.
pub const DEFAULT_APPLY_MARGIN_NS: u64 = 20_000;
/// How long a lockstep plant waits for its record writer before it drops
/// a row (a writer that stopped draining: its error is reported).
const LOCKSTEP_WRITER_PATIENCE: std::time::Duration = std::time::Duration::from_secs(5);

/// Longest single block on the wake-up event in lockstep, so a stop request is seen.
const MAX_EVENT_WAIT_NS: u64 = 100_000_000;
/// Tick records the ring holds: 3.3 s at 10 kHz of slack for a stalled disk.
pub const TICK_RING_CAPACITY: usize = 32_768;
/// Events the ring holds (safe-mode transitions, overruns).
pub const EVENT_RING_CAPACITY: usize = 1_024;

#[derive(Debug, thiserror::Error)]
pub enum PlantError {
    #[error(transparent)]
    Ports(#[from] PortError),
    #[error("iceoryx2 {what}: {detail}")]
    Ipc { what: &'static str, detail: String },
    #[error(transparent)]
    Backend(#[from] BackendError),
    #[error("no controller connected to robot instance `{instance}` within {waited_s:.1} s")]
    NoController { instance: String, waited_s: f64 },
    #[error("lockstep: no answer to state {seq} within {timeout_s:.1} s (controller gone?)")]
    LockstepTimeout { seq: u64, timeout_s: f64 },
}

fn ipc<E: core::fmt::Debug>(what: &'static str) -> impl FnOnce(E) -> PlantError {
    move |e| PlantError::Ipc { what, detail: format!("{e:?}") }
}

/// Loop settings.
#[derive(Debug, Clone)]
pub struct PlantConfig {
    pub names: ServiceNames,
    pub period_ns: u64,
    /// Ticks after tick 0; the run publishes states 0..=ticks (the last one
    /// FINAL). None: until stopped.
    pub ticks: Option<u64>,
    /// `same-tick`: answer deadline after the tick's scheduled start [ns].
    pub deadline_ns: u64,
    pub apply: ApplyMode,
    /// `next-tick`: the answer is due this long before the next tick [ns].
    pub apply_margin_ns: u64,
    pub wait: WaitMode,
    /// Wait for every answer, no clock: as fast as both processes go.
    pub lockstep: bool,
    /// Spin mode: sleep to this long before each tick, then spin [ns].
    pub spin_margin_ns: u64,
    /// How long to wait for a controller before the first tick [ns].
    pub startup_timeout_ns: u64,
    /// |α| beyond which the robot counts as fallen [rad].
    pub fall_limit_rad: f64,
    pub watchdog: WatchdogConfig,
    /// Commands beyond ±this are clamped to it, as a drive does (the robot's
    /// peak torque) [N·m].
    pub command_limit_nm: Option<f64>,
}

impl PlantConfig {
    /// When the answer to the state of the tick scheduled at `scheduled_ns` is due.
    pub fn answer_deadline_ns(&self, scheduled_ns: u64) -> u64 {
        match self.apply {
            ApplyMode::SameTick => scheduled_ns + self.deadline_ns,
            ApplyMode::NextTick => scheduled_ns + self.period_ns - self.apply_margin_ns.min(self.period_ns),
        }
    }
}

/// Counters of one run.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct PlantStats {
    pub period_ns: u64,
    /// When each answer is due, after the tick it answers [ns].
    pub deadline_ns: u64,
    pub apply: String,
    pub wait: String,
    pub lockstep: bool,
    /// CLOCK_MONOTONIC of tick 0's scheduled start [ns] (0 before the clock started).
    pub clock_start_ns: u64,
    /// States published (ticks + 1 for a full run, less skipped ticks).
    pub states_published: u64,
    /// Answers received before their deadline.
    pub answered_in_time: u64,
    /// Ticks whose answer was not there by the deadline (torque held).
    pub deadline_misses: u64,
    /// First tick that missed, if any.
    pub first_miss_tick: Option<u64>,
    /// Wake-ups one or more whole periods late, and the ticks they skipped.
    pub overruns: u64,
    pub skipped_ticks: u64,
    /// Answers that arrived after their deadline (ignored).
    pub late_answers: u64,
    /// Answers for a seq never published (ignored).
    pub foreign_answers: u64,
    /// Commands refused: a non-finite torque (torque held).
    pub rejected_commands: u64,
    /// Commands refused: a publish time stamp from the future (torque held).
    pub future_commands: u64,
    /// Commands beyond the drive's peak torque, clamped to it.
    pub clamped_commands: u64,
    /// Watchdog: times safe mode was entered, left, and ticks spent in it.
    pub safe_mode_entries: u64,
    pub safe_mode_exits: u64,
    pub safe_mode_ticks: u64,
    pub first_safe_tick: Option<u64>,
    pub last_resume_tick: Option<u64>,
    /// Longest run of consecutive ticks without a valid command.
    pub longest_invalid_streak: u64,
    /// Commands the controller flagged (singular, input rejected).
    pub flagged_commands: u64,
    /// Ticks a drive limit changed the command.
    pub saturated_ticks: u64,
    /// Ticks with |α| beyond the fall limit.
    pub fallen_ticks: u64,
    /// Ticks for which no answer arrived at all, in time or late.
    pub seq_gaps: u64,
    /// Tick records the ring had no room for: rows missing from trajectory.csv.
    pub dropped_records: u64,
    /// Events the ring had no room for: lines missing from plant-events.csv.
    pub dropped_events: u64,
    pub stopped_by_signal: bool,
    /// CPU time of the loop thread and of the whole process over the run [ns].
    pub cpu_loop: CpuTime,
    pub cpu_process: CpuTime,
    /// Resident memory before and after the loop [kB].
    pub rss_start_kb: Option<u64>,
    pub rss_end_kb: Option<u64>,
}

impl PlantStats {
    /// Add a later session's counters (the launcher's merged report).
    pub fn absorb(&mut self, later: &PlantStats) {
        let sum = |a: &mut u64, b: u64| *a += b;
        sum(&mut self.states_published, later.states_published);
        sum(&mut self.answered_in_time, later.answered_in_time);
        sum(&mut self.deadline_misses, later.deadline_misses);
        sum(&mut self.overruns, later.overruns);
        sum(&mut self.skipped_ticks, later.skipped_ticks);
        sum(&mut self.late_answers, later.late_answers);
        sum(&mut self.foreign_answers, later.foreign_answers);
        sum(&mut self.rejected_commands, later.rejected_commands);
        sum(&mut self.future_commands, later.future_commands);
        sum(&mut self.clamped_commands, later.clamped_commands);
        sum(&mut self.safe_mode_entries, later.safe_mode_entries);
        sum(&mut self.safe_mode_exits, later.safe_mode_exits);
        sum(&mut self.safe_mode_ticks, later.safe_mode_ticks);
        sum(&mut self.flagged_commands, later.flagged_commands);
        sum(&mut self.saturated_ticks, later.saturated_ticks);
        sum(&mut self.fallen_ticks, later.fallen_ticks);
        sum(&mut self.seq_gaps, later.seq_gaps);
        sum(&mut self.dropped_records, later.dropped_records);
        sum(&mut self.dropped_events, later.dropped_events);
        self.first_miss_tick = self.first_miss_tick.or(later.first_miss_tick);
        self.first_safe_tick = self.first_safe_tick.or(later.first_safe_tick);
        self.last_resume_tick = later.last_resume_tick.or(self.last_resume_tick);
        self.longest_invalid_streak = self.longest_invalid_streak.max(later.longest_invalid_streak);
        self.stopped_by_signal |= later.stopped_by_signal;
        self.cpu_loop.add(&later.cpu_loop);
        self.cpu_process.add(&later.cpu_process);
        self.rss_end_kb = later.rss_end_kb;
    }
}

/// Latency histograms of the plant side [ns].
#[derive(Debug, Clone, Default)]
pub struct PlantLatency {
    /// State publish → answering torque received.
    pub round_trip: Latency,
    /// Actual wake-up − scheduled tick start.
    pub jitter: Latency,
    /// Wake-up after an unanswered deadline − the deadline.
    pub deadline_overshoot: Latency,
}

/// Where the loop's records go.
pub struct PlantSinks {
    pub ticks: RecordSink<TickRecord>,
    pub events: RecordSink<PlantEvent>,
    /// Per-tick timings to the stats service's writer (discarded by default).
    pub stats: RecordSink<TickTiming>,
}

impl PlantSinks {
    /// Records to nowhere (tests).
    pub fn discard() -> std::io::Result<Self> {
        Ok(Self {
            ticks: RecordSink::discard(1024)?,
            events: RecordSink::discard(64)?,
            stats: RecordSink::discard(64)?,
        })
    }
}

/// An answer received for the current tick.
#[derive(Debug, Clone, Copy)]
pub struct Answer {
    pub command: TorqueCommand,
    pub receive_ns: u64,
}

/// next-tick: a tick whose answer is still to come.
#[derive(Debug, Clone, Copy)]
struct Pending {
    seq: u64,
    publish_ns: u64,
    scheduled_ns: u64,
    /// Its row, waiting for the trace the answer carries.
    record: TickRecord,
}

/// The plant's decision for one period: what the drives get.
#[derive(Debug, Clone, Copy)]
struct Decision {
    command: Vector2<f64>,
    /// The seq of the state whose answer it is; [`NO_COMMAND`] for the
    /// drives' own (zero before the first answer, safe torque).
    seq: u64,
    trace: Option<ControlTrace>,
}

impl Default for Decision {
    fn default() -> Self {
        Self { command: Vector2::zeros(), seq: NO_COMMAND, trace: None }
    }
}

/// What the drives did over one period, reported with the next state.
#[derive(Debug, Clone, Copy)]
struct AppliedRecord {
    seq: u64,
    tau_nm: Vector2<f64>,
}

pub struct PlantLoop<B: Backend> {
    cfg: PlantConfig,
    ports: PlantPorts,
    backend: B,
    pub stats: PlantStats,
    pub latency: PlantLatency,
    sinks: PlantSinks,
    held_tau: Vector2<f64>,
    /// The seq of the command behind `held_tau` ([`NO_COMMAND`] before the first).
    held_seq: u64,
    /// What the drives did over the period that ends at the next tick.
    last_applied: AppliedRecord,
    /// Flags the next state carries (decided or applied since the last one).
    next_flags: u32,
    final_seq: Option<u64>,
    watchdog: Watchdog,
    invalid_streak: u64,
    last_valid_tick: Option<u64>,
    rearm: Option<std::sync::Arc<AtomicBool>>,
    event_wait: EventWait,
    /// This tick's latencies, for the stats service.
    tick_timing: TickTiming,
}

impl<B: Backend> PlantLoop<B> {
    /// Configure the backend, create node, services and ports.
    pub fn new(cfg: PlantConfig, mut backend: B, sinks: PlantSinks) -> Result<Self, PlantError> {
        backend.configure(cfg.period_ns)?;
        let ports = PlantPorts::open("plant", &cfg.names)?;
        let stats = PlantStats {
            period_ns: cfg.period_ns,
            deadline_ns: cfg.answer_deadline_ns(0),
            apply: cfg.apply.name().to_string(),
            wait: cfg.wait.name().to_string(),
            lockstep: cfg.lockstep,
            ..PlantStats::default()
        };
        let watchdog = Watchdog::new(cfg.watchdog);
        let event_wait = EventWait::calibrated();
        Ok(Self {
            final_seq: cfg.ticks,
            cfg,
            ports,
            backend,
            stats,
            latency: PlantLatency::default(),
            sinks,
            held_tau: Vector2::zeros(),
            held_seq: NO_COMMAND,
            last_applied: AppliedRecord { seq: NO_COMMAND, tau_nm: Vector2::zeros() },
            next_flags: 0,
            watchdog,
            invalid_streak: 0,
            last_valid_tick: None,
            rearm: None,
            event_wait,
            tick_timing: TickTiming::default(),
        })
    }

    /// A flag (set by SIGUSR1) that re-arms a latched watchdog.
    pub fn set_rearm_flag(&mut self, flag: std::sync::Arc<AtomicBool>) {
        self.rearm = Some(flag);
    }

    pub fn backend(&self) -> &B {
        &self.backend
    }

    /// A controller publishes torques on this instance (it creates its state
    /// subscriber first, its torque publisher last).
    pub fn controller_connected(&self) -> bool {
        self.ports.services.controller_connected()
    }

    /// Block until a controller is connected.
    pub fn wait_for_controller(&self, stop: &AtomicBool) -> Result<(), PlantError> {
        let start = monotonic_ns();
        while !self.controller_connected() {
            if stop.load(Ordering::Relaxed) {
                return Ok(());
            }
            if monotonic_ns() - start > self.cfg.startup_timeout_ns {
                return Err(PlantError::NoController {
                    instance: self.cfg.names.instance.clone(),
                    waited_s: self.cfg.startup_timeout_ns as f64 * 1e-9,
                });
            }
            std::thread::sleep(Duration::from_millis(1));
        }
        Ok(())
    }

    /// The whole run: wait for a controller, tick to the end or until `stop`,
    /// then let the record writers finish.
    pub fn run(&mut self, stop: &AtomicBool) -> Result<(), PlantError> {
        self.wait_for_controller(stop)?;
        self.backend.activate()?;
        let (cpu_loop, cpu_process) = (CpuTime::thread(), CpuTime::process());
        let result = self.ticks(stop);
        self.stats.cpu_loop = CpuTime::thread().since(&cpu_loop);
        self.stats.cpu_process = CpuTime::process().since(&cpu_process);
        self.backend.deactivate();
        result
    }

    /// Stop the record writers once everything is in the rings; returns the
    /// first write error, if any.
    pub fn finish_records(&mut self) -> Option<String> {
        self.stats.dropped_records = self.sinks.ticks.dropped();
        self.stats.dropped_events = self.sinks.events.dropped();
        let ticks = self.sinks.ticks.finish();
        let events = self.sinks.events.finish();
        ticks.error.or(events.error)
    }

    fn is_final(&self, seq: u64) -> bool {
        self.final_seq.is_some_and(|f| seq >= f)
    }

    fn ticks(&mut self, stop: &AtomicBool) -> Result<(), PlantError> {
        let period = self.cfg.period_ns;
        wait::drain_events(&self.ports.torque_ready);
        // First tick one period from now: the controller is connected and warm.
        let start = monotonic_ns() + period;
        self.stats.clock_start_ns = start;
        self.sinks.events.push(PlantEvent::ClockStarted { clock_start_ns: start });
        let mut seq = 0u64;
        // next-tick: the tick before, whose answer is collected at this one.
        let mut previous: Option<Pending> = None;
        loop {
            if stop.load(Ordering::Relaxed) && !self.is_final(seq) {
                // Finish cleanly: this tick becomes the last one.
                self.final_seq = Some(seq);
                self.stats.stopped_by_signal = true;
            }
            let mut scheduled = start + seq * period;
            if !self.cfg.lockstep {
                self.sleep_until_tick(scheduled);
                let now = monotonic_ns();
                if let Some(skip) = self.overrun(seq, now.saturating_sub(scheduled) / period) {
                    seq += skip;
                    scheduled = start + seq * period;
                }
                self.latency.jitter.record_ns(now.saturating_sub(scheduled));
                self.tick_timing.jitter_ns = now.saturating_sub(scheduled);
            }
            let state = self.backend.read(seq)?;
            let decision = match self.cfg.apply {
                ApplyMode::SameTick => None,
                // The answer to the previous state was due by now; before the
                // first answer the drives hold zero.
                ApplyMode::NextTick => Some(match previous.take() {
                    Some(p) => self.collect_previous(p, &state, stop)?,
                    None => Decision::default(),
                }),
            };
            let publish_ns = self.publish_state(seq, &state)?;
            let decision = match decision {
                Some(d) => d,
                None => {
                    let deadline = (!self.cfg.lockstep).then(|| scheduled + self.cfg.deadline_ns);
                    let answer = self.await_answer(seq, deadline, stop)?;
                    self.decide(seq, publish_ns, answer, &state)
                }
            };
            let applied = self.apply(&decision, &state)?;
            self.push_timing();
            let record = self.tick_record(seq, &state, applied, decision.trace);
            match self.cfg.apply {
                ApplyMode::SameTick => {
                    self.push_record(record);
                }
                // The row waits for the trace of this state's answer.
                ApplyMode::NextTick => previous = Some(Pending { seq, publish_ns, scheduled_ns: scheduled, record }),
            }
            if self.is_final(seq) {
                break;
            }
            seq += 1;
        }
        if let Some(p) = previous {
            // The final state's answer is never applied, but counted and recorded.
            if !self.cfg.lockstep {
                self.sleep_until_tick(p.scheduled_ns + period);
            }
            let state = p.record.state;
            self.collect_previous(p, &state, stop)?;
        }
        self.collect_late_answers();
        Ok(())
    }

    /// next-tick: the answer to the previous tick's state, due by this tick
    /// less the margin: judge it, record that tick's row with its trace.
    fn collect_previous(&mut self, p: Pending, state: &RobotState, stop: &AtomicBool) -> Result<Decision, PlantError> {
        let answer = if self.cfg.lockstep {
            self.await_answer(p.seq, None, stop)?
        } else {
            self.collect_answer(p.seq, self.cfg.answer_deadline_ns(p.scheduled_ns))
        };
        let decision = self.decide(p.seq, p.publish_ns, answer, state);
        self.push_record(TickRecord { trace: decision.trace, ..p.record });
        Ok(decision)
    }

    /// next-tick, real time: the answer to `seq` if it is in, published by
    /// `deadline_ns` (an answer published later is late, even if it made it
    /// in before this tick woke). No wait: this tick's own wake-up is the
    /// deadline's timer, so a tick costs one timer event, not two.
    fn collect_answer(&mut self, seq: u64, deadline_ns: u64) -> Option<Answer> {
        let now = monotonic_ns();
        match self.poll_answer(seq) {
            Some(a) if a.command.publish_time_ns <= deadline_ns => Some(a),
            late => {
                if late.is_some() {
                    self.stats.late_answers += 1;
                }
                self.latency.deadline_overshoot.record_ns(now.saturating_sub(deadline_ns));
                None
            }
        }
    }

    /// Woke `periods_late` whole periods after tick `seq`'s start: skip to the
    /// latest tick boundary (never past the final tick). Returns the ticks skipped.
    fn overrun(&mut self, seq: u64, periods_late: u64) -> Option<u64> {
        let skip = match self.final_seq {
            Some(f) => periods_late.min(f.saturating_sub(seq)),
            None => periods_late,
        };
        if skip == 0 {
            return None;
        }
        self.stats.overruns += 1;
        self.stats.skipped_ticks += skip;
        self.next_flags |= state_flags::SKIPPED;
        self.sinks.events.push(PlantEvent::Overrun { tick: seq + skip, skipped: skip });
        Some(skip)
    }

    /// Answers still in flight count as late, not lost: collect them for a
    /// few periods (off the clock: the run is over).
    fn collect_late_answers(&mut self) {
        let settle_until = monotonic_ns() + 4 * self.cfg.period_ns;
        let after_last = self.final_seq.map_or(u64::MAX, |f| f + 1);
        while self.stats.answered_in_time + self.stats.late_answers < self.stats.states_published
            && monotonic_ns() < settle_until
        {
            let _ = self.poll_answer(after_last);
            std::thread::yield_now();
        }
        self.stats.seq_gaps =
            self.stats.states_published.saturating_sub(self.stats.answered_in_time + self.stats.late_answers);
    }

    /// Event mode: one absolute sleep. Spin mode: sleep to the margin, spin the rest.
    fn sleep_until_tick(&self, scheduled_ns: u64) {
        match self.cfg.wait {
            WaitMode::Event => sleep_until_ns(scheduled_ns),
            WaitMode::Spin => {
                sleep_until_ns(scheduled_ns.saturating_sub(self.cfg.spin_margin_ns));
                while monotonic_ns() < scheduled_ns {
                    core::hint::spin_loop();
                }
            }
        }
    }

    /// Loan a state sample, write it in place, send it, wake the controller.
    /// Returns the publish time [ns].
    pub fn publish_state(&mut self, seq: u64, state: &RobotState) -> Result<u64, PlantError> {
        let mut flags = core::mem::take(&mut self.next_flags);
        if self.cfg.lockstep {
            flags |= state_flags::LOCKSTEP;
        }
        if state.alpha().abs() > self.cfg.fall_limit_rad {
            flags |= state_flags::FALLEN;
        }
        if self.is_final(seq) {
            flags |= state_flags::FINAL;
        }
        let state_pub = &self.ports.state;
        let sample = alloc_audit::upstream(|| state_pub.loan_uninit()).map_err(ipc("loan state"))?;
        let publish_ns = monotonic_ns();
        let sample = sample.write_payload(StateSample {
            seq,
            plant_time_ns: plant_time_ns(seq, self.cfg.period_ns),
            publish_time_ns: publish_ns,
            q: state.q.into(),
            eta: state.eta.into(),
            alpha_dot: state.alpha_dot,
            period_ns: self.cfg.period_ns,
            applied_seq: self.last_applied.seq,
            delivered_tau_nm: self.last_applied.tau_nm.into(),
            flags,
            drive_status: self.backend.drive_status(),
        });
        sample.send().map_err(ipc("send state"))?;
        self.ports.state_ready.notify().map_err(ipc("notify state"))?;
        self.stats.states_published += 1;
        Ok(publish_ns)
    }

    /// Take every torque sample waiting; return the one answering `seq`.
    pub fn poll_answer(&mut self, seq: u64) -> Option<Answer> {
        let mut found = None;
        while let Ok(Some(sample)) = self.ports.torque.receive() {
            let command = *sample;
            if command.seq == seq && found.is_none() {
                found = Some(Answer { command, receive_ns: monotonic_ns() });
            } else if command.seq < seq {
                self.stats.late_answers += 1;
            } else {
                self.stats.foreign_answers += 1;
            }
        }
        found
    }

    /// Wait for the answer to `seq` until `deadline_ns` (None: lockstep).
    /// An unanswered real-time wait ends at the deadline, within the OS
    /// timer's lateness, in either wait mode.
    fn await_answer(
        &mut self,
        seq: u64,
        deadline_ns: Option<u64>,
        stop: &AtomicBool,
    ) -> Result<Option<Answer>, PlantError> {
        let started = monotonic_ns();
        loop {
            if let Some(answer) = self.poll_answer(seq) {
                return Ok(Some(answer));
            }
            let now = monotonic_ns();
            let wait_until = match deadline_ns {
                Some(d) if now >= d => {
                    self.latency.deadline_overshoot.record_ns(now - d);
                    return Ok(None);
                }
                Some(d) => d,
                None => {
                    if now - started > LOCKSTEP_ANSWER_TIMEOUT_NS {
                        return Err(PlantError::LockstepTimeout {
                            seq,
                            timeout_s: LOCKSTEP_ANSWER_TIMEOUT_NS as f64 * 1e-9,
                        });
                    }
                    if stop.load(Ordering::Relaxed) && !self.is_final(seq) {
                        return Ok(None);
                    }
                    now + MAX_EVENT_WAIT_NS
                }
            };
            match self.cfg.wait {
                WaitMode::Spin => core::hint::spin_loop(),
                WaitMode::Event => {
                    self.event_wait.until(&self.ports.torque_ready, wait_until);
                }
            }
        }
    }

    /// Judge the answer (or its absence), run the watchdog: what the drives
    /// get for the coming period, and the flags the next published state carries.
    fn decide(&mut self, seq: u64, publish_ns: u64, answer: Option<Answer>, state: &RobotState) -> Decision {
        let mut flags = 0;
        let mut trace = None;
        let mut valid = false;
        match answer {
            Some(a) => {
                self.stats.answered_in_time += 1;
                // same-tick: until the plant had it; next-tick: until the
                // controller published it (the plant takes it at the next tick).
                let answered_ns = match self.cfg.apply {
                    ApplyMode::SameTick => a.receive_ns,
                    ApplyMode::NextTick => a.command.publish_time_ns,
                };
                self.latency.round_trip.record_ns(answered_ns.saturating_sub(publish_ns));
                self.tick_timing.round_trip_ns = answered_ns.saturating_sub(publish_ns);
                let c = &a.command;
                match judge(c, a.receive_ns, self.cfg.command_limit_nm) {
                    Verdict::Apply { tau_nm, clamped } => {
                        if clamped {
                            self.stats.clamped_commands += 1;
                            flags |= state_flags::SATURATED;
                        }
                        self.held_tau = tau_nm;
                        self.held_seq = c.seq;
                        valid = true;
                    }
                    Verdict::NonFinite => self.stats.rejected_commands += 1,
                    Verdict::FromFuture => self.stats.future_commands += 1,
                }
                if c.flags & torque_flags::ZERO_TORQUE != 0 {
                    self.stats.flagged_commands += 1;
                }
                trace = Some(ControlTrace::of_command(c));
            }
            None => {
                self.stats.deadline_misses += 1;
                self.stats.first_miss_tick.get_or_insert(seq);
                flags |= state_flags::DEADLINE_MISSED;
            }
        }
        if valid {
            self.invalid_streak = 0;
            self.last_valid_tick = Some(seq);
        } else {
            self.invalid_streak += 1;
            self.stats.longest_invalid_streak = self.stats.longest_invalid_streak.max(self.invalid_streak);
        }

        if self.rearm.as_ref().is_some_and(|f| f.swap(false, Ordering::Relaxed)) {
            self.watchdog.request_rearm();
        }
        match self.watchdog.tick(valid) {
            Transition::EnteredSafeMode => {
                self.stats.safe_mode_entries += 1;
                self.stats.first_safe_tick.get_or_insert(seq);
                self.sinks
                    .events
                    .push(PlantEvent::SafeModeEntered { tick: seq, last_valid_tick: self.last_valid_tick });
            }
            Transition::Resumed { good_streak } => {
                self.stats.safe_mode_exits += 1;
                self.stats.last_resume_tick = Some(seq);
                let first_valid_tick = seq + 1 - u64::from(good_streak).min(seq + 1);
                self.sinks.events.push(PlantEvent::SafeModeLeft { tick: seq, first_valid_tick });
            }
            Transition::None => {}
        }
        let (command, command_seq) = if self.watchdog.is_safe() {
            flags |= state_flags::SAFE_MODE;
            self.stats.safe_mode_ticks += 1;
            (self.watchdog.safe_torque(state), NO_COMMAND)
        } else {
            (self.held_tau, self.held_seq)
        };
        // The next state published carries them: DEADLINE_MISSED on state k
        // says the answer to state k − 1 missed, in either apply mode.
        self.next_flags |= flags;
        Decision { command, seq: command_seq, trace }
    }

    /// Hand the decision to the drives; returns what they deliver.
    fn apply(&mut self, decision: &Decision, state: &RobotState) -> Result<Vector2<f64>, PlantError> {
        if state.alpha().abs() > self.cfg.fall_limit_rad {
            self.stats.fallen_ticks += 1;
        }
        // The final tick is applied too (the drives hold it until deactivate),
        // so its row carries what the drives delivered, as `balbot sim` records.
        let applied = self.backend.write(&decision.command)?;
        if applied.saturated {
            self.next_flags |= state_flags::SATURATED;
            self.stats.saturated_ticks += 1;
        }
        self.last_applied = AppliedRecord { seq: decision.seq, tau_nm: applied.tau_nm };
        Ok(applied.tau_nm)
    }

    /// A tick's row to its writer. In real time the ring never blocks (a
    /// full one drops and counts); in lockstep there is no clock to keep,
    /// so the loop waits for the writer rather than lose a row.
    fn push_record(&mut self, record: TickRecord) {
        if self.cfg.lockstep {
            self.sinks.ticks.push_waiting(record, LOCKSTEP_WRITER_PATIENCE);
        } else {
            self.sinks.ticks.push(record);
        }
    }

    /// This tick's latencies and the counters after it, to the stats
    /// writer (a copy into a ring: no work here), then reset for the next.
    fn push_timing(&mut self) {
        let s = &self.stats;
        let t = TickTiming {
            ticks: s.states_published,
            answered: s.answered_in_time,
            misses: s.deadline_misses,
            skipped: s.skipped_ticks,
            safe_mode_entries: s.safe_mode_entries,
            safe_mode_ticks: s.safe_mode_ticks,
            rejected_inputs: s.rejected_commands + s.future_commands,
            ..self.tick_timing
        };
        self.sinks.stats.push(t);
        self.tick_timing = TickTiming::default();
    }

    fn tick_record(
        &self,
        seq: u64,
        state: &RobotState,
        tau_nm: Vector2<f64>,
        trace: Option<ControlTrace>,
    ) -> TickRecord {
        let t_s = balbot_wire::ns_to_s(plant_time_ns(seq, self.cfg.period_ns));
        let recorded = self.backend.ground_truth().unwrap_or(*state);
        TickRecord { t_s, state: recorded, tau_nm, trace, alpha_measured_rad: state.alpha() }
    }
}
