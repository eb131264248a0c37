//! The report of a two-process run: tracking summary, latency tables and the
//! verdict against the timing budget (period and deadline).

use anyhow::{Context, Result};
use balbot_controller::output::{self as controller_out, ControllerStatsFile};
use balbot_interfaces::latency::{table, Percentiles};
use balbot_interfaces::Scenario;
use balbot_plant::output::{self as plant_out, PlantStatsFile};
use balbot_plant::{trajectory, Summary};
use std::fmt::Write as _;
use std::path::Path;

pub const REPORT_TXT: &str = "report.txt";

fn pct(part_ns: u64, whole_ns: u64) -> f64 {
    100.0 * part_ns as f64 / whole_ns.max(1) as f64
}

fn get(map: &std::collections::BTreeMap<String, Percentiles>, key: &str) -> Percentiles {
    map.get(key).copied().unwrap_or_default()
}

/// Build the report from what the two processes wrote into `dir`.
pub fn build(scenario: &Scenario, dir: &Path) -> Result<String> {
    let rows = trajectory::read_csv(&dir.join(plant_out::TRAJECTORY_CSV)).context("reading trajectory.csv")?;
    let plant = PlantStatsFile::read(&dir.join(plant_out::STATS_TOML)).context("reading plant-stats.toml")?;
    let ctrl =
        ControllerStatsFile::read(&dir.join(controller_out::STATS_TOML)).context("reading controller-stats.toml")?;
    let summary = Summary::of(scenario, &rows);
    let s = &plant.stats;
    let period = s.period_ns;
    let rate = 1e9 / period as f64;

    let mut out = String::new();
    let _ = writeln!(out, "{summary}\n");
    let _ = writeln!(
        out,
        "latency at {rate:.0} Hz, wait {}, {} (plant: {}; controller: {})",
        s.wait,
        if s.lockstep { "lockstep" } else { "real time" },
        plant.realtime,
        ctrl.realtime
    );
    let compute = get(&ctrl.latency, "compute");
    let rtt = get(&plant.latency, "round_trip");
    out.push_str(&table(&[
        ("controller: compute (law step)", compute),
        ("controller: receive -> publish", get(&ctrl.latency, "receive_to_publish")),
        ("controller: transport (plant publish -> receive)", get(&ctrl.latency, "transport")),
        ("plant: round trip (publish -> torque received)", rtt),
        ("plant: period jitter (wake - scheduled)", get(&plant.latency, "jitter")),
    ]));
    let _ = writeln!(
        out,
        "\nticks: {} states published, {} answered in time, {} deadline misses{}, {} late answers, {} seq gaps (plant), {} seq gaps (controller)",
        s.states_published,
        s.answered_in_time,
        s.deadline_misses,
        s.first_miss_tick.map_or(String::new(), |t| format!(" (first at tick {t})")),
        s.late_answers,
        s.seq_gaps,
        ctrl.stats.seq_gaps
    );

    let _ = writeln!(
        out,
        "\ntiming budget: period {:.1} us, answer deadline {:.1} us after the tick",
        period as f64 / 1e3,
        s.deadline_ns as f64 / 1e3
    );
    let fits = compute.max_ns < s.deadline_ns;
    let _ = writeln!(
        out,
        "  controller step: p99.99 {:.2} us = {:.3} % of the period, max {:.2} us = {:.3} % -> {}",
        compute.p9999_ns as f64 / 1e3,
        pct(compute.p9999_ns, period),
        compute.max_ns as f64 / 1e3,
        pct(compute.max_ns, period),
        if fits { "FITS the deadline" } else { "EXCEEDS the deadline" }
    );
    if s.lockstep {
        let _ = writeln!(out, "  loop: lockstep (no deadline): {} states, every one answered", s.states_published);
    } else {
        let on_time = 100.0 * s.answered_in_time as f64 / s.states_published.max(1) as f64;
        let _ = writeln!(
            out,
            "  loop: round trip p99.99 {:.2} us, max {:.2} us; {on_time:.3} % of ticks answered before the deadline -> {}",
            rtt.p9999_ns as f64 / 1e3,
            rtt.max_ns as f64 / 1e3,
            if s.deadline_misses == 0 { "MET on every tick".to_string() } else { format!("MISSED {} ticks", s.deadline_misses) }
        );
    }
    Ok(out)
}
