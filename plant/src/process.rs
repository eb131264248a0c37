//! The plant process's loop: the robot's clock. Every tick k it publishes
//! state k (loaned in shared memory, written in place, sent), wakes the
//! controller, waits for the torque that answers seq k until the deadline,
//! applies it (or holds the previous one and counts a miss), and sleeps to
//! the absolute time of tick k + 1.
//!
//! Everything that allocates — node, services, ports, the record buffer —
//! happens in [`PlantLoop::new`]; the tick itself only touches preallocated
//! memory, the IPC and the clock.

use crate::backend::{Backend, BackendError};
use crate::trajectory::ControlTrace;
use crate::watchdog::{Transition, Watchdog, WatchdogConfig};
use balbot_interfaces::alloc_audit;
use balbot_interfaces::clock::{monotonic_ns, sleep_until_ns};
use balbot_interfaces::latency::Latency;
use balbot_interfaces::services::{self, ServiceError, ServiceNames, WaitMode};
use balbot_interfaces::wire::{
    plant_time_ns, state_flags, torque_flags, StateSample, TorqueCommand, FUTURE_TOLERANCE_NS,
};
use balbot_interfaces::RobotState;
use iceoryx2::node::Node;
use iceoryx2::port::listener::Listener;
use iceoryx2::port::notifier::Notifier;
use iceoryx2::port::publisher::{Publisher, PublisherCreateError};
use iceoryx2::port::subscriber::Subscriber;
use iceoryx2::prelude::*;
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
/// Longest single block on the wake-up event, so a stop request is seen.
const MAX_EVENT_WAIT_NS: u64 = 100_000_000;

#[derive(Debug, thiserror::Error)]
pub enum PlantError {
    #[error(transparent)]
    Service(#[from] ServiceError),
    #[error(
        "another plant or hardware adapter already publishes state for robot instance `{0}` \
         (one state publisher per instance); stop it or use another --instance"
    )]
    SecondPublisher(String),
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
    /// Ticks after tick 0; the run publishes states 0..=ticks (the last one FINAL).
    pub ticks: u64,
    /// Answer deadline after the tick's scheduled start [ns].
    pub deadline_ns: u64,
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

/// Counters of one run.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct PlantStats {
    pub period_ns: u64,
    pub deadline_ns: u64,
    pub wait: String,
    pub lockstep: bool,
    /// States published (ticks + 1 for a full run).
    pub states_published: u64,
    /// Answers received before their deadline.
    pub answered_in_time: u64,
    /// Ticks whose answer was not there by the deadline (torque held).
    pub deadline_misses: u64,
    /// First tick that missed, if any.
    pub first_miss_tick: Option<u64>,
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
    pub stopped_by_signal: bool,
    /// Resident memory before and after the loop [kB].
    pub rss_start_kb: Option<u64>,
    pub rss_end_kb: Option<u64>,
}

/// What one tick recorded (contact forces are computed after the run).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct TickRecord {
    pub t_s: f64,
    pub state: RobotState,
    pub tau_nm: Vector2<f64>,
    pub trace: Option<ControlTrace>,
}

/// Latency histograms of the plant side [ns].
#[derive(Debug, Clone, Default)]
pub struct PlantLatency {
    /// State publish → answering torque received.
    pub round_trip: Latency,
    /// Actual wake-up − scheduled tick start.
    pub jitter: Latency,
}

struct Ports {
    state_pub: Publisher<ipc::Service, StateSample, ()>,
    torque_sub: Subscriber<ipc::Service, TorqueCommand, ()>,
    state_ready: Notifier<ipc::Service>,
    torque_ready: Listener<ipc::Service>,
    torque_service: services::TorqueService,
    state_service: services::StateService,
    _events: (services::EventService, services::EventService),
    _node: Node<ipc::Service>,
}

/// An answer received for the current tick.
#[derive(Debug, Clone, Copy)]
pub struct Answer {
    pub command: TorqueCommand,
    pub receive_ns: u64,
}

pub struct PlantLoop<B: Backend> {
    cfg: PlantConfig,
    ports: Ports,
    backend: B,
    pub stats: PlantStats,
    pub latency: PlantLatency,
    records: Vec<TickRecord>,
    held_tau: Vector2<f64>,
    last_flags: u32,
    final_seq: u64,
    watchdog: Watchdog,
    invalid_streak: u64,
    rearm: Option<std::sync::Arc<AtomicBool>>,
}

impl<B: Backend> PlantLoop<B> {
    /// Configure the backend, create node, services and ports, preallocate.
    pub fn new(cfg: PlantConfig, mut backend: B) -> Result<Self, PlantError> {
        backend.configure(cfg.period_ns)?;
        let node = services::create_node("plant", &cfg.names)?;
        let state_service = services::state_service(&node, &cfg.names)?;
        let torque_service = services::torque_service(&node, &cfg.names)?;
        let state_event = services::event_service(&node, &cfg.names.state_ready)?;
        let torque_event = services::event_service(&node, &cfg.names.torque_ready)?;
        let state_pub = state_service.publisher_builder().create().map_err(|e| match e {
            PublisherCreateError::ExceedsMaxSupportedPublishers => {
                PlantError::SecondPublisher(cfg.names.instance.clone())
            }
            other => PlantError::Ipc { what: "state publisher", detail: format!("{other:?}") },
        })?;
        let torque_sub = torque_service.subscriber_builder().create().map_err(ipc("torque subscriber"))?;
        let state_ready = state_event.notifier_builder().create().map_err(ipc("state notifier"))?;
        let torque_ready = torque_event.listener_builder().create().map_err(ipc("torque listener"))?;
        let stats = PlantStats {
            period_ns: cfg.period_ns,
            deadline_ns: cfg.deadline_ns,
            wait: cfg.wait.name().to_string(),
            lockstep: cfg.lockstep,
            ..PlantStats::default()
        };
        let records = Vec::with_capacity(cfg.ticks as usize + 1);
        let cfg_watchdog = cfg.watchdog;
        Ok(Self {
            final_seq: cfg.ticks,
            cfg,
            ports: Ports {
                state_pub,
                torque_sub,
                state_ready,
                torque_ready,
                torque_service,
                state_service,
                _events: (state_event, torque_event),
                _node: node,
            },
            backend,
            stats,
            latency: PlantLatency::default(),
            records,
            held_tau: Vector2::zeros(),
            last_flags: 0,
            watchdog: Watchdog::new(cfg_watchdog),
            invalid_streak: 0,
            rearm: None,
        })
    }

    /// A flag (set by SIGUSR1) that re-arms a latched watchdog.
    pub fn set_rearm_flag(&mut self, flag: std::sync::Arc<AtomicBool>) {
        self.rearm = Some(flag);
    }

    pub fn backend(&self) -> &B {
        &self.backend
    }

    pub fn records(&self) -> &[TickRecord] {
        &self.records
    }

    /// A controller publishes torques on this instance and subscribes to its
    /// states (it creates its subscriber first, its publisher last).
    pub fn controller_connected(&self) -> bool {
        self.ports.torque_service.dynamic_config().number_of_publishers() > 0
            && self.ports.state_service.dynamic_config().number_of_subscribers() > 0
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

    /// The whole run: wait for a controller, tick to the end or until `stop`.
    pub fn run(&mut self, stop: &AtomicBool) -> Result<(), PlantError> {
        self.wait_for_controller(stop)?;
        self.backend.activate()?;
        let result = self.ticks(stop);
        self.backend.deactivate();
        result
    }

    fn ticks(&mut self, stop: &AtomicBool) -> Result<(), PlantError> {
        let period = self.cfg.period_ns;
        // First tick one period from now: the controller is connected and warm.
        let start = monotonic_ns() + period;
        let mut seq = 0u64;
        loop {
            if stop.load(Ordering::Relaxed) && seq < self.final_seq {
                // Finish cleanly: this tick becomes the last one.
                self.final_seq = seq;
                self.stats.stopped_by_signal = true;
            }
            let scheduled = start + seq * period;
            let deadline = if self.cfg.lockstep {
                None
            } else {
                self.sleep_until_tick(scheduled);
                self.latency.jitter.record_ns(monotonic_ns().saturating_sub(scheduled));
                Some(scheduled + self.cfg.deadline_ns)
            };
            let state = self.backend.read()?;
            let publish_ns = self.publish_state(seq, &state)?;
            let answer = self.await_answer(seq, deadline, stop)?;
            self.finish_tick(seq, &state, publish_ns, answer)?;
            if seq >= self.final_seq {
                break;
            }
            seq += 1;
        }
        // Answers still in flight count as late, not lost: collect them for a
        // few periods (off the clock: the run is over).
        let settle_until = monotonic_ns() + 4 * period;
        while self.stats.answered_in_time + self.stats.late_answers < self.stats.states_published
            && monotonic_ns() < settle_until
        {
            self.drain_late(self.final_seq + 1);
            std::thread::yield_now();
        }
        self.stats.seq_gaps =
            self.stats.states_published.saturating_sub(self.stats.answered_in_time + self.stats.late_answers);
        Ok(())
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
        let mut flags = self.last_flags;
        if self.cfg.lockstep {
            flags |= state_flags::LOCKSTEP;
        }
        if state.alpha().abs() > self.cfg.fall_limit_rad {
            flags |= state_flags::FALLEN;
        }
        if seq >= self.final_seq {
            flags |= state_flags::FINAL;
        }
        let state_pub = &self.ports.state_pub;
        let mut sample = alloc_audit::upstream(|| state_pub.loan_uninit()).map_err(ipc("loan state"))?;
        let publish_ns = monotonic_ns();
        sample.payload_mut().write(StateSample {
            seq,
            plant_time_ns: plant_time_ns(seq, self.cfg.period_ns),
            publish_time_ns: publish_ns,
            q: state.q.into(),
            eta: state.eta.into(),
            alpha_dot: state.alpha_dot,
            period_ns: self.cfg.period_ns,
            flags,
            reserved: 0,
        });
        // SAFETY: the payload was fully written just above.
        let sample = unsafe { sample.assume_init() };
        sample.send().map_err(ipc("send state"))?;
        self.ports.state_ready.notify().map_err(ipc("notify state"))?;
        self.stats.states_published += 1;
        Ok(publish_ns)
    }

    /// Take every torque sample waiting; return the one answering `seq`.
    pub fn poll_answer(&mut self, seq: u64) -> Option<Answer> {
        let mut found = None;
        while let Ok(Some(sample)) = self.ports.torque_sub.receive() {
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

    fn drain_late(&mut self, next_seq: u64) {
        let _ = self.poll_answer(next_seq);
    }

    /// Wait for the answer to `seq` until `deadline_ns` (None: lockstep).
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
            let remaining = match deadline_ns {
                Some(d) if now >= d => return Ok(None),
                Some(d) => d - now,
                None => {
                    if now - started > LOCKSTEP_ANSWER_TIMEOUT_NS {
                        return Err(PlantError::LockstepTimeout {
                            seq,
                            timeout_s: LOCKSTEP_ANSWER_TIMEOUT_NS as f64 * 1e-9,
                        });
                    }
                    if stop.load(Ordering::Relaxed) && seq < self.final_seq {
                        return Ok(None);
                    }
                    MAX_EVENT_WAIT_NS
                }
            };
            match self.cfg.wait {
                WaitMode::Spin => core::hint::spin_loop(),
                WaitMode::Event => services::wait_for_event(&self.ports.torque_ready, remaining.min(MAX_EVENT_WAIT_NS)),
            }
        }
    }

    /// Validate the answer (or hold the previous torque), run the watchdog,
    /// apply, record, advance.
    pub fn finish_tick(
        &mut self,
        seq: u64,
        state: &RobotState,
        publish_ns: u64,
        answer: Option<Answer>,
    ) -> Result<(), PlantError> {
        let mut flags = 0;
        let mut trace = None;
        let mut valid = false;
        match answer {
            Some(a) => {
                self.stats.answered_in_time += 1;
                self.latency.round_trip.record_ns(a.receive_ns.saturating_sub(publish_ns));
                let c = &a.command;
                if !c.tau_nm.iter().all(|v| v.is_finite()) {
                    self.stats.rejected_commands += 1;
                } else if c.publish_time_ns > a.receive_ns + FUTURE_TOLERANCE_NS {
                    self.stats.future_commands += 1;
                } else {
                    let mut tau = c.tau();
                    if let Some(limit) = self.cfg.command_limit_nm {
                        let clamped = tau.map(|t| t.clamp(-limit, limit));
                        if clamped != tau {
                            self.stats.clamped_commands += 1;
                            flags |= state_flags::SATURATED;
                        }
                        tau = clamped;
                    }
                    self.held_tau = tau;
                    valid = true;
                }
                if c.flags & torque_flags::ZERO_TORQUE != 0 {
                    self.stats.flagged_commands += 1;
                }
                trace = Some(ControlTrace {
                    alpha_d_rad: c.alpha_d_rad,
                    e_alpha_rad: c.e_alpha_rad,
                    e_eta_rad_s: c.e_eta_rad_s,
                });
            }
            None => {
                self.stats.deadline_misses += 1;
                self.stats.first_miss_tick.get_or_insert(seq);
                flags |= state_flags::DEADLINE_MISSED;
            }
        }
        if valid {
            self.invalid_streak = 0;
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
            }
            Transition::Resumed => {
                self.stats.safe_mode_exits += 1;
                self.stats.last_resume_tick = Some(seq);
            }
            Transition::None => {}
        }
        let command = if self.watchdog.is_safe() {
            flags |= state_flags::SAFE_MODE;
            self.stats.safe_mode_ticks += 1;
            self.watchdog.safe_torque(state)
        } else {
            self.held_tau
        };

        if state.alpha().abs() > self.cfg.fall_limit_rad {
            self.stats.fallen_ticks += 1;
        }
        let t_s = balbot_interfaces::wire::ns_to_s(plant_time_ns(seq, self.cfg.period_ns));
        // The final tick is applied too (the drives hold it until deactivate),
        // so its row carries what the drives delivered, as `balbot sim` records.
        let applied = self.backend.write(&command)?;
        if applied.saturated {
            flags |= state_flags::SATURATED;
            self.stats.saturated_ticks += 1;
        }
        let applied = applied.tau_nm;
        if self.records.len() < self.records.capacity() {
            let recorded = self.backend.ground_truth().unwrap_or(*state);
            self.records.push(TickRecord { t_s, state: recorded, tau_nm: applied, trace });
        }
        self.last_flags = flags;
        Ok(())
    }
}
