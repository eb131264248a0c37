//! The plant process: IO around the tick core ([`balbot_core::plant::tick::PlantTick`]).
//! The core holds every rule — pairing, deadlines, overruns, watchdog,
//! screening, counters; this driver owns what the core must not: the clock
//! (`CLOCK_MONOTONIC`), the sleeps and deadline waits, the iceoryx2 ports,
//! the backend, the record rings and the histograms. Every tick k it reads
//! the backend, publishes state k (loaned in shared memory, written in
//! place, sent), wakes the controller, and applies what the core decides:
//!
//! - `same-tick`: the answer to state k, if it was published by the
//!   deadline (a share of the period), else the previous torque held;
//! - `next-tick`: the answer to state k − 1, which had until tick k (less a
//!   small margin) — a cyclic fieldbus drive's timing.
//!
//! The clock never waits on its peer: every wait for an answer ends at its
//! deadline within the OS timer's lateness (`wait::EventWait`). Everything
//! that allocates — node, services, ports, the record rings — happens in
//! [`PlantLoop::new`]; a tick only touches preallocated memory, the IPC and
//! the clock, and hands its record to a ring.

use crate::timeline::Cue;
use balbot_core::pairing::{PairRule, Verdict as PairVerdict};
use balbot_core::plant::counters::PlantCounters;
use balbot_core::plant::log::{PlantEvent, TickRecord};
use balbot_core::plant::tick::{Decision, Output, PlantTick, TickConfig, TickStart, Wait};
use balbot_hardware::{Backend, BackendError};
use balbot_runtime::alloc_audit;
use balbot_runtime::cpu::CpuTime;
use balbot_runtime::latency::Latency;
use balbot_runtime::peer::Peer;
use balbot_runtime::sink::RecordSink;
use balbot_runtime::stats::TickTiming;
use balbot_runtime::WaitMode;
use balbot_wire::clock::{monotonic_ns, sleep_until_ns};
use balbot_wire::ports::{PlantPorts, PortError};
use balbot_wire::services::ServiceNames;
use balbot_wire::wait::{self, EventWait, FloodGuard, FLOOD_SLICES_PER_PERIOD};
use iceoryx2::port::notifier::NotifierNotifyError;
use iceoryx2::port::{LoanError, SendError};
use serde::{Deserialize, Serialize};
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Duration;

/// How long lockstep mode waits for one answer before it declares the
/// controller gone (a verdict on a dead peer, not a rule: the answer
/// itself is awaited without a deadline).
const LOCKSTEP_ANSWER_TIMEOUT_NS: u64 = 5_000_000_000;
/// Spin mode: how long before a tick the plant stops sleeping and spins,
/// unless told otherwise (capped at a quarter period: longer spins measured
/// worse at 10 kHz on a 2-vCPU VM, and a SCHED_FIFO plant must stay under
/// the RT throttling budget) [ns]. Covers a VM's typical timer
/// wake-up latency.
pub const DEFAULT_SPIN_MARGIN_NS: u64 = 200_000;
pub use balbot_core::plant::tick::DEFAULT_APPLY_MARGIN_NS;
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
    #[error("iceoryx2: loaning a state sample: {0}")]
    Loan(#[source] LoanError),
    #[error("iceoryx2: sending a state: {0}")]
    Send(#[source] SendError),
    #[error("iceoryx2: waking the controller: {0}")]
    Notify(#[source] NotifierNotifyError),
    #[error(transparent)]
    Backend(#[from] BackendError),
    #[error("no controller connected to robot instance `{instance}` within {waited_s:.1} s")]
    NoController { instance: String, waited_s: f64 },
    #[error(
        "robot instance `{instance}`: the torque publisher (pid {pid}) was not started by this plant's \
         launcher, so it is not paired (--pair siblings); no controller of ours connected within {waited_s:.1} s"
    )]
    Unpaired { instance: String, pid: String, waited_s: f64 },
    #[error("lockstep: no answer to state {seq} within {timeout_s:.1} s (controller gone?)")]
    LockstepTimeout { seq: u64, timeout_s: f64 },
}

/// Loop settings: the rules' and the driver's own.
#[derive(Debug, Clone)]
pub struct PlantConfig {
    pub names: ServiceNames,
    pub tick: TickConfig,
    pub wait: WaitMode,
    /// Spin mode: sleep to this long before each tick, then spin [ns].
    pub spin_margin_ns: u64,
    /// How long to wait for a controller before the first tick [ns].
    pub startup_timeout_ns: u64,
    /// Who may pair with the plant ([`balbot_core::pairing`]).
    pub pair: PairRule,
}

/// What a plant session leaves in `plant-stats.toml`: its settings and
/// [`PlantCounters`], and what the process measured of itself.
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
    /// The controller the plant paired with last (its process), and how
    /// many times it paired again after the first.
    #[serde(default)]
    pub paired_pid: Option<i32>,
    #[serde(default)]
    pub repairs: u64,
    /// Answer waits spent sleeping a slice instead of listening: a flood of
    /// notifications without torques (`balbot_wire::wait::FloodGuard`).
    #[serde(default)]
    pub flooded_waits: u64,
    /// Ticks whose state said the drives were in fault (`drive_status`
    /// FAULT: they deliver no torque), and the first of them.
    #[serde(default)]
    pub drive_fault_ticks: u64,
    #[serde(default)]
    pub first_drive_fault_tick: Option<u64>,
    /// CPU time of the loop thread and of the whole process over the run [ns].
    pub cpu_loop: CpuTime,
    pub cpu_process: CpuTime,
    /// Resident memory before and after the loop [kB].
    pub rss_start_kb: Option<u64>,
    pub rss_end_kb: Option<u64>,
    pub counters: PlantCounters,
}

impl PlantStats {
    /// Add a later session's (the launcher's merged report).
    pub fn absorb(&mut self, later: &PlantStats) {
        self.counters.absorb(&later.counters);
        self.cpu_loop.add(&later.cpu_loop);
        self.cpu_process.add(&later.cpu_process);
        self.rss_end_kb = later.rss_end_kb;
        self.flooded_waits += later.flooded_waits;
        self.drive_fault_ticks += later.drive_fault_ticks;
        self.first_drive_fault_tick = self.first_drive_fault_tick.or(later.first_drive_fault_tick);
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
    /// Every input the tick core was given ([`crate::timeline`]).
    pub timeline: RecordSink<Cue>,
}

impl PlantSinks {
    /// Records to nowhere (tests).
    pub fn discard() -> std::io::Result<Self> {
        Ok(Self {
            ticks: RecordSink::discard(1024)?,
            events: RecordSink::discard(64)?,
            stats: RecordSink::discard(64)?,
            timeline: RecordSink::discard(64)?,
        })
    }
}

pub struct PlantLoop<B: Backend> {
    cfg: PlantConfig,
    ports: PlantPorts,
    backend: B,
    core: PlantTick,
    pub stats: PlantStats,
    pub latency: PlantLatency,
    sinks: PlantSinks,
    rearm: Option<std::sync::Arc<AtomicBool>>,
    event_wait: EventWait,
    /// Keeps a notification flood from spinning the answer wait.
    flood: FloodGuard,
    /// When the last state was published, and how long after it the last
    /// answer came (CLOCK_MONOTONIC) [ns]: when a flooded wait wakes.
    published_ns: u64,
    answer_after_ns: u64,
    /// This tick's latencies, for the stats service.
    tick_timing: TickTiming,
    /// Which controller the plant obeys.
    peer: Peer,
    /// The operator re-armed (SIGUSR1) since the last pairing.
    operator_consent: bool,
}

impl<B: Backend> PlantLoop<B> {
    /// Configure the backend, create node, services and ports.
    pub fn new(cfg: PlantConfig, mut backend: B, sinks: PlantSinks) -> Result<Self, PlantError> {
        backend.configure(cfg.tick.period_ns)?;
        let ports = PlantPorts::open("plant", &cfg.names)?;
        let cfg_pair = cfg.pair;
        let stats = PlantStats {
            period_ns: cfg.tick.period_ns,
            deadline_ns: cfg.tick.answer_deadline_ns(0),
            apply: cfg.tick.apply.name().to_string(),
            wait: cfg.wait.name().to_string(),
            lockstep: cfg.tick.lockstep,
            ..PlantStats::default()
        };
        Ok(Self {
            core: PlantTick::new(cfg.tick),
            cfg,
            ports,
            backend,
            stats,
            latency: PlantLatency::default(),
            sinks,
            rearm: None,
            event_wait: EventWait::calibrated(),
            flood: FloodGuard::default(),
            published_ns: 0,
            answer_after_ns: 0,
            tick_timing: TickTiming::default(),
            peer: Peer::new(cfg_pair),
            operator_consent: false,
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

    /// Block until a controller is connected and paired (a torque
    /// publisher the pairing rule accepts).
    pub fn wait_for_controller(&mut self, stop: &AtomicBool) -> Result<(), PlantError> {
        let start = monotonic_ns();
        let mut refused = None;
        loop {
            if let Some(p) = self.ports.services.torque_publisher() {
                if self.peer.connect(p) {
                    self.stats.paired_pid = p.pid;
                    return Ok(());
                }
                refused = Some(p);
            }
            if stop.load(Ordering::Relaxed) {
                return Ok(());
            }
            if monotonic_ns() - start > self.cfg.startup_timeout_ns {
                let (instance, waited_s) = (self.cfg.names.instance.clone(), self.cfg.startup_timeout_ns as f64 * 1e-9);
                return Err(match refused {
                    Some(p) => PlantError::Unpaired {
                        instance,
                        pid: p.pid.map_or("unknown".into(), |pid| pid.to_string()),
                        waited_s,
                    },
                    None => PlantError::NoController { instance, waited_s },
                });
            }
            std::thread::sleep(Duration::from_millis(1));
        }
    }

    /// A sample from `origin`, not the paired controller's: pair with it
    /// if the paired one is gone and the rule lets it (at most once a
    /// period); otherwise the process behind it, for the intruder's record
    /// (0: unknown).
    fn offer_pairing(&mut self, origin: u128, now_ns: u64) -> Result<(), i32> {
        let services = &self.ports.services;
        let listed = services.torque_publisher();
        let period_ns = self.cfg.tick.period_ns;
        let consent = self.operator_consent;
        match self.peer.offer(origin, listed, now_ns, period_ns, |id| services.has_torque_publisher(id), consent) {
            Some(paired) => {
                self.operator_consent = false;
                self.stats.paired_pid = paired.pid;
                self.stats.repairs = self.peer.repairs();
                Ok(())
            }
            None => Err(listed.filter(|p| p.id == origin).and_then(|p| p.pid).unwrap_or(0)),
        }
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
        self.stats.counters = self.core.counters().clone();
        result
    }

    /// Stop the record writers once everything is in the rings; returns the
    /// first write error, if any.
    pub fn finish_records(&mut self) -> Option<String> {
        self.stats.counters.dropped_records = self.sinks.ticks.dropped();
        self.stats.counters.dropped_events = self.sinks.events.dropped();
        // A timeline that lost cues cannot replay the run: it gets no end row.
        if self.sinks.timeline.dropped() == 0 {
            self.sinks.timeline.push_waiting(Cue::End, LOCKSTEP_WRITER_PATIENCE);
        }
        let ticks = self.sinks.ticks.finish();
        let events = self.sinks.events.finish();
        let timeline = self.sinks.timeline.finish();
        ticks.error.or(events.error).or(timeline.error)
    }

    fn ticks(&mut self, stop: &AtomicBool) -> Result<(), PlantError> {
        wait::drain_events(&self.ports.torque_ready);
        let now = monotonic_ns();
        self.cue(Cue::Start { now_ns: now });
        self.stats.clock_start_ns = self.core.start(now);
        self.outputs();
        while !self.core.is_done() {
            self.tick(stop)?;
        }
        // The final state's answer (next-tick) had until the next tick.
        if !self.cfg.tick.lockstep {
            self.sleep_until_tick(self.core.next_tick_ns());
        }
        self.await_answer(stop)?;
        let now = monotonic_ns();
        self.cue(Cue::Finish { now_ns: now });
        self.core.finish(now);
        self.outputs();
        self.collect_late_answers();
        self.core.close();
        Ok(())
    }

    /// One tick, the core deciding at each step.
    fn tick(&mut self, stop: &AtomicBool) -> Result<(), PlantError> {
        let stopping = stop.load(Ordering::Relaxed);
        if !self.cfg.tick.lockstep {
            self.sleep_until_tick(self.core.next_tick_ns());
        }
        let start = self.tick_due(stopping);
        self.outputs();
        self.await_answer(stop)?;
        let state = self.backend.read(start.seq)?;
        let recorded = self.backend.ground_truth().unwrap_or(state);
        let header = self.core.state_read(&state, &recorded);
        self.outputs();
        let publish_ns = self.publish(&header, &state)?;
        self.published_ns = publish_ns;
        self.cue(Cue::Published { now_ns: publish_ns });
        self.core.published(publish_ns);
        self.await_answer(stop)?;
        if self.rearm.as_ref().is_some_and(|f| f.swap(false, Ordering::Relaxed)) {
            self.cue(Cue::Rearm);
            self.core.request_rearm();
            self.operator_consent = true;
        }
        let decision = self.decide();
        self.outputs();
        // The final tick is applied too (the drives hold it until
        // deactivate), so its row carries what the drives delivered.
        let applied = self.backend.write(&decision.command_nm)?;
        self.core.applied(&applied);
        self.outputs();
        self.push_timing();
        Ok(())
    }

    /// The core's `tick_due`, now, recorded.
    fn tick_due(&mut self, stop: bool) -> TickStart {
        let now = monotonic_ns();
        self.cue(Cue::TickDue { now_ns: now, stop });
        self.core.tick_due(now, stop)
    }

    /// The core's `decide`, now, recorded.
    fn decide(&mut self) -> Decision {
        let now = monotonic_ns();
        self.cue(Cue::Decide { now_ns: now });
        self.core.decide(now)
    }

    /// One input to the core, to the timeline (lockstep: never dropped).
    fn cue(&mut self, cue: Cue) {
        if self.cfg.tick.lockstep {
            self.sinks.timeline.push_waiting(cue, LOCKSTEP_WRITER_PATIENCE);
        } else {
            self.sinks.timeline.push(cue);
        }
    }

    /// Take torque samples until the core is settled on the answer it
    /// awaits. An unanswered real-time wait ends at the deadline, within
    /// the OS timer's lateness, in either wait mode; lockstep waits for the
    /// answer (up to the timeout that declares the controller gone).
    fn await_answer(&mut self, stop: &AtomicBool) -> Result<(), PlantError> {
        let started = monotonic_ns();
        loop {
            self.take_torques();
            let now = monotonic_ns();
            let wait_until = match self.core.wait(now, stop.load(Ordering::Relaxed)) {
                Wait::Settled => return Ok(()),
                Wait::Until(deadline) => deadline,
                Wait::Indefinitely => {
                    if now - started > LOCKSTEP_ANSWER_TIMEOUT_NS {
                        return Err(PlantError::LockstepTimeout {
                            seq: self.core.counters().states_published.saturating_sub(1),
                            timeout_s: LOCKSTEP_ANSWER_TIMEOUT_NS as f64 * 1e-9,
                        });
                    }
                    now + MAX_EVENT_WAIT_NS
                }
            };
            match self.cfg.wait {
                WaitMode::Spin => core::hint::spin_loop(),
                WaitMode::Event => {
                    let slice_ns = self.cfg.tick.period_ns / FLOOD_SLICES_PER_PERIOD;
                    let expected_ns = self.published_ns + self.answer_after_ns + slice_ns;
                    self.flood.until(&self.event_wait, &self.ports.torque_ready, wait_until, expected_ns, slice_ns);
                    self.stats.flooded_waits = self.flood.flooded_waits();
                }
            }
        }
    }

    /// Every torque sample waiting, to the core: the paired controller's
    /// as answers, anyone else's as an intruder's.
    fn take_torques(&mut self) {
        while let Ok(Some(sample)) = self.ports.torque.receive() {
            let command = *sample;
            let now = monotonic_ns();
            let origin = sample.origin().value();
            drop(sample);
            if self.peer.judge(origin) == PairVerdict::Intruder {
                if let Err(pid) = self.offer_pairing(origin, now) {
                    self.cue(Cue::Intruder { pid });
                    self.core.on_intruder(pid);
                    continue;
                }
            }
            self.flood.sample_arrived();
            self.answer_after_ns = now.saturating_sub(self.published_ns).min(self.cfg.tick.period_ns);
            self.cue(Cue::Torque {
                now_ns: now,
                seq: command.seq,
                publish_time_ns: command.publish_time_ns,
                receive_time_ns: command.receive_time_ns,
                flags: command.flags,
            });
            self.core.on_torque(now, &command);
        }
    }

    /// Answers still in flight count as late, not lost: collect them for a
    /// few periods (off the clock: the run is over).
    fn collect_late_answers(&mut self) {
        let settle_until = monotonic_ns() + 4 * self.cfg.tick.period_ns;
        while self.core.answers_outstanding() && monotonic_ns() < settle_until {
            self.take_torques();
            std::thread::yield_now();
        }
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
    fn publish(
        &mut self,
        header: &balbot_core::plant::tick::StateHeader,
        state: &balbot_model::RobotState,
    ) -> Result<u64, PlantError> {
        let state_pub = &self.ports.state;
        let sample = alloc_audit::upstream(|| state_pub.loan_uninit()).map_err(PlantError::Loan)?;
        let publish_ns = monotonic_ns();
        let drive_status = self.backend.drive_status();
        if drive_status & balbot_wire::drive_status::FAULT != 0 {
            self.stats.drive_fault_ticks += 1;
            self.stats.first_drive_fault_tick.get_or_insert(header.seq);
        }
        let sample = sample.write_payload(header.sample(state, publish_ns, drive_status));
        sample.send().map_err(PlantError::Send)?;
        self.ports.state_ready.notify().map_err(PlantError::Notify)?;
        Ok(publish_ns)
    }

    /// What the core produced: rows and events to their rings, timings to
    /// the histograms and this tick's stats sample.
    fn outputs(&mut self) {
        let (sinks, latency, timing, lockstep) =
            (&mut self.sinks, &mut self.latency, &mut self.tick_timing, self.cfg.tick.lockstep);
        self.core.drain(|o| match o {
            Output::Row(record) => push_record(&mut sinks.ticks, record, lockstep),
            Output::Event(event) => {
                sinks.events.push(event);
            }
            Output::Jitter(ns) => {
                latency.jitter.record_ns(ns);
                timing.jitter_ns = ns;
            }
            Output::RoundTrip(ns) => {
                latency.round_trip.record_ns(ns);
                timing.round_trip_ns = ns;
            }
            Output::Overshoot(ns) => latency.deadline_overshoot.record_ns(ns),
        });
    }

    /// This tick's latencies and the counters after it, to the stats
    /// writer (a copy into a ring: no work here), then reset for the next.
    fn push_timing(&mut self) {
        let s = self.core.counters();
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
}

/// A tick's row to its writer. In real time the ring never blocks (a full
/// one drops and counts); in lockstep there is no clock to keep, so the
/// loop waits for the writer rather than lose a row.
fn push_record(sink: &mut RecordSink<TickRecord>, record: TickRecord, lockstep: bool) {
    if lockstep {
        sink.push_waiting(record, LOCKSTEP_WRITER_PATIENCE);
    } else {
        sink.push(record);
    }
}
