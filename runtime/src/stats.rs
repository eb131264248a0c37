//! The stats service's publisher: the loop pushes one [`TickTiming`] per
//! tick into a lock-free ring (a copy of a few counters, no work); the
//! ring's writer thread keeps the histograms (since the start, and per
//! second) and publishes a [`StatsSample`] every 100 ms. Percentiles cost
//! tens of microseconds: here, not in the tick.

use crate::latency::Latency;
use crate::sink::{RecordSink, RecordWriter};
use balbot_wire::clock::monotonic_ns;
use balbot_wire::services::{self, ServiceNames};
use balbot_wire::{LatencyStats, StatsSample};
use iceoryx2::node::Node;
use iceoryx2::port::publisher::Publisher;
use iceoryx2::prelude::ipc_threadsafe;
use std::io;

/// How often a stats sample goes out [ns].
pub const STATS_PERIOD_NS: u64 = 100_000_000;
/// The "last second" window [ns].
pub const WINDOW_NS: u64 = 1_000_000_000;
/// Tick timings the ring holds (100 ms at 10 kHz; the writer drains every 10 ms).
pub const TIMING_RING_CAPACITY: usize = 1024;
/// A latency not measured at this tick.
pub const NONE: u64 = u64::MAX;

/// What one tick tells the stats: its latencies (or [`NONE`]) and the
/// loop's counters after it.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct TickTiming {
    pub round_trip_ns: u64,
    pub compute_ns: u64,
    pub jitter_ns: u64,
    pub ticks: u64,
    pub answered: u64,
    pub misses: u64,
    pub skipped: u64,
    pub safe_mode_entries: u64,
    pub safe_mode_ticks: u64,
    pub rejected_inputs: u64,
    pub restarts: u64,
}

impl Default for TickTiming {
    fn default() -> Self {
        Self {
            round_trip_ns: NONE,
            compute_ns: NONE,
            jitter_ns: NONE,
            ticks: 0,
            answered: 0,
            misses: 0,
            skipped: 0,
            safe_mode_entries: 0,
            safe_mode_ticks: 0,
            rejected_inputs: 0,
            restarts: 0,
        }
    }
}

/// One latency's histograms: since the start, the second being filled and
/// the last complete one.
#[derive(Default)]
struct Rolling {
    total: Latency,
    current: Latency,
    last: Option<Latency>,
}

fn four(l: &Latency) -> [u64; 4] {
    let p = l.percentiles();
    [p.p50_ns, p.p99_ns, p.p999_ns, p.max_ns]
}

impl Rolling {
    fn record(&mut self, ns: u64) {
        if ns != NONE {
            self.total.record_ns(ns);
            self.current.record_ns(ns);
        }
    }

    fn roll(&mut self) {
        self.last = Some(std::mem::take(&mut self.current));
    }

    fn stats(&self) -> LatencyStats {
        LatencyStats {
            last_second_ns: four(self.last.as_ref().unwrap_or(&self.current)),
            since_start_ns: four(&self.total),
        }
    }
}

type StatsPort = (
    Node<ipc_threadsafe::Service>,
    iceoryx2::service::port_factory::publish_subscribe::PortFactory<ipc_threadsafe::Service, StatsSample, ()>,
    Publisher<ipc_threadsafe::Service, StatsSample, ()>,
);

/// The writer: histograms, and the publisher it opens in its writer
/// thread (through `ipc_threadsafe`, whose ports may move between threads;
/// they meet the `ipc` subscribers of monitors on the same service).
pub struct StatsWriter {
    names: ServiceNames,
    role: u32,
    port: Option<StatsPort>,
    seq: u64,
    start_ns: u64,
    next_publish_ns: u64,
    next_roll_ns: u64,
    round_trip: Rolling,
    compute: Rolling,
    jitter: Rolling,
    last: TickTiming,
}

impl StatsWriter {
    pub fn new(names: ServiceNames, role: u32) -> Self {
        Self {
            names,
            role,
            port: None,
            seq: 0,
            start_ns: 0,
            next_publish_ns: 0,
            next_roll_ns: 0,
            round_trip: Rolling::default(),
            compute: Rolling::default(),
            jitter: Rolling::default(),
            last: TickTiming::default(),
        }
    }

    fn open(&mut self) -> io::Result<()> {
        let fail = |e: String| io::Error::other(format!("stats service: {e}"));
        let node = services::create_node_of::<ipc_threadsafe::Service>(&format!("stats-{}", self.role), &self.names)
            .map_err(|e| fail(e.to_string()))?;
        let name = if self.role == balbot_wire::stats_role::PLANT {
            &self.names.stats_plant
        } else {
            &self.names.stats_controller
        };
        let service = services::stats_service(&node, name).map_err(|e| fail(e.to_string()))?;
        let publisher = service.publisher_builder().create().map_err(|e| fail(format!("{e:?}")))?;
        self.port = Some((node, service, publisher));
        Ok(())
    }

    /// The sample the stats say now.
    pub fn sample(&self, now_ns: u64) -> StatsSample {
        let c = &self.last;
        StatsSample {
            seq: self.seq,
            publish_time_ns: now_ns,
            role: self.role,
            reserved: 0,
            uptime_ns: now_ns.saturating_sub(self.start_ns),
            ticks: c.ticks,
            answered: c.answered,
            misses: c.misses,
            skipped: c.skipped,
            safe_mode_entries: c.safe_mode_entries,
            safe_mode_ticks: c.safe_mode_ticks,
            rejected_inputs: c.rejected_inputs,
            restarts: c.restarts,
            round_trip: self.round_trip.stats(),
            compute: self.compute.stats(),
            jitter: self.jitter.stats(),
        }
    }
}

impl RecordWriter<TickTiming> for StatsWriter {
    fn write(&mut self, t: &TickTiming) -> io::Result<()> {
        if self.port.is_none() {
            self.open()?;
            self.start_ns = monotonic_ns();
            self.next_publish_ns = self.start_ns;
            self.next_roll_ns = self.start_ns + WINDOW_NS;
        }
        self.round_trip.record(t.round_trip_ns);
        self.compute.record(t.compute_ns);
        self.jitter.record(t.jitter_ns);
        self.last = *t;
        Ok(())
    }

    /// After each batch: roll the window, publish when due.
    fn flush(&mut self) -> io::Result<()> {
        let now = monotonic_ns();
        if now >= self.next_roll_ns {
            for r in [&mut self.round_trip, &mut self.compute, &mut self.jitter] {
                r.roll();
            }
            self.next_roll_ns = now + WINDOW_NS;
        }
        if now >= self.next_publish_ns {
            self.seq += 1;
            let sample = self.sample(now);
            if let Some((_, _, publisher)) = &self.port {
                publisher.send_copy(sample).map_err(|e| io::Error::other(format!("stats: {e:?}")))?;
            }
            self.next_publish_ns = now + STATS_PERIOD_NS;
        }
        Ok(())
    }
}

/// A ring to the stats writer of robot `names` in `role`.
pub fn stats_sink(names: &ServiceNames, role: u32) -> io::Result<RecordSink<TickTiming>> {
    RecordSink::spawn("balbot-stats", TIMING_RING_CAPACITY, StatsWriter::new(names.clone(), role))
}
