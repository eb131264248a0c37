//! report.md: every figure beside its floor, measured in the same run, with
//! the ratios the targets are read against, and percentile plots (PNG, log
//! percentile axis as HdrHistogram's plotter draws them).

use crate::compute_floor::ComputeFloor;
use crate::machine;
use crate::peer::PeerResult;
use crate::suite::{Cell, SuiteSpec};
use crate::timer_floor::Cyclictest;
use anyhow::{Context, Result};
use balbot_controller::output::{self as cout, ControllerStatsFile};
use balbot_interfaces::latency::{Hgrm, Percentiles};
use balbot_plant::output::{self as pout, PlantStatsFile};
use plotters::prelude::*;
use std::fmt::Write as _;
use std::path::Path;

/// What one cell measured.
pub struct CellResult {
    pub cell: Cell,
    pub plant: PlantStatsFile,
    pub controller: ControllerStatsFile,
    pub transport: PeerResult,
    pub uds: PeerResult,
    pub timer: PeerResult,
    pub cyclictest: Option<Cyclictest>,
}

impl CellResult {
    pub fn read(cell: Cell, dir: &Path) -> Result<Self> {
        let ctx = |what: &str| format!("{}: reading {what}", cell.tag());
        Ok(Self {
            cell,
            plant: PlantStatsFile::read(&dir.join("balbot").join(pout::STATS_TOML))
                .with_context(|| ctx("plant stats"))?,
            controller: ControllerStatsFile::read(&dir.join("balbot").join(cout::STATS_TOML))
                .with_context(|| ctx("controller stats"))?,
            transport: PeerResult::read(dir, "transport-floor").with_context(|| ctx("transport floor"))?,
            uds: PeerResult::read(dir, "uds-loop").with_context(|| ctx("unix-socket loop"))?,
            timer: PeerResult::read(dir, "timer-floor").with_context(|| ctx("timer floor"))?,
            cyclictest: std::fs::read_to_string(dir.join("cyclictest.toml")).ok().and_then(|t| toml::from_str(&t).ok()),
        })
    }

    pub fn rtt(&self) -> Percentiles {
        self.plant.latency.get("round_trip").copied().unwrap_or_default()
    }

    pub fn compute(&self) -> Percentiles {
        self.controller.latency.get("compute").copied().unwrap_or_default()
    }

    pub fn miss_rate(&self) -> f64 {
        self.plant.stats.deadline_misses as f64 / self.plant.stats.states_published.max(1) as f64
    }

    pub fn timer_overrun_rate(&self) -> f64 {
        self.timer.misses as f64 / self.timer.ticks.max(1) as f64
    }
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

pub fn render(spec: &SuiteSpec, cells: &[Cell], floor: &ComputeFloor) -> Result<String> {
    let results: Vec<CellResult> =
        cells.iter().map(|c| CellResult::read(*c, &spec.out.join("cells").join(c.tag()))).collect::<Result<_>>()?;
    let m = machine::facts();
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
            r.plant.realtime, r.controller.realtime
        );
    }
    if let Some(r) = results.iter().find(|r| !r.cell.rt) {
        let _ = writeln!(out, "| default cells, plant | {} |", r.plant.realtime);
    }

    let _ = writeln!(out, "\n## Compute floor (in-process, hot caches)\n");
    let header = "| histogram | p50 | p90 | p99 | p99.9 | p99.99 | max | count | misses |\n|---|---|---|---|---|---|---|---|---|";
    let _ = writeln!(out, "{header}");
    row(&mut out, "controller step", &floor.controller_step.percentiles(), None);
    row(&mut out, "plant step (RK4, 4 sub-steps)", &floor.plant_step.percentiles(), None);

    let _ = writeln!(out, "\n## Cells\n");
    for r in &results {
        let tag = r.cell.tag();
        let _ = writeln!(out, "### {tag}\n");
        let _ = writeln!(out, "{header}");
        row(&mut out, "balbot round trip", &r.rtt(), Some(r.plant.stats.deadline_misses));
        row(&mut out, "balbot controller compute", &r.compute(), None);
        row(&mut out, "balbot period jitter", &r.plant.latency.get("jitter").copied().unwrap_or_default(), None);
        row(&mut out, "transport floor (raw iceoryx2 ping-pong)", &r.transport.latency, Some(r.transport.misses));
        row(&mut out, "Unix-socket loop round trip", &r.uds.latency, Some(r.uds.misses));
        row(&mut out, "OS timer floor (wake-up lateness)", &r.timer.latency, Some(r.timer.misses));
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
                ("transport floor", &dir.join("transport-floor.hgrm")),
                ("Unix-socket loop", &dir.join("uds-loop.hgrm")),
                ("OS timer lateness", &dir.join("timer-floor.hgrm")),
            ],
        )?;
        let _ = writeln!(out, "\n![percentiles]({plot})\n");
    }

    let _ = writeln!(out, "## Ratios (same cell, same run)\n");
    let _ = writeln!(out, "| cell | RTT ÷ transport p50 | RTT ÷ transport p99 | balbot ÷ UDS p50 | balbot ÷ UDS p99 | miss rate | timer overrun rate | miss ÷ overrun |");
    let _ = writeln!(out, "|---|---|---|---|---|---|---|---|");
    for r in &results {
        let (a, t, u) = (r.rtt(), r.transport.latency, r.uds.latency);
        let _ = writeln!(
            out,
            "| {} | {} | {} | {} | {} | {:.4} % | {:.4} % | {} |",
            r.cell.tag(),
            ratio(a.p50_ns, t.p50_ns),
            ratio(a.p99_ns, t.p99_ns),
            ratio(a.p50_ns, u.p50_ns),
            ratio(a.p99_ns, u.p99_ns),
            r.miss_rate() * 100.0,
            r.timer_overrun_rate() * 100.0,
            rate_ratio(r.miss_rate(), r.timer_overrun_rate())
        );
    }

    let _ = writeln!(out, "\n## Timing budget\n");
    let _ = writeln!(out, "| cell | period | controller step p99.99 | share | max | share | ticks on time |\n|---|---|---|---|---|---|---|");
    for r in &results {
        let c = r.compute();
        let p = r.cell.period_ns() as f64;
        let _ = writeln!(
            out,
            "| {} | {:.0} µs | {} µs | {:.2} % | {} µs | {:.2} % | {:.3} % |",
            r.cell.tag(),
            p / 1e3,
            us(c.p9999_ns),
            100.0 * c.p9999_ns as f64 / p,
            us(c.max_ns),
            100.0 * c.max_ns as f64 / p,
            100.0 * (1.0 - r.miss_rate())
        );
    }

    let _ = writeln!(out, "\n## Targets\n");
    let cf = floor.controller_step.percentiles();
    let spin_rt_10k = results.iter().find(|r| r.cell.rate_hz == 10000.0 && r.cell.wait.name() == "spin" && r.cell.rt);
    let worst = |f: &dyn Fn(&CellResult) -> f64| results.iter().map(f).fold(0.0, f64::max);
    let spin_uds = results
        .iter()
        .filter(|r| r.cell.wait.name() == "spin")
        .map(|r| r.uds.latency.p50_ns as f64 / r.rtt().p50_ns.max(1) as f64)
        .fold(f64::INFINITY, f64::min);
    let lines = [
        format!(
            "controller step p50 ≤ 0.5 µs: {} µs (compute floor) → {}",
            us(cf.p50_ns),
            if cf.p50_ns <= 500 { "met" } else { "missed" }
        ),
        format!(
            "controller step p99 ≤ 1 µs: {} µs (compute floor) → {}",
            us(cf.p99_ns),
            if cf.p99_ns <= 1000 { "met" } else { "missed" }
        ),
        format!(
            "round trip ≤ 1.2 × transport floor at p50 and p99: worst cell {:.2} (p50), {:.2} (p99)",
            worst(&|r| r.rtt().p50_ns as f64 / r.transport.latency.p50_ns.max(1) as f64),
            worst(&|r| r.rtt().p99_ns as f64 / r.transport.latency.p99_ns.max(1) as f64)
        ),
        {
            let unbounded = results.iter().filter(|r| r.miss_rate() > 0.0 && r.timer_overrun_rate() == 0.0).count();
            let finite = results
                .iter()
                .filter(|r| r.timer_overrun_rate() > 0.0)
                .map(|r| r.miss_rate() / r.timer_overrun_rate())
                .fold(0.0, f64::max);
            format!(
                "deadline-miss rate ≤ 1.1 × the OS timer's overrun rate: worst finite ratio {finite:.2}; \
                 {unbounded} cell(s) missed deadlines while the timer never overran"
            )
        },
        format!("≥ 2× faster than the Unix-socket loop at p50 in spin mode: smallest UDS ÷ balbot {spin_uds:.2}"),
        format!(
            "10 kHz spin pinned, ≥ 99.9 % of ticks on time: {}",
            spin_rt_10k.map_or("not measured".to_string(), |r| format!("{:.3} %", 100.0 * (1.0 - r.miss_rate())))
        ),
    ];
    for l in lines {
        let _ = writeln!(out, "- {l}");
    }

    // Where a target is missed, the floors measured in the same cells say why.
    let _ = writeln!(out, "\n### Reading the misses\n");
    let spin: Vec<&CellResult> = results.iter().filter(|r| r.cell.wait.name() == "spin").collect();
    let gaps: Vec<f64> =
        spin.iter().map(|r| (r.rtt().p50_ns as f64 - r.transport.latency.p50_ns as f64) / 1e3).collect();
    let compute: Vec<f64> = spin.iter().map(|r| r.compute().p50_ns as f64 / 1e3).collect();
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
        .filter(|r| r.timer_overrun_rate() > 0.0 && r.miss_rate() > 1.1 * r.timer_overrun_rate())
        .map(|r| {
            format!(
                "{} (misses {:.2} %, timer {:.2} %, raw ping-pong {:.2} %)",
                r.cell.tag(),
                100.0 * r.miss_rate(),
                100.0 * r.timer_overrun_rate(),
                100.0 * r.transport.misses as f64 / r.transport.ticks.max(1) as f64
            )
        })
        .collect();
    if !worse.is_empty() {
        let _ = writeln!(
            out,
            "- More misses than timer overruns: {}. A tick waits for a timer wake-up and then for two hand-overs \
             between processes (the controller's, the plant's); the timer floor has only the first. Where the raw \
             iceoryx2 ping-pong misses as often, the floor itself is the limit.",
            worse.join("; ")
        );
    }
    if let Some(r) = spin_rt_10k {
        let t = r.timer.latency;
        let _ = writeln!(
            out,
            "- 10 kHz spin pinned: the plant spins only the last {:.0} µs before a tick (a quarter period, to stay \
             under RT throttling); the timer floor in that cell wakes {} µs late at p90 and {} µs at p99 against a \
             {:.0} µs deadline, so late wake-ups, not the loop, cost those ticks. A larger spin margin or \
             `kernel.sched_rt_runtime_us = -1` trades CPU for them.",
            (r.cell.period_ns() / 4).min(balbot_plant::process::DEFAULT_SPIN_MARGIN_NS) as f64 / 1e3,
            us(t.p90_ns),
            us(t.p99_ns),
            r.cell.period_ns() as f64 / 2e3
        );
    }
    Ok(out)
}
