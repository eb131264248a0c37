//! The controller process: IO around the tick core
//! ([`balbot_core::control::tick::ControllerTick`]), which holds every rule — screening,
//! sessions, outages, command intake, the law, counters. This driver waits
//! for a state (event or spin), hands it to the core with its receive
//! time, publishes the answer zero-copy and wakes the plant.
//!
//! Node, services, ports, histograms and the event ring are created in
//! [`ControllerLoop::new`]; serving a state touches only preallocated
//! memory, the IPC and the clock. Messages (outages, new sessions) leave
//! through a lock-free ring and are printed by a writer thread, never from
//! the loop.

use crate::timeline::ControllerCue;
use balbot_core::control::controller::Controller;
use balbot_core::control::counters::ControllerCounters;
use balbot_core::control::screen::spin_resume_ns;
pub use balbot_core::control::tick::ControllerEvent;
use balbot_core::control::tick::{ControllerRules, ControllerTick};
use balbot_core::pairing::{PairRule, Verdict as PairVerdict};
use balbot_runtime::alloc_audit;
use balbot_runtime::cpu::CpuTime;
use balbot_runtime::latency::Latency;
use balbot_runtime::peer::Peer;
use balbot_runtime::sink::RecordSink;
use balbot_runtime::stats::TickTiming;
use balbot_runtime::WaitMode;
use balbot_wire::clock::{monotonic_ns, sleep_until_ns};
use balbot_wire::ports::{ControllerPorts, PortError};
use balbot_wire::services::ServiceNames;
use balbot_wire::services::{CommandService, EventService};
use balbot_wire::wait::{EventWait, FloodGuard, FLOOD_SLICES_PER_PERIOD};
use balbot_wire::{state_flags, MotionCommand, TorqueCommand};
use iceoryx2::port::listener::Listener;
use iceoryx2::port::notifier::NotifierNotifyError;
use iceoryx2::port::subscriber::Subscriber;
use iceoryx2::port::{LoanError, ReceiveError, SendError};
use iceoryx2::prelude::ipc;
use serde::{Deserialize, Serialize};
use std::sync::atomic::{AtomicBool, Ordering};

/// Longest single block on the wake-up event, so a stop request is seen.
const MAX_EVENT_WAIT_NS: u64 = 100_000_000;
/// The flood guard's period before the first state [ns], and the least it
/// takes from a state (whose `period_ns` is screened only later: a wild one
/// must not make its slices zero or a day).
const DEFAULT_PERIOD_NS: u64 = 1_000_000;
const MIN_PERIOD_NS: u64 = 10_000;
/// How often the loop looks for refused peers while it waits [ns].
const REFUSAL_CHECK_NS: u64 = 100_000_000;
/// How often the loop looks at the stop service [ns]: an empty look costs
/// two system calls (iceoryx2's listener drains its socket twice), so not
/// every state's. An operator's stop is taken within this and one state;
/// the SIGUSR2 flag, a load, is looked at on every state.
const STOP_CHECK_NS: u64 = 10_000_000;
/// Events the ring holds.
pub const EVENT_RING_CAPACITY: usize = 256;

#[derive(Debug, thiserror::Error)]
pub enum ControllerError {
    #[error(transparent)]
    Ports(#[from] PortError),
    #[error("iceoryx2: receiving a state: {0}")]
    Receive(#[source] ReceiveError),
    #[error("iceoryx2: loaning a torque sample: {0}")]
    Loan(#[source] LoanError),
    #[error("iceoryx2: sending a torque: {0}")]
    Send(#[source] SendError),
    #[error("iceoryx2: waking the plant: {0}")]
    Notify(#[source] NotifierNotifyError),
    #[error("starting a record writer: {0}")]
    Writer(#[from] std::io::Error),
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
    /// Which plant the controller serves ([`balbot_core::pairing`]).
    pub pair: PairRule,
}

/// What a controller session leaves in `controller-stats.toml`: its wait
/// mode and [`ControllerCounters`], and what the process measured of itself.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct ControllerStats {
    pub wait: String,
    /// CPU time of the loop thread and of the whole process over the run [ns].
    pub cpu_loop: CpuTime,
    pub cpu_process: CpuTime,
    /// Resident memory before and after the loop [kB].
    pub rss_start_kb: Option<u64>,
    pub rss_end_kb: Option<u64>,
    /// States from a publisher the controller is not paired with: never
    /// answered (docs/security.md). Outside `counters`: the plant's
    /// timeline, which replays the controller, never carries them.
    #[serde(default)]
    pub intruder_states: u64,
    /// The plant the controller paired with last (its process).
    #[serde(default)]
    pub paired_pid: Option<i32>,
    /// Commands from a commander the operator's stop revoked (dropped).
    #[serde(default)]
    pub revoked_commands: u64,
    /// State waits spent sleeping a slice instead of listening: a flood of
    /// notifications without states (`balbot_wire::wait::FloodGuard`).
    #[serde(default)]
    pub flooded_waits: u64,
    pub counters: ControllerCounters,
}

impl ControllerStats {
    /// Add a later session's (the launcher's merged report).
    pub fn absorb(&mut self, later: &ControllerStats) {
        self.counters.absorb(&later.counters);
        self.cpu_loop.add(&later.cpu_loop);
        self.cpu_process.add(&later.cpu_process);
        self.rss_end_kb = later.rss_end_kb;
        self.intruder_states += later.intruder_states;
        self.revoked_commands += later.revoked_commands;
        self.flooded_waits += later.flooded_waits;
        self.paired_pid = later.paired_pid.or(self.paired_pid);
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

pub struct ControllerLoop {
    cfg: ControllerConfig,
    ports: ControllerPorts,
    core: ControllerTick,
    pub stats: ControllerStats,
    pub latency: ControllerLatency,
    events: RecordSink<ControllerEvent>,
    spin_resume_ns: Option<u64>,
    cpu_start: Option<(CpuTime, CpuTime)>,
    /// Coarse while the outage limit is far, precise near it.
    event_wait: EventWait,
    /// Keeps a notification flood from spinning the state wait.
    flood: FloodGuard,
    /// The period of the last state served [ns] (the flood guard's slices),
    /// and when the next state is expected (CLOCK_MONOTONIC) [ns].
    period_ns: u64,
    next_state_ns: u64,
    /// Motion commands, when the controller runs outer loops.
    commands: Option<Commands>,
    /// Per-state timings to the stats service's writer.
    stats_sink: RecordSink<TickTiming>,
    /// Every command and stop given to the core ([`crate::timeline`]).
    timeline: RecordSink<ControllerCue>,
    /// Which plant the controller serves.
    peer: Peer,
    /// The operator's word (SIGUSR1) to pair with the next plant.
    consent: Option<std::sync::Arc<AtomicBool>>,
    /// Intruder states since the last paired one, for the timeline: the
    /// first one's process and how many.
    intruders: Option<(i32, u64)>,
    /// The operator's stop: its event, and a flag (SIGUSR2) for when no
    /// notifier slot is free.
    stop_listener: Listener<ipc::Service>,
    _stop_service: EventService,
    /// The node of the stop listener and the command subscriber.
    _operator_node: iceoryx2::node::Node<ipc::Service>,
    stop_flag: Option<std::sync::Arc<AtomicBool>>,
    /// When the loop next looks for refused peers (CLOCK_MONOTONIC) [ns].
    next_refusal_check_ns: u64,
    /// When the loop next looks at the stop service (CLOCK_MONOTONIC) [ns].
    next_stop_check_ns: u64,
}

/// How long the end of the timeline may wait for room in its ring.
const TIMELINE_END_PATIENCE: std::time::Duration = std::time::Duration::from_secs(1);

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

/// The command subscriber.
struct Commands {
    subscriber: Subscriber<ipc::Service, MotionCommand, ()>,
    _service: CommandService,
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
        let rules = ControllerRules {
            fall_limit_rad: cfg.fall_limit_rad,
            state_timeout_periods: cfg.state_timeout_periods,
            min_outage_ns: cfg.min_outage_ns,
            command_timeout_s: cfg.command_timeout_s,
        };
        let core = ControllerTick::new(rules, controller);
        // All set-up comes before the torque publisher, whose appearance
        // starts a waiting plant's clock: its first state must find the loop
        // ready, not calibrating its wait (three jiffy-timed waits, ~24 ms).
        let event_wait = EventWait::calibrated();
        // The operator's side, on a node of its own: the stop, then the
        // command subscriber, so a commander's planned goals reach us before tick 0.
        let node = balbot_wire::services::create_node("controller-operator", &cfg.names).map_err(PortError::from)?;
        let stop_service = balbot_wire::services::stop_service(&node, &cfg.names).map_err(PortError::from)?;
        let stop_listener = stop_service
            .listener_builder()
            .create()
            .map_err(|e| PortError::Port { what: "stop listener", detail: format!("{e:?}") })?;
        let commands = match core.takes_commands() {
            true => {
                let (service, subscriber) = balbot_wire::ports::command_subscriber(&node, &cfg.names)?;
                await_pending_commands(&service, &subscriber);
                Some(Commands { subscriber, _service: service })
            }
            false => None,
        };
        let ports = ControllerPorts::open("controller", &cfg.names)?;
        let pair = cfg.pair;
        let stats = ControllerStats { wait: cfg.wait.name().to_string(), ..ControllerStats::default() };
        Ok(Self {
            cfg,
            ports,
            core,
            stats,
            latency: ControllerLatency::default(),
            events,
            spin_resume_ns: None,
            cpu_start: None,
            event_wait,
            flood: FloodGuard::default(),
            period_ns: DEFAULT_PERIOD_NS,
            next_state_ns: 0,
            commands,
            stats_sink: RecordSink::discard(64)?,
            timeline: RecordSink::discard(64)?,
            peer: Peer::new(pair),
            consent: None,
            intruders: None,
            stop_listener,
            _stop_service: stop_service,
            _operator_node: node,
            stop_flag: None,
            next_refusal_check_ns: 0,
            next_stop_check_ns: 0,
        })
    }

    pub fn controller(&self) -> &Controller {
        self.core.controller()
    }

    /// Serve states until `stop`, or until a FINAL state was answered.
    pub fn run(&mut self, stop: &AtomicBool) -> Result<(), ControllerError> {
        loop {
            if stop.load(Ordering::Relaxed) {
                self.core.on_terminated();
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
        let now_ns = monotonic_ns();
        self.core.on_silence(now_ns);
        self.forward_events();
        self.take_refusals(now_ns);
        self.wait_for_state();
        Ok(Step::Waited)
    }

    /// CPU used since the first step, and the core's counters, into the stats.
    pub fn account_cpu(&mut self) {
        self.stats.counters = self.core.counters().clone();
        if let Some((thread, process)) = self.cpu_start {
            self.stats.cpu_loop = CpuTime::thread().since(&thread);
            self.stats.cpu_process = CpuTime::process().since(&process);
        }
    }

    /// Stop the event writer; returns its first write error.
    pub fn finish_records(&mut self) -> Option<String> {
        self.core.on_records_dropped(self.events.dropped());
        self.stats.revoked_commands = self.core.revoked_commands();
        self.stats.intruder_states = self.core.intruder_states();
        // Intruders after the last state: no state for them to come before.
        self.give_intruders(u64::MAX);
        self.stats.counters = self.core.counters().clone();
        // A timeline that lost cues cannot replay the run: it gets no end row.
        if self.timeline.dropped() == 0 {
            self.timeline.push_waiting(ControllerCue::End, TIMELINE_END_PATIENCE);
        }
        let timeline = self.timeline.finish();
        self.events.finish().error.or(timeline.error)
    }

    pub fn in_outage(&self) -> bool {
        self.core.in_outage()
    }

    fn wait_for_state(&mut self) {
        match self.cfg.wait {
            WaitMode::Event => {
                // Wake by the outage limit at the latest, so an outage is seen in time.
                let now = monotonic_ns();
                let cap = now + MAX_EVENT_WAIT_NS;
                let until = self.core.outage_deadline_ns().map_or(cap, |d| d.saturating_add(1).min(cap));
                let slice_ns = self.period_ns / FLOOD_SLICES_PER_PERIOD;
                self.flood.until(&self.event_wait, &self.ports.state_ready, until, self.next_state_ns, slice_ns);
                self.stats.flooded_waits = self.flood.flooded_waits();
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
            Err(e) => return Err(ControllerError::Receive(e)),
        };
        let receive_ns = monotonic_ns();
        if self.peer.judge(origin.value()) == PairVerdict::Intruder {
            if let Err(pid) = self.offer_pairing(origin.value(), receive_ns, sample.period_ns) {
                self.core.on_intruder(pid);
                self.intruders.get_or_insert((pid, 0)).1 += 1;
                self.forward_events();
                return Ok(Some(Served::Ignored));
            }
        }
        self.give_intruders(sample.seq);
        self.flood.sample_arrived();
        self.period_ns = sample.period_ns.clamp(MIN_PERIOD_NS, MAX_EVENT_WAIT_NS);
        // The plant's next state, a slice after its tick: flooded, the wait wakes once for it.
        let slice_ns = self.period_ns / FLOOD_SLICES_PER_PERIOD;
        self.next_state_ns = sample.publish_time_ns.saturating_add(self.period_ns + slice_ns);
        self.take_stop_request(sample.seq, receive_ns);
        self.latency.transport.record_ns(receive_ns.saturating_sub(sample.publish_time_ns));
        self.take_commands(sample.seq);
        // The step is the core's alone (screening, command intake, the
        // law), not the driver's IPC around it: receive -> publish has that.
        let step_start_ns = monotonic_ns();
        let answer = self.core.on_state(receive_ns, origin.value(), &sample);
        let compute_ns = monotonic_ns().saturating_sub(step_start_ns);
        self.forward_events();
        let Some(answer) = answer else { return Ok(Some(Served::Ignored)) };
        self.latency.compute.record_ns(compute_ns);
        self.publish(&answer.command, receive_ns)?;
        self.push_timing(compute_ns);
        // Spin mode: sleep through the first part of the wait for the next
        // state — timed from our own clock, only after a trusted state.
        if self.cfg.wait == WaitMode::Spin && answer.screening.is_trusted() && !sample.has(state_flags::LOCKSTEP) {
            self.spin_resume_ns = spin_resume_ns(receive_ns, sample.period_ns, self.cfg.spin_guard_frac);
        }
        Ok(Some(Served::Answered { seq: sample.seq, final_state: sample.has(state_flags::FINAL) }))
    }

    /// A state from `origin`, not the paired plant's: pair with it when
    /// nobody is paired yet or the paired plant is gone, and the rule lets
    /// it (at most once per `period_ns`, the state's own); otherwise the
    /// process behind it, for the intruder's record (0: unknown).
    fn offer_pairing(&mut self, origin: u128, now_ns: u64, period_ns: u64) -> Result<(), i32> {
        let services = &self.ports.services;
        let listed = services.state_publisher();
        let consent = self.consent.as_ref().is_some_and(|f| f.load(Ordering::Relaxed));
        match self.peer.offer(origin, listed, now_ns, period_ns, |id| services.has_state_publisher(id), consent) {
            Some(paired) => {
                if let Some(f) = &self.consent {
                    f.store(false, Ordering::Relaxed);
                }
                self.stats.paired_pid = paired.pid;
                Ok(())
            }
            None => Err(listed.filter(|p| p.id == origin).and_then(|p| p.pid).unwrap_or(0)),
        }
    }

    /// An operator's stop, by event or by signal: the core stops at this
    /// state; the commander driving now is no longer obeyed (a new one,
    /// once its process is gone and the slot free, may drive again).
    fn take_stop_request(&mut self, before_seq: u64, now_ns: u64) {
        let mut asked = self.stop_flag.as_ref().is_some_and(|f| f.swap(false, Ordering::Relaxed));
        if now_ns >= self.next_stop_check_ns {
            self.next_stop_check_ns = now_ns + STOP_CHECK_NS;
            // Drain every notification (a flood costs one call, not one per event).
            let _ = self.stop_listener.try_wait(|_| asked = true);
        }
        if asked {
            let commander = self.commands.as_ref().and_then(|c| balbot_wire::ports::first_publisher(&c._service));
            let commander = commander.map(|p| p.id);
            self.core.request_stop(commander);
            self.timeline.push(ControllerCue::Stop { before_seq, commander });
        }
    }

    /// The intruder states since the last paired one, to the timeline
    /// (the core was told of each as it came).
    fn give_intruders(&mut self, before_seq: u64) {
        if let Some((pid, count)) = self.intruders.take() {
            self.timeline.push(ControllerCue::Intruders { before_seq, pid, count });
        }
    }

    /// Every motion command waiting, to the core (at most the service's
    /// buffer: one call past the last finds nothing).
    fn take_commands(&mut self, before_seq: u64) {
        let Some(c) = &self.commands else { return };
        while let Ok(Some(command)) = c.subscriber.receive() {
            let origin = command.origin().value();
            self.core.on_command(origin, &command);
            self.timeline.push(ControllerCue::Command { before_seq, origin, command: *command });
        }
    }

    /// Peers a service refused, told (a few times a second at most: one
    /// non-blocking IPC call, only when no state is waiting).
    fn take_refusals(&mut self, now_ns: u64) {
        if now_ns < self.next_refusal_check_ns {
            return;
        }
        self.next_refusal_check_ns = now_ns + REFUSAL_CHECK_NS;
        let Some(refused) = &self.ports.refused else { return };
        let events = &mut self.events;
        refused.take(|r| {
            events.push(ControllerEvent::PeerRefused(r));
        });
    }

    /// A flag (set by SIGUSR2): the operator's stop when no notifier is free.
    pub fn set_stop_flag(&mut self, flag: std::sync::Arc<AtomicBool>) {
        self.stop_flag = Some(flag);
    }

    /// A flag (set by SIGUSR1): the operator's word to pair with the next plant.
    pub fn set_consent_flag(&mut self, flag: std::sync::Arc<AtomicBool>) {
        self.consent = Some(flag);
    }

    /// The core's messages to the event ring (printed by its writer thread).
    fn forward_events(&mut self) {
        let events = &mut self.events;
        self.core.drain(|e| {
            events.push(e);
        });
    }

    /// Send this state's timings to a stats writer (the process's main
    /// sets one up; tests leave the discarding one).
    pub fn with_stats(mut self, sink: RecordSink<TickTiming>) -> Self {
        self.stats_sink = sink;
        self
    }

    pub fn with_timeline(mut self, sink: RecordSink<ControllerCue>) -> Self {
        self.timeline = sink;
        self
    }

    /// This state's compute time and the counters after it, to the stats
    /// writer (a copy into a ring: no work here).
    fn push_timing(&mut self, compute_ns: u64) {
        let s = self.core.counters();
        let t = TickTiming {
            compute_ns,
            ticks: s.states_received,
            answered: s.torques_published,
            skipped: s.skipped_ticks,
            safe_mode_ticks: s.safe_mode_states,
            rejected_inputs: s.rejected_states + s.future_states + s.bad_period_states + s.commands_rejected,
            restarts: s.new_sessions,
            ..TickTiming::default()
        };
        self.stats_sink.push(t);
    }

    /// Loan a torque sample, write the answer in place with its publish
    /// time, send it, wake the plant.
    fn publish(&mut self, answer: &TorqueCommand, receive_ns: u64) -> Result<(), ControllerError> {
        let torque_pub = &self.ports.torque;
        let command = alloc_audit::upstream(|| torque_pub.loan_uninit()).map_err(ControllerError::Loan)?;
        let command = command.write_payload(TorqueCommand { publish_time_ns: monotonic_ns(), ..*answer });
        command.send().map_err(ControllerError::Send)?;
        self.ports.torque_ready.notify().map_err(ControllerError::Notify)?;
        self.latency.receive_to_publish.record_ns(monotonic_ns().saturating_sub(receive_ns));
        Ok(())
    }
}
