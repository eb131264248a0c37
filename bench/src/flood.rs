//! The loop under a notification flood: a 1 kHz run whose two wake-up
//! events (`state/ready`, `torque/ready`) a foreign process of the same
//! user notifies as fast as it can from two threads — it takes the free
//! notifier slot of each — beside the same run with the same two threads
//! spinning without notifying (on a 2-core machine two busy threads alone
//! cost the loop; that is CPU contention, not the flood), and the run left
//! alone, in one bench run. The verdict is the loop's promise that spurious
//! wakes cost a bounded amount per tick: controller CPU per tick and
//! deadline misses of the flooded run within [`FACTOR`] × the busy run's.

use crate::report::BalbotRun;
use anyhow::{bail, Context, Result};
use balbot_harness::probe::Probe;
use balbot_wire::services::{self, ServiceNames};
use serde::{Deserialize, Serialize};
use std::path::Path;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};

/// The scenario of the three runs (1 kHz): the fault measurement's, run the same way.
pub const SCENARIO: &str = crate::faults::SCENARIO;
/// The flooded run may cost this many times the busy one.
pub const FACTOR: f64 = 2.0;
/// Misses are compared against at least this many for the busy run
/// (0 misses would otherwise forbid a single one flooded).
pub const MISS_FLOOR: u64 = 1;
/// Threads beside the loaded runs: one per wake-up event.
const THREADS: usize = 2;

/// What one run measured.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct RunFigures {
    pub controller_cpu_per_tick_us: f64,
    pub plant_cpu_per_tick_us: f64,
    pub ticks: u64,
    pub deadline_misses: u64,
    pub safe_mode_entries: u64,
    /// Waits spent sleeping slices instead of listening (the flood guard).
    pub flooded_waits_plant: u64,
    pub flooded_waits_controller: u64,
}

impl RunFigures {
    fn of(run: &BalbotRun) -> Self {
        let (plant, controller) = run.cpu_per_tick_us();
        let c = &run.plant.stats.counters;
        Self {
            controller_cpu_per_tick_us: controller,
            plant_cpu_per_tick_us: plant,
            ticks: c.states_published,
            deadline_misses: c.deadline_misses,
            safe_mode_entries: c.safe_mode_entries,
            flooded_waits_plant: run.plant.stats.flooded_waits,
            flooded_waits_controller: run.controller.stats.flooded_waits,
        }
    }
}

/// `flood.toml`: what the measurement found.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct FloodResult {
    pub duration_s: f64,
    /// Notifications sent, and for how long [s].
    pub notifications: u64,
    pub flood_s: f64,
    pub quiet: RunFigures,
    /// Beside two threads that spin without notifying.
    pub busy: RunFigures,
    pub flooded: RunFigures,
}

impl FloodResult {
    pub fn notifications_per_s(&self) -> f64 {
        self.notifications as f64 / self.flood_s.max(1e-9)
    }

    pub fn cpu_holds(&self) -> bool {
        self.flooded.controller_cpu_per_tick_us <= FACTOR * self.busy.controller_cpu_per_tick_us
    }

    pub fn miss_bound(&self) -> u64 {
        (FACTOR * self.busy.deadline_misses.max(MISS_FLOOR) as f64) as u64
    }

    pub fn misses_hold(&self) -> bool {
        self.flooded.deadline_misses <= self.miss_bound()
    }
}

/// What runs beside a loaded run.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Load {
    /// Nothing.
    None,
    /// Threads spinning as the flood's do, without notifying.
    Busy,
    /// Threads notifying the two wake-up events.
    Flood,
}

fn state_ready(n: &ServiceNames) -> &str {
    &n.state_ready
}

fn torque_ready(n: &ServiceNames) -> &str {
    &n.torque_ready
}

/// Spin until `stop`, notifying `event` of robot `instance` (or, for
/// [`Load::Busy`], only counting); adds the count to `sent`.
fn spin(
    instance: &str,
    event: fn(&ServiceNames) -> &str,
    load: Load,
    stop: &AtomicBool,
    sent: &AtomicU64,
) -> Result<()> {
    let names = ServiceNames::new(instance)?;
    let node = services::create_node("flood", &names)?;
    let service = services::event_service(&node, event(&names))?;
    let notifier = match load {
        Load::Flood => Some(service.notifier_builder().create().context("the free notifier slot")?),
        _ => None,
    };
    let mut count = 0u64;
    while !stop.load(Ordering::Relaxed) {
        for _ in 0..1024 {
            match &notifier {
                Some(n) => {
                    let _ = n.notify();
                }
                None => std::hint::black_box(()),
            }
        }
        count += 1024;
    }
    if load == Load::Flood {
        sent.fetch_add(count, Ordering::Relaxed);
    }
    Ok(())
}

/// One run into `dir` with `load` beside it from tick 100 on; returns its
/// figures, and the notifications sent and for how long [s].
fn run_beside(dir: &Path, instance: &str, duration_s: f64, load: Load) -> Result<(RunFigures, u64, f64)> {
    let mut run = crate::faults::balbot_run(dir, instance, duration_s)?;
    // Both peers hold their notifiers before the flood takes the free slot.
    let mut probe = Probe::attach(instance)?;
    if !probe.wait_for(100, Duration::from_secs(60)) {
        let _ = run.kill();
        bail!("robot {instance} never reached tick 100");
    }
    let (stop, sent) = (Arc::new(AtomicBool::new(false)), Arc::new(AtomicU64::new(0)));
    let started = Instant::now();
    let events: [fn(&ServiceNames) -> &str; THREADS] = [state_ready, torque_ready];
    let threads: Vec<_> = events
        .into_iter()
        .filter(|_| load != Load::None)
        .map(|event| {
            let (inst, stop, sent) = (instance.to_string(), Arc::clone(&stop), Arc::clone(&sent));
            std::thread::spawn(move || spin(&inst, event, load, &stop, &sent))
        })
        .collect();
    let status = run.wait()?;
    stop.store(true, Ordering::Relaxed);
    let spun_s = started.elapsed().as_secs_f64();
    for t in threads {
        t.join().map_err(|_| anyhow::anyhow!("a flood thread panicked"))??;
    }
    if !balbot_harness::exit::run_completed(&status) {
        bail!("the run with {load:?} beside it failed ({status})");
    }
    Ok((RunFigures::of(&BalbotRun::read(dir)?), sent.load(Ordering::Relaxed), spun_s))
}

/// Run the measurement into `dir`.
pub fn measure(dir: &Path, base: &str, duration_s: f64) -> Result<FloodResult> {
    let (quiet, _, _) = run_beside(&dir.join("quiet"), &format!("{base}-quiet"), duration_s, Load::None)?;
    let (busy, _, _) = run_beside(&dir.join("busy"), &format!("{base}-busy"), duration_s, Load::Busy)?;
    let (flooded, notifications, flood_s) =
        run_beside(&dir.join("flooded"), &format!("{base}-flooded"), duration_s, Load::Flood)?;
    let result = FloodResult { duration_s, notifications, flood_s, quiet, busy, flooded };
    std::fs::write(dir.join("flood.toml"), toml::to_string(&result)?)?;
    Ok(result)
}

/// The report's section (also what `balbot bench-flood` prints).
pub fn render(f: &FloodResult) -> String {
    let verdict = |holds: bool| if holds { "holds" } else { "DOES NOT HOLD" };
    let mut out = String::new();
    out.push_str("\n## The loop under a notification flood\n\n");
    out.push_str(&format!(
        "`balbot run {SCENARIO}` at 1 kHz, event mode, {:.1} s, three times: left alone; beside {THREADS} threads \
         of another process spinning without notifying (the CPU a flood takes, without the flood); and beside the \
         same threads notifying both wake-up events ({} notifications in {:.1} s, {:.2} M/s), from tick 100 on.\n\n",
        f.duration_s,
        f.notifications,
        f.flood_s,
        f.notifications_per_s() / 1e6
    ));
    out.push_str(
        "| run | controller CPU per tick | plant CPU per tick | deadline misses | safe-mode entries | \
         flooded waits (plant / controller) |\n|---|---|---|---|---|---|\n",
    );
    for (name, r) in [("alone", &f.quiet), ("busy threads", &f.busy), ("flooded", &f.flooded)] {
        out.push_str(&format!(
            "| {name} | {:.1} µs | {:.1} µs | {} of {} | {} | {} / {} |\n",
            r.controller_cpu_per_tick_us,
            r.plant_cpu_per_tick_us,
            r.deadline_misses,
            r.ticks,
            r.safe_mode_entries,
            r.flooded_waits_plant,
            r.flooded_waits_controller
        ));
    }
    out.push_str(&format!(
        "\n- controller CPU per tick flooded {:.1} µs ≤ {FACTOR} × busy {:.1} µs → {}\n",
        f.flooded.controller_cpu_per_tick_us,
        f.busy.controller_cpu_per_tick_us,
        verdict(f.cpu_holds())
    ));
    out.push_str(&format!(
        "- deadline misses flooded {} ≤ {FACTOR} × max(busy {}, {MISS_FLOOR}) = {} → {}\n",
        f.flooded.deadline_misses,
        f.busy.deadline_misses,
        f.miss_bound(),
        verdict(f.misses_hold())
    ));
    out
}
