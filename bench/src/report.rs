//! report.md: every figure beside its floor, measured in the same run, with
//! the ratios the targets are read against, the CPU each tick costs, and
//! percentile plots (PNG, log percentile axis as HdrHistogram's plotter
//! draws them). One function per section.

use crate::compute_floor::ComputeFloor;
use crate::faults::{self, FaultTiming};
use crate::machine;
use crate::mechanism::WakeMechanism;
use crate::peer::PeerResult;
use crate::suite::{balbot_dir, mechanism_dir, Cell, SuiteSpec, MECHANISM_RATES_HZ};
use crate::timer_floor::Cyclictest;
use anyhow::{Context, Result};
use balbot_controller::output::{self as cout, ControllerStatsFile};
use balbot_files::files::{self as pout, PlantStatsFile};
use balbot_model::ApplyMode;
use balbot_runtime::latency::{Hgrm, Percentiles};
use plotters::prelude::*;
use std::fmt::Write as _;
use std::path::Path;

const HEADER: &str =
    "| histogram | p50 | p90 | p99 | p99.9 | p99.99 | max | count | misses |\n|---|---|---|---|---|---|---|---|---|";

/// One balbot run of a cell (merged files of `balbot run`).
pub struct BalbotRun {
    pub plant: PlantStatsFile,
    pub controller: ControllerStatsFile,
}

impl BalbotRun {
    pub fn read(dir: &Path) -> Result<Self> {
        Ok(Self {
            plant: PlantStatsFile::read(&dir.join(pout::STATS_TOML)).context("plant stats")?,
            controller: ControllerStatsFile::read(&dir.join(cout::STATS_TOML)).context("controller stats")?,
        })
    }

    pub fn rtt(&self) -> Percentiles {
        self.plant.latency.get("round_trip").copied().unwrap_or_default()
    }

    pub fn compute(&self) -> Percentiles {
        self.controller.latency.get("compute").copied().unwrap_or_default()
    }

    /// Misses per tick run.
    pub fn miss_rate(&self) -> f64 {
        self.plant.stats.counters.deadline_misses as f64 / self.plant.stats.counters.states_published.max(1) as f64
    }

    pub fn on_time(&self) -> f64 {
        1.0 - self.miss_rate()
    }

    /// CPU per tick [µs] of the plant and the controller process (user + system).
    pub fn cpu_per_tick_us(&self) -> (f64, f64) {
        let per = |ns: u64, ticks: u64| ns as f64 / ticks.max(1) as f64 / 1e3;
        (
            per(self.plant.stats.cpu_process.total_ns(), self.plant.stats.counters.states_published),
            per(self.controller.stats.cpu_process.total_ns(), self.controller.stats.counters.states_received),
        )
    }
}

/// What one cell measured.
pub struct CellResult {
    pub cell: Cell,
    pub same_tick: BalbotRun,
    pub next_tick: BalbotRun,
    pub transport: PeerResult,
    pub transport_pong: PeerResult,
    pub uds: PeerResult,
    pub uds_controller: PeerResult,
    pub timer: PeerResult,
    pub cyclictest: Option<Cyclictest>,
}

impl CellResult {
    pub fn read(cell: Cell, dir: &Path) -> Result<Self> {
        let ctx = |what: &str| format!("{}: reading {what}", cell.tag());
        let peer = |name: &str| PeerResult::read(dir, name).with_context(|| ctx(name));
        Ok(Self {
            cell,
            same_tick: BalbotRun::read(&dir.join(balbot_dir(ApplyMode::SameTick))).with_context(|| ctx("balbot"))?,
            next_tick: BalbotRun::read(&dir.join(balbot_dir(ApplyMode::NextTick)))
                .with_context(|| ctx("balbot next-tick"))?,
            transport: peer("transport-floor")?,
            transport_pong: peer("transport-pong")?,
            uds: peer("uds-loop")?,
            uds_controller: peer("uds-controller")?,
            timer: peer("timer-floor")?,
            cyclictest: std::fs::read_to_string(dir.join("cyclictest.toml")).ok().and_then(|t| toml::from_str(&t).ok()),
        })
    }

    pub fn timer_overrun_rate(&self) -> f64 {
        self.timer.misses as f64 / self.timer.ticks.max(1) as f64
    }

    pub fn timer_overrun_rate_next_tick(&self) -> f64 {
        self.timer.misses_next_tick as f64 / self.timer.ticks.max(1) as f64
    }
}

/// One waiting mechanism at one rate.
pub struct MechanismResult {
    pub mechanism: WakeMechanism,
    pub rate_hz: f64,
    pub ping: PeerResult,
    pub pong: PeerResult,
    pub deadline: PeerResult,
}

fn us(ns: u64) -> String {
    format!("{:.2}", ns as f64 / 1e3)
}

fn row(out: &mut String, name: &str, p: &Percentiles, misses: Option<u64>) {
    let _ = writeln!(
        out,
        "| {name} | {} | {} | {} |",
        p.us_columns().join(" | "),
        p.count,
        misses.map_or("-".to_string(), |m| m.to_string())
    );
}

fn ratio(a: u64, b: u64) -> String {
    if b == 0 {
        "-".into()
    } else {
        format!("{:.2}", a as f64 / b as f64)
    }
}

fn rate_ratio(a: f64, b: f64) -> String {
    match (a, b) {
        (a, b) if b > 0.0 => format!("{:.2}", a / b),
        (0.0, _) => "0 / 0".into(),
        _ => "∞ (timer never overran)".into(),
    }
}

/// Percentile distributions of one cell's round trips and floors.
pub fn plot_cell(path: &Path, title: &str, series: &[(&str, &Path)]) -> Result<()> {
    let curves: Vec<(&str, Vec<(f64, f64)>)> = series
        .iter()
        .filter_map(|(name, p)| {
            let h = Hgrm::read(p).ok()?;
            let pts: Vec<(f64, f64)> =
                h.rows.iter().filter(|r| r.1 < 1.0).map(|r| (1.0 / (1.0 - r.1), r.0.max(1e-3))).collect();
            (!pts.is_empty()).then_some((*name, pts))
        })
        .collect();
    let x_max = curves.iter().flat_map(|(_, c)| c.iter().map(|p| p.0)).fold(10.0, f64::max);
    let y_max = curves.iter().flat_map(|(_, c)| c.iter().map(|p| p.1)).fold(1.0, f64::max);
    let root = BitMapBackend::new(path, (1000, 600)).into_drawing_area();
    let draw = || -> Result<(), Box<dyn std::error::Error>> {
        root.fill(&WHITE)?;
        let mut chart = ChartBuilder::on(&root)
            .caption(title, ("sans-serif", 22))
            .margin(15)
            .x_label_area_size(45)
            .y_label_area_size(70)
            .build_cartesian_2d((1.0..x_max * 1.5).log_scale(), (0.1..y_max * 2.0).log_scale())?;
        chart
            .configure_mesh()
            .x_desc("percentile, as 1/(1-p): 10 = 90 %, 100 = 99 %, 1000 = 99.9 %")
            .y_desc("latency [us]")
            .draw()?;
        for (i, (name, pts)) in curves.iter().enumerate() {
            let color = Palette99::pick(i).to_rgba();
            chart
                .draw_series(LineSeries::new(pts.iter().copied(), color.stroke_width(2)))?
                .label(*name)
                .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], color.stroke_width(2)));
        }
        chart.configure_series_labels().background_style(WHITE.mix(0.8)).border_style(BLACK).draw()?;
        root.present()?;
        Ok(())
    };
    draw().map_err(|e| anyhow::anyhow!("plotting {}: {e}", path.display()))
}

pub fn render(
    spec: &SuiteSpec,
    cells: &[Cell],
    floor: &ComputeFloor,
    fault: &FaultTiming,
    flood: &crate::flood::FloodResult,
    bus: &crate::bus::BusBudget,
) -> Result<String> {
    let results: Vec<CellResult> =
        cells.iter().map(|c| CellResult::read(*c, &spec.out.join("cells").join(c.tag()))).collect::<Result<_>>()?;
    let mut mechanisms = Vec::new();
    for rate_hz in MECHANISM_RATES_HZ {
        for mechanism in WakeMechanism::ALL {
            let dir = mechanism_dir(&spec.out, mechanism, rate_hz);
            let read = |name: &str| PeerResult::read(&dir, name).with_context(|| format!("{}: {name}", dir.display()));
            mechanisms.push(MechanismResult {
                mechanism,
                rate_hz,
                ping: read("ping")?,
                pong: read("pong")?,
                deadline: read("deadline")?,
            });
        }
    }
    let mut out = String::new();
    let _ = writeln!(out, "# balbot latency benchmark\n");
    let _ = writeln!(
        out,
        "`balbot bench {}`: {} cells, {} s per measurement; scenario `{}`. All values in µs. \
         Every figure in a cell was measured in the same run as its floors, on this machine.\n",
        if spec.quick { "--quick" } else { "--full" },
        cells.len(),
        spec.duration_s,
        crate::suite::SCENARIO
    );
    machine_section(&mut out, &results);
    compute_section(&mut out, floor);
    cells_section(&mut out, spec, &results)?;
    apply_section(&mut out, &results);
    mechanism_section(&mut out, &mechanisms);
    cpu_section(&mut out, &results);
    ratio_section(&mut out, &results);
    budget_section(&mut out, &results);
    fault_section(&mut out, fault);
    out.push_str(&crate::flood::render(flood));
    out.push_str(&crate::bus::render(bus));
    targets_section(&mut out, floor, &results, fault);
    misses_section(&mut out, &results);
    Ok(out)
}

fn machine_section(out: &mut String, results: &[CellResult]) {
    let m = machine::facts();
    let _ = writeln!(out, "## Machine\n");
    let _ = writeln!(out, "| fact | value |\n|---|---|");
    let _ = writeln!(
        out,
        "| CPU | {} |\n| cores | {} |\n| kernel | {} |\n| preemption | {} |",
        m.cpu_model, m.cores, m.kernel, m.preemption
    );
    let _ = writeln!(
        out,
        "| sched_rt_runtime_us (RT throttling) | {} |\n| clocksource | {} |\n| cyclictest | {} |",
        m.rt_runtime_us,
        m.clocksource,
        if m.cyclictest { "installed" } else { "not installed" }
    );
    if let Some(r) = results.iter().find(|r| r.cell.rt) {
        let _ = writeln!(
            out,
            "| real-time cells, plant | {} |\n| real-time cells, controller | {} |",
            r.same_tick.plant.realtime, r.same_tick.controller.realtime
        );
    }
    if let Some(r) = results.iter().find(|r| !r.cell.rt) {
        let _ = writeln!(out, "| default cells, plant | {} |", r.same_tick.plant.realtime);
    }
}

fn compute_section(out: &mut String, floor: &ComputeFloor) {
    let _ = writeln!(out, "\n## Compute floor (in-process, hot caches)\n");
    let _ = writeln!(out, "{HEADER}");
    row(out, "controller step", &floor.controller_step.percentiles(), None);
    row(out, "plant step (RK4, 4 sub-steps)", &floor.plant_step.percentiles(), None);
}

fn cells_section(out: &mut String, spec: &SuiteSpec, results: &[CellResult]) -> Result<()> {
    let _ = writeln!(out, "\n## Cells\n");
    let _ = writeln!(
        out,
        "Round trip: same-tick, state published → answer received by the plant; next-tick, state published → \
         answer published (the plant takes it at the next tick). Misses: answers not in by their deadline \
         (same-tick: half a period; next-tick: the next tick less the margin).\n"
    );
    for r in results {
        let tag = r.cell.tag();
        let _ = writeln!(out, "### {tag}\n");
        let _ = writeln!(out, "{HEADER}");
        let (s, n) = (&r.same_tick, &r.next_tick);
        row(out, "balbot round trip (same-tick)", &s.rtt(), Some(s.plant.stats.counters.deadline_misses));
        row(out, "balbot round trip (next-tick)", &n.rtt(), Some(n.plant.stats.counters.deadline_misses));
        row(out, "balbot controller compute", &s.compute(), None);
        row(out, "balbot period jitter", &s.plant.latency.get("jitter").copied().unwrap_or_default(), None);
        row(out, "transport floor (raw iceoryx2 ping-pong)", &r.transport.latency, Some(r.transport.misses));
        row(out, "Unix-socket loop round trip", &r.uds.latency, Some(r.uds.misses));
        row(out, "OS timer floor (wake-up lateness)", &r.timer.latency, Some(r.timer.misses));
        for (what, note) in [("Unix-socket loop", &r.uds_controller.note), ("transport floor", &r.transport_pong.note)]
        {
            if let Some(n) = note {
                let _ = writeln!(out, "\n{what}: ended early: {n} (its figures cover what it served)");
            }
        }
        if let Some(c) = r.cyclictest {
            let _ = writeln!(
                out,
                "\ncyclictest at the same interval and priority: min {} µs, avg {} µs, max {} µs, {} overflows",
                c.min_us, c.avg_us, c.max_us, c.overflows
            );
        }
        let plot = format!("cells/{tag}/percentiles.png");
        let dir = spec.out.join("cells").join(&tag);
        plot_cell(
            &spec.out.join(&plot),
            &format!("{tag}: round trips and floors"),
            &[
                ("balbot round trip", &dir.join("balbot").join(pout::ROUND_TRIP_HGRM)),
                ("balbot round trip (next-tick)", &dir.join("balbot-next-tick").join(pout::ROUND_TRIP_HGRM)),
                ("transport floor", &dir.join("transport-floor.hgrm")),
                ("Unix-socket loop", &dir.join("uds-loop.hgrm")),
                ("OS timer lateness", &dir.join("timer-floor.hgrm")),
            ],
        )?;
        let _ = writeln!(out, "\n![percentiles]({plot})\n");
    }
    Ok(())
}

fn apply_section(out: &mut String, results: &[CellResult]) {
    let _ = writeln!(out, "## Apply modes side by side (same cell, same run)\n");
    let _ = writeln!(
        out,
        "On time: share of ticks whose answer met its deadline. Each miss rate is read against the OS timer's \
         overrun rate at that mode's own deadline (a wake-up later than it), measured in the same cell.\n"
    );
    let _ = writeln!(
        out,
        "| cell | same-tick on time | next-tick on time | same-tick miss ÷ timer overrun (½ period) | \
         next-tick miss ÷ timer overrun (next tick − margin) | CPU per tick, plant: same / next [µs] |"
    );
    let _ = writeln!(out, "|---|---|---|---|---|---|");
    for r in results {
        let (s, n) = (&r.same_tick, &r.next_tick);
        let _ = writeln!(
            out,
            "| {} | {:.3} % | {:.3} % | {} | {} | {:.1} / {:.1} |",
            r.cell.tag(),
            100.0 * s.on_time(),
            100.0 * n.on_time(),
            rate_ratio(s.miss_rate(), r.timer_overrun_rate()),
            rate_ratio(n.miss_rate(), r.timer_overrun_rate_next_tick()),
            s.cpu_per_tick_us().0,
            n.cpu_per_tick_us().0,
        );
    }
}

fn mechanism_section(out: &mut String, mechanisms: &[MechanismResult]) {
    let _ = writeln!(out, "\n## Waiting mechanisms (event mode, default scheduling)\n");
    let _ = writeln!(
        out,
        "Each way of waiting for the peer with a deadline, in a raw iceoryx2 ping-pong (a notified wake: round trip \
         and CPU per tick of each side) and in the deadline floor (waits of half a period that nobody answers: how \
         late they end, CPU per wait). `timed-wait` is iceoryx2's `Listener::timed_wait`; `ppoll` waits on the \
         listener's descriptor every time; `balbot` is what the loops use (jiffy-timed while the deadline is far, \
         `ppoll` near it).\n"
    );
    let _ = writeln!(
        out,
        "| rate | mechanism | round trip p50 | p99 | misses | CPU/tick ping | CPU/tick pong | unanswered: late p50 | p99 | max | waits | CPU/wait |"
    );
    let _ = writeln!(out, "|---|---|---|---|---|---|---|---|---|---|---|---|");
    for m in mechanisms {
        let (p, d) = (&m.ping.latency, &m.deadline.latency);
        let _ = writeln!(
            out,
            "| {:.0} Hz | {} | {} | {} | {} | {:.1} | {:.1} | {} | {} | {} | {} | {:.1} |",
            m.rate_hz,
            m.mechanism.name(),
            us(p.p50_ns),
            us(p.p99_ns),
            m.ping.misses,
            m.ping.cpu_per_tick_us(),
            m.pong.cpu_per_tick_us(),
            us(d.p50_ns),
            us(d.p99_ns),
            us(d.max_ns),
            m.deadline.ticks,
            m.deadline.cpu_per_tick_us(),
        );
    }
}

fn cpu_section(out: &mut String, results: &[CellResult]) {
    let _ = writeln!(out, "\n## CPU per tick (user + system, the kernel's accounting)\n");
    let _ = writeln!(
        out,
        "Each process's CPU over its measurement ÷ its ticks, in µs: what a tick costs beside how long it took.\n"
    );
    let _ = writeln!(
        out,
        "| cell | balbot plant | balbot controller | transport ping | transport pong | UDS plant | UDS controller | timer floor |"
    );
    let _ = writeln!(out, "|---|---|---|---|---|---|---|---|");
    for r in results {
        let (p, c) = r.same_tick.cpu_per_tick_us();
        let _ = writeln!(
            out,
            "| {} | {p:.1} | {c:.1} | {:.1} | {:.1} | {:.1} | {:.1} | {:.1} |",
            r.cell.tag(),
            r.transport.cpu_per_tick_us(),
            r.transport_pong.cpu_per_tick_us(),
            r.uds.cpu_per_tick_us(),
            r.uds_controller.cpu_per_tick_us(),
            r.timer.cpu_per_tick_us(),
        );
    }
}

fn ratio_section(out: &mut String, results: &[CellResult]) {
    let _ = writeln!(out, "\n## Ratios (same cell, same run; same-tick)\n");
    let _ = writeln!(out, "| cell | RTT ÷ transport p50 | RTT ÷ transport p99 | balbot ÷ UDS p50 | balbot ÷ UDS p99 | miss rate | timer overrun rate | miss ÷ overrun |");
    let _ = writeln!(out, "|---|---|---|---|---|---|---|---|");
    for r in results {
        let (a, t, u) = (r.same_tick.rtt(), r.transport.latency, r.uds.latency);
        let _ = writeln!(
            out,
            "| {} | {} | {} | {} | {} | {:.4} % | {:.4} % | {} |",
            r.cell.tag(),
            ratio(a.p50_ns, t.p50_ns),
            ratio(a.p99_ns, t.p99_ns),
            ratio(a.p50_ns, u.p50_ns),
            ratio(a.p99_ns, u.p99_ns),
            r.same_tick.miss_rate() * 100.0,
            r.timer_overrun_rate() * 100.0,
            rate_ratio(r.same_tick.miss_rate(), r.timer_overrun_rate())
        );
    }
}

fn budget_section(out: &mut String, results: &[CellResult]) {
    let _ = writeln!(out, "\n## Timing budget\n");
    let _ = writeln!(out, "| cell | period | controller step p99.99 | share | max | share | on time same-tick | on time next-tick |\n|---|---|---|---|---|---|---|---|");
    for r in results {
        let c = r.same_tick.compute();
        let p = r.cell.period_ns() as f64;
        let _ = writeln!(
            out,
            "| {} | {:.0} µs | {} µs | {:.2} % | {} µs | {:.2} % | {:.3} % | {:.3} % |",
            r.cell.tag(),
            p / 1e3,
            us(c.p9999_ns),
            100.0 * c.p9999_ns as f64 / p,
            us(c.max_ns),
            100.0 * c.max_ns as f64 / p,
            100.0 * r.same_tick.on_time(),
            100.0 * r.next_tick.on_time()
        );
    }
}

fn fault_section(out: &mut String, f: &FaultTiming) {
    let _ = writeln!(out, "\n## The clock under a frozen controller\n");
    let _ = writeln!(
        out,
        "`balbot run {}` at 1 kHz, event mode, {:.1} s, its controller SIGSTOPped for {:.2} s from a quarter of the run \
         on; beside it a run served throughout and the OS timer floor of cell 1000hz-event-default, same bench run.\n",
        faults::SCENARIO,
        f.duration_s,
        f.frozen_s
    );
    let _ = writeln!(out, "{HEADER}");
    row(out, "period jitter, served run", &f.served_jitter, None);
    row(out, "period jitter, controller frozen", &f.frozen_jitter, None);
    row(out, "deadline overshoot, controller frozen", &f.frozen_overshoot, None);
    row(out, "OS timer floor (wake-up lateness)", &f.timer, None);
    let _ = writeln!(
        out,
        "\n- the plant advanced {} ticks in the {} periods the controller was frozen",
        f.ticks_while_frozen, f.periods_while_frozen
    );
    let _ = writeln!(
        out,
        "- jitter p99 with the controller frozen {} µs ≤ max({} × served p99 {} µs, {} µs) = {} µs → {}",
        us(f.frozen_jitter.p99_ns),
        faults::JITTER_FACTOR,
        us(f.served_jitter.p99_ns),
        us(faults::JITTER_FLOOR_NS),
        us(f.jitter_bound_ns()),
        if f.jitter_holds() { "holds" } else { "DOES NOT HOLD" }
    );
    let _ = writeln!(
        out,
        "- deadline overshoot p99 {} µs ≤ {} × timer floor p99 {} µs = {} µs → {}",
        us(f.frozen_overshoot.p99_ns),
        faults::OVERSHOOT_FACTOR,
        us(f.timer.p99_ns),
        us(f.overshoot_bound_ns()),
        if f.overshoot_holds() { "holds" } else { "DOES NOT HOLD" }
    );
}

fn targets_section(out: &mut String, floor: &ComputeFloor, results: &[CellResult], fault: &FaultTiming) {
    let _ = writeln!(out, "\n## Targets\n");
    let cf = floor.controller_step.percentiles();
    let spin_rt_10k = results.iter().find(|r| r.cell.rate_hz == 10000.0 && r.cell.wait.name() == "spin" && r.cell.rt);
    let worst = |f: &dyn Fn(&CellResult) -> f64| results.iter().map(f).fold(0.0, f64::max);
    let spin_uds = results
        .iter()
        .filter(|r| r.cell.wait.name() == "spin")
        .map(|r| r.uds.latency.p50_ns as f64 / r.same_tick.rtt().p50_ns.max(1) as f64)
        .fold(f64::INFINITY, f64::min);
    let met = |ok: bool| if ok { "met" } else { "missed" };
    let unbounded = results.iter().filter(|r| r.same_tick.miss_rate() > 0.0 && r.timer_overrun_rate() == 0.0).count();
    let finite = results
        .iter()
        .filter(|r| r.timer_overrun_rate() > 0.0)
        .map(|r| r.same_tick.miss_rate() / r.timer_overrun_rate())
        .fold(0.0, f64::max);
    let event_1k = results.iter().find(|r| r.cell.rate_hz == 1000.0 && r.cell.wait.name() == "event" && !r.cell.rt);
    let lines = [
        format!("controller step p50 ≤ 0.5 µs: {} µs (compute floor) → {}", us(cf.p50_ns), met(cf.p50_ns <= 500)),
        format!("controller step p99 ≤ 1 µs: {} µs (compute floor) → {}", us(cf.p99_ns), met(cf.p99_ns <= 1000)),
        format!(
            "round trip ≤ 1.2 × transport floor at p50 and p99: worst cell {:.2} (p50), {:.2} (p99)",
            worst(&|r| r.same_tick.rtt().p50_ns as f64 / r.transport.latency.p50_ns.max(1) as f64),
            worst(&|r| r.same_tick.rtt().p99_ns as f64 / r.transport.latency.p99_ns.max(1) as f64)
        ),
        format!(
            "deadline-miss rate ≤ 1.1 × the OS timer's overrun rate: worst finite ratio {finite:.2}; \
             {unbounded} cell(s) missed deadlines while the timer never overran"
        ),
        match event_1k {
            Some(r) => format!(
                "next-tick at 1 kHz event: miss rate {:.3} % ≤ same-tick's {:.3} % → {}; ≤ 1.1 × timer overrun at \
                 its deadline ({:.3} %) → {}",
                100.0 * r.next_tick.miss_rate(),
                100.0 * r.same_tick.miss_rate(),
                met(r.next_tick.miss_rate() <= r.same_tick.miss_rate()),
                100.0 * r.timer_overrun_rate_next_tick(),
                met(r.next_tick.miss_rate() <= 1.1 * r.timer_overrun_rate_next_tick())
            ),
            None => "next-tick at 1 kHz event: not measured".to_string(),
        },
        format!("≥ 2× faster than the Unix-socket loop at p50 in spin mode: smallest UDS ÷ balbot {spin_uds:.2}"),
        format!(
            "10 kHz spin pinned, ≥ 99.9 % of ticks on time: same-tick {}, next-tick {}",
            spin_rt_10k.map_or("not measured".to_string(), |r| format!("{:.3} %", 100.0 * r.same_tick.on_time())),
            spin_rt_10k.map_or("not measured".to_string(), |r| format!("{:.3} %", 100.0 * r.next_tick.on_time()))
        ),
        format!(
            "a frozen controller leaves the clock alone: jitter {}, overshoot {}",
            met(fault.jitter_holds()),
            met(fault.overshoot_holds())
        ),
    ];
    for l in lines {
        let _ = writeln!(out, "- {l}");
    }
}

/// Where a target is missed, the floors measured in the same cells say why.
fn misses_section(out: &mut String, results: &[CellResult]) {
    let _ = writeln!(out, "\n### Reading the misses\n");
    let spin: Vec<&CellResult> = results.iter().filter(|r| r.cell.wait.name() == "spin").collect();
    let gaps: Vec<f64> =
        spin.iter().map(|r| (r.same_tick.rtt().p50_ns as f64 - r.transport.latency.p50_ns as f64) / 1e3).collect();
    let compute: Vec<f64> = spin.iter().map(|r| r.same_tick.compute().p50_ns as f64 / 1e3).collect();
    let range = |v: &[f64]| {
        (v.iter().copied().fold(f64::INFINITY, f64::min), v.iter().copied().fold(f64::NEG_INFINITY, f64::max))
    };
    let ((g0, g1), (c0, c1)) = (range(&gaps), range(&compute));
    let _ = writeln!(
        out,
        "- Round trip over the transport floor, spin cells: from {g0:+.2} to {g1:+.2} µs at p50, of which the law itself takes \
         {c0:.2} to {c1:.2} µs (compute p50 in the loop; under SCHED_FIFO the controller sleeps half a period to stay \
         under RT throttling and runs on cold caches); the rest is validation, two clock reads and the trace fields. \
         At p99 both sides are dominated by the host's stalls."
    );
    let worse: Vec<String> = results
        .iter()
        .filter(|r| r.timer_overrun_rate() > 0.0 && r.same_tick.miss_rate() > 1.1 * r.timer_overrun_rate())
        .map(|r| {
            format!(
                "{} (misses {:.2} %, timer {:.2} %, raw ping-pong {:.2} %)",
                r.cell.tag(),
                100.0 * r.same_tick.miss_rate(),
                100.0 * r.timer_overrun_rate(),
                100.0 * r.transport.misses as f64 / r.transport.ticks.max(1) as f64
            )
        })
        .collect();
    if !worse.is_empty() {
        let _ = writeln!(
            out,
            "- More same-tick misses than timer overruns: {}. A same-tick answer waits for a timer wake-up and then for \
             two hand-overs between processes (the controller's, the plant's) within half a period; the timer floor \
             has only the first. Where the raw iceoryx2 ping-pong misses as often, the floor itself is the limit; \
             next-tick gives the hand-overs the whole period.",
            worse.join("; ")
        );
    }
    if let Some(r) = results.iter().find(|r| r.cell.rate_hz == 10000.0 && r.cell.wait.name() == "spin" && r.cell.rt) {
        let t = r.timer.latency;
        let _ = writeln!(
            out,
            "- 10 kHz spin pinned: the plant spins only the last {:.0} µs before a tick (a quarter period, to stay \
             under RT throttling); the timer floor in that cell wakes {} µs late at p90 and {} µs at p99 against a \
             {:.0} µs same-tick deadline, so late wake-ups, not the loop, cost those ticks. A larger spin margin or \
             `kernel.sched_rt_runtime_us = -1` trades CPU for them.",
            (r.cell.period_ns() / 4).min(balbot_plant::process::DEFAULT_SPIN_MARGIN_NS) as f64 / 1e3,
            us(t.p90_ns),
            us(t.p99_ns),
            r.cell.period_ns() as f64 / 2e3
        );
    }
}
