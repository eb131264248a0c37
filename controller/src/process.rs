//! The controller process's loop: wait for a state (event or spin), validate
//! it, run the law, publish the torque zero-copy, wake the plant.
//!
//! Node, services, ports and histograms are created in
//! [`ControllerLoop::new`]; serving a state touches only preallocated
//! memory, the IPC and the clock.

use crate::controller::Controller;
use crate::law::LawStatus;
use balbot_interfaces::alloc_audit;
use balbot_interfaces::clock::{monotonic_ns, sleep_until_ns};
use balbot_interfaces::latency::Latency;
use balbot_interfaces::services::{self, ServiceError, ServiceNames, WaitMode};
use balbot_interfaces::wire::{state_flags, torque_flags, StateSample, TorqueCommand, FUTURE_TOLERANCE_NS};
use iceoryx2::identifiers::UniquePublisherId;
use iceoryx2::node::Node;
use iceoryx2::port::listener::Listener;
use iceoryx2::port::notifier::Notifier;
use iceoryx2::port::publisher::{Publisher, PublisherCreateError};
use iceoryx2::port::subscriber::Subscriber;
use iceoryx2::prelude::*;
use serde::{Deserialize, Serialize};
use std::sync::atomic::{AtomicBool, Ordering};

/// Longest single block on the wake-up event, so a stop request is seen.
const MAX_EVENT_WAIT_NS: u64 = 100_000_000;

#[derive(Debug, thiserror::Error)]
pub enum ControllerError {
    #[error(transparent)]
    Service(#[from] ServiceError),
    #[error(
        "another controller already publishes torques for robot instance `{0}` \
         (one torque publisher per instance); stop it or use another --instance"
    )]
    SecondController(String),
    #[error("iceoryx2 {what}: {detail}")]
    Ipc { what: &'static str, detail: String },
}

fn ipc<E: core::fmt::Debug>(what: &'static str) -> impl FnOnce(E) -> ControllerError {
    move |e| ControllerError::Ipc { what, detail: format!("{e:?}") }
}

#[derive(Debug, Clone)]
pub struct ControllerConfig {
    pub names: ServiceNames,
    pub wait: WaitMode,
    /// Spin mode only: after an answer, sleep until this share of the period
    /// before the next state is due, then spin (0: spin all the time). Keeps
    /// a SCHED_FIFO spinner under the kernel's RT throttling budget.
    pub spin_guard_frac: f64,
    /// Exit after answering a state flagged FINAL.
    pub exit_on_final: bool,
    /// No state for this many periods counts as an outage (plant gone).
    pub state_timeout_periods: u32,
    /// |α| beyond which the robot is down: zero torque [rad].
    pub fall_limit_rad: f64,
}

/// Counters of one run.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct ControllerStats {
    pub wait: String,
    pub states_received: u64,
    pub torques_published: u64,
    /// States never seen: jumps in the received seq.
    pub seq_gaps: u64,
    /// States with a seq not above the last one (repeated or backwards).
    pub stale_states: u64,
    /// States with a non-finite value (answered with zero torque, flagged).
    pub rejected_states: u64,
    /// States with a publish time stamp from the future (zero torque, flagged).
    pub future_states: u64,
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
    /// Stretches of more than `state_timeout_periods` without a state.
    pub outages: u64,
    /// Longest gap between two states across an outage [ns].
    pub longest_outage_ns: u64,
    pub final_seen: bool,
    pub stopped_by_signal: bool,
    /// Resident memory before and after the loop [kB].
    pub rss_start_kb: Option<u64>,
    pub rss_end_kb: Option<u64>,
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

struct Ports {
    state_sub: Subscriber<ipc::Service, StateSample, ()>,
    torque_pub: Publisher<ipc::Service, TorqueCommand, ()>,
    torque_ready: Notifier<ipc::Service>,
    state_ready: Listener<ipc::Service>,
    _services: (services::StateService, services::TorqueService),
    _events: (services::EventService, services::EventService),
    _node: Node<ipc::Service>,
}

pub struct ControllerLoop {
    cfg: ControllerConfig,
    ports: Ports,
    controller: Controller,
    pub stats: ControllerStats,
    pub latency: ControllerLatency,
    last_seq: Option<u64>,
    last_origin: Option<UniquePublisherId>,
    last_receive_ns: Option<u64>,
    last_period_ns: u64,
    in_outage: bool,
    next_due_ns: Option<u64>,
}

/// What serving one state did.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Served {
    Answered { seq: u64, final_state: bool },
    Ignored,
}

impl ControllerLoop {
    pub fn new(cfg: ControllerConfig, controller: Controller) -> Result<Self, ControllerError> {
        let node = services::create_node("controller", &cfg.names)?;
        let state_service = services::state_service(&node, &cfg.names)?;
        let torque_service = services::torque_service(&node, &cfg.names)?;
        let state_event = services::event_service(&node, &cfg.names.state_ready)?;
        let torque_event = services::event_service(&node, &cfg.names.torque_ready)?;
        // Receiving side first: the plant starts its clock once our torque
        // publisher exists, and its first state must find us listening.
        let state_sub = state_service.subscriber_builder().create().map_err(ipc("state subscriber"))?;
        let state_ready = state_event.listener_builder().create().map_err(ipc("state listener"))?;
        let torque_ready = torque_event.notifier_builder().create().map_err(ipc("torque notifier"))?;
        let torque_pub = torque_service.publisher_builder().create().map_err(|e| match e {
            PublisherCreateError::ExceedsMaxSupportedPublishers => {
                ControllerError::SecondController(cfg.names.instance.clone())
            }
            other => ControllerError::Ipc { what: "torque publisher", detail: format!("{other:?}") },
        })?;
        let stats = ControllerStats { wait: cfg.wait.name().to_string(), ..ControllerStats::default() };
        Ok(Self {
            cfg,
            ports: Ports {
                state_sub,
                torque_pub,
                torque_ready,
                state_ready,
                _services: (state_service, torque_service),
                _events: (state_event, torque_event),
                _node: node,
            },
            controller,
            stats,
            latency: ControllerLatency::default(),
            last_seq: None,
            last_origin: None,
            last_receive_ns: None,
            last_period_ns: 0,
            in_outage: false,
            next_due_ns: None,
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
                return Ok(());
            }
            match self.serve_next()? {
                Some(Served::Answered { final_state: true, .. }) if self.cfg.exit_on_final => return Ok(()),
                Some(_) => {}
                None => {
                    self.check_outage(monotonic_ns());
                    self.wait_for_state();
                }
            }
        }
    }

    /// No state for `state_timeout_periods`: the plant is gone or stalled.
    /// Nothing is published meanwhile; the next state re-initialises η_r.
    fn check_outage(&mut self, now_ns: u64) {
        let (Some(last), false) = (self.last_receive_ns, self.in_outage) else { return };
        let limit = self.last_period_ns.saturating_mul(u64::from(self.cfg.state_timeout_periods));
        if now_ns.saturating_sub(last) > limit {
            self.in_outage = true;
            self.stats.outages += 1;
            // Off the hot path (nothing to serve); the first few and then every
            // hundredth, so a flapping link cannot flood the log.
            if self.stats.outages <= 3 || self.stats.outages.is_multiple_of(100) {
                eprintln!(
                    "balbot-controller: no state for {} periods (plant gone?): holding, will re-initialise \
                     on the next state ({} outage(s) so far)",
                    self.cfg.state_timeout_periods, self.stats.outages
                );
            }
        }
    }

    pub fn in_outage(&self) -> bool {
        self.in_outage
    }

    fn wait_for_state(&mut self) {
        match self.cfg.wait {
            WaitMode::Event => {
                // Wake by the outage limit at the latest, so an outage is seen in time.
                let limit = self.last_period_ns.saturating_mul(u64::from(self.cfg.state_timeout_periods));
                let timeout = if limit > 0 { limit.min(MAX_EVENT_WAIT_NS) } else { MAX_EVENT_WAIT_NS };
                services::wait_for_event(&self.ports.state_ready, timeout);
            }
            WaitMode::Spin => {
                if let Some(due) = self.next_due_ns.take() {
                    sleep_until_ns(due);
                }
                core::hint::spin_loop();
            }
        }
    }

    /// Take the oldest waiting state, if any, and answer it. States are
    /// answered in order, none skipped: a late answer is the plant's to
    /// discard, and η_r integrates over every interval.
    pub fn serve_next(&mut self) -> Result<Option<Served>, ControllerError> {
        let (sample, origin) = match self.ports.state_sub.receive() {
            Ok(Some(sample)) => (*sample, sample.origin()),
            Ok(None) => return Ok(None),
            Err(e) => return Err(ControllerError::Ipc { what: "receive state", detail: format!("{e:?}") }),
        };
        let receive_ns = monotonic_ns();
        self.stats.states_received += 1;
        self.serve(&sample, origin, receive_ns).map(Some)
    }

    /// Validate one state, run the law, publish and notify.
    pub fn serve(
        &mut self,
        sample: &StateSample,
        origin: UniquePublisherId,
        receive_ns: u64,
    ) -> Result<Served, ControllerError> {
        self.latency.transport.record_ns(receive_ns.saturating_sub(sample.publish_time_ns));
        let mut flags = 0;

        // A new plant (restarted, or a hardware adapter taking over) starts a
        // new session: its seq restarts, and η_r must start from its state.
        if self.last_origin.is_some_and(|o| o != origin) {
            self.stats.new_sessions += 1;
            self.last_seq = None;
            self.controller.reset();
        }
        self.last_origin = Some(origin);
        if let Some(last) = self.last_seq {
            if sample.seq <= last {
                self.stats.stale_states += 1;
                return Ok(Served::Ignored);
            }
            self.stats.seq_gaps += sample.seq - last - 1;
        }
        self.last_seq = Some(sample.seq);
        if self.in_outage {
            self.in_outage = false;
            self.controller.reset();
            if let Some(last) = self.last_receive_ns {
                self.stats.longest_outage_ns = self.stats.longest_outage_ns.max(receive_ns.saturating_sub(last));
            }
        }
        self.last_receive_ns = Some(receive_ns);
        if sample.period_ns > 0 {
            self.last_period_ns = sample.period_ns;
        }

        // A NaN α is caught below as non-finite; here only a real tilt counts.
        let down = sample.has(state_flags::FALLEN) || sample.q[5].abs() > self.cfg.fall_limit_rad;
        let from_future = sample.publish_time_ns > receive_ns + FUTURE_TOLERANCE_NS;
        if sample.has(state_flags::SAFE_MODE) {
            // The drives ignore us and the state drifts: restart η_r from each
            // state, so tracking resumes from where the robot is.
            self.stats.safe_mode_states += 1;
            self.controller.reset();
        }
        let was_initialised = self.controller.is_initialised();
        let t0 = monotonic_ns();
        let out = if !sample.is_finite() {
            self.stats.rejected_states += 1;
            flags |= torque_flags::INPUT_REJECTED;
            Default::default()
        } else if from_future {
            self.stats.future_states += 1;
            flags |= torque_flags::INPUT_REJECTED;
            Default::default()
        } else if down {
            self.stats.fallen_states += 1;
            self.controller.reset();
            flags |= torque_flags::STOOD_DOWN;
            Default::default()
        } else {
            self.controller.step(&sample.state(), sample.plant_time_s())
        };
        let t1 = monotonic_ns();
        self.latency.compute.record_ns(t1.saturating_sub(t0));
        match out.status {
            LawStatus::Ok => {}
            LawStatus::Singular => flags |= torque_flags::SINGULAR,
            LawStatus::NonFiniteInput => flags |= torque_flags::INPUT_REJECTED,
            LawStatus::NonFiniteOutput => flags |= torque_flags::OUTPUT_INVALID,
        }
        if matches!(out.status, LawStatus::Singular | LawStatus::NonFiniteOutput) {
            self.stats.law_flags += 1;
        }
        if !was_initialised && self.controller.is_initialised() {
            flags |= torque_flags::REINITIALISED;
            self.stats.reinitialisations += 1;
        }
        // Whatever happened above, only finite torques leave this process.
        let tau = if flags & torque_flags::ZERO_TORQUE == 0 && out.tau_nm.iter().all(|v| v.is_finite()) {
            out.tau_nm
        } else {
            nalgebra::Vector2::zeros()
        };

        let torque_pub = &self.ports.torque_pub;
        let mut command = alloc_audit::upstream(|| torque_pub.loan_uninit()).map_err(ipc("loan torque"))?;
        let publish_ns = monotonic_ns();
        command.payload_mut().write(TorqueCommand {
            seq: sample.seq,
            tau_nm: tau.into(),
            receive_time_ns: receive_ns,
            publish_time_ns: publish_ns,
            alpha_d_rad: out.alpha_d_rad,
            e_alpha_rad: out.e_alpha_rad,
            e_eta_rad_s: out.e_eta_rad_s.into(),
            flags,
            reserved: 0,
        });
        // SAFETY: the payload was fully written just above.
        let command = unsafe { command.assume_init() };
        command.send().map_err(ipc("send torque"))?;
        self.ports.torque_ready.notify().map_err(ipc("notify torque"))?;
        self.stats.torques_published += 1;
        self.latency.receive_to_publish.record_ns(monotonic_ns().saturating_sub(receive_ns));

        // Spin mode: the next state is due one period after this one was
        // published; sleep through the first part of the wait.
        if self.cfg.wait == WaitMode::Spin && self.cfg.spin_guard_frac > 0.0 && !sample.has(state_flags::LOCKSTEP) {
            let period = sample.period_ns as f64;
            self.next_due_ns = Some(sample.publish_time_ns + (period * (1.0 - self.cfg.spin_guard_frac)) as u64);
        }
        let final_state = sample.has(state_flags::FINAL);
        self.stats.final_seen |= final_state;
        Ok(Served::Answered { seq: sample.seq, final_state })
    }
}
