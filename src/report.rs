//! The report of a two-process run: tracking summary, latency tables, the
//! verdict against the timing budget (period and deadline), and what the
//! supervisor saw — deaths, restarts, safe-mode intervals, overruns — with
//! tick numbers.

use crate::merge::{read_stats, Merged};
use crate::supervisor::Outcome;
use anyhow::{Context, Result};
use balbot_files::files as plant_out;
use balbot_files::trajectory;
use balbot_model::Scenario;
use balbot_runtime::latency::{table, Percentiles};
use balbot_simulator::Summary;
use std::fmt::Write as _;
use std::path::Path;

pub const REPORT_TXT: &str = "report.txt";
/// Overrun events listed one by one before the report summarises the rest.
const LISTED_OVERRUNS: usize = 10;

fn pct(part_ns: u64, whole_ns: u64) -> f64 {
    100.0 * part_ns as f64 / whole_ns.max(1) as f64
}

fn get(map: &std::collections::BTreeMap<String, Percentiles>, key: &str) -> Percentiles {
    map.get(key).copied().unwrap_or_default()
}

/// Build the report from the merged files in `dir`.
pub fn build(scenario: &Scenario, dir: &Path, outcome: &Outcome, merged: &Merged) -> Result<String> {
    let rows = trajectory::stream_csv(&dir.join(plant_out::TRAJECTORY_CSV)).context("reading trajectory.csv")?;
    let summary = Summary::of_rows(scenario, rows);
    let mut out = String::new();
    if summary.rows == 0 {
        let _ = writeln!(out, "no trajectory: the plant recorded no tick\n");
    } else {
        let _ = writeln!(out, "{summary}\n");
    }
    let (plant, ctrl) = read_stats(dir);
    match (&plant, &ctrl) {
        (Some(plant), Some(ctrl)) => latency_and_budget(&mut out, plant, ctrl),
        _ => {
            let _ = writeln!(out, "no latency figures: no plant or no controller session finished to write them");
        }
    }
    supervision(&mut out, outcome, merged);
    Ok(out)
}

fn latency_and_budget(
    out: &mut String,
    plant: &plant_out::PlantStatsFile,
    ctrl: &balbot_controller::output::ControllerStatsFile,
) {
    let s = &plant.stats;
    let period = s.period_ns;
    let rate = 1e9 / period.max(1) as f64;
    let _ = writeln!(
        out,
        "latency at {rate:.0} Hz, wait {}, apply {}, {} (plant: {}; controller: {})",
        s.wait,
        s.apply,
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
        ("plant: deadline overshoot (wake - unanswered deadline)", get(&plant.latency, "deadline_overshoot")),
    ]));
    let per_tick = |ns: u64, ticks: u64| ns as f64 / ticks.max(1) as f64 / 1e3;
    let _ = writeln!(
        out,
        "CPU per tick (user + system): plant loop {:.2} us (process {:.2} us), controller loop {:.2} us (process {:.2} us)",
        per_tick(s.cpu_loop.total_ns(), s.counters.states_published),
        per_tick(s.cpu_process.total_ns(), s.counters.states_published),
        per_tick(ctrl.stats.cpu_loop.total_ns(), ctrl.stats.counters.states_received),
        per_tick(ctrl.stats.cpu_process.total_ns(), ctrl.stats.counters.states_received),
    );
    let _ = writeln!(
        out,
        "\nticks: {} states published, {} answered in time, {} deadline misses{}, {} late answers, \
         {} overruns skipping {} ticks, {} seq gaps (plant), {} seq gaps (controller), {} records dropped",
        s.counters.states_published,
        s.counters.answered_in_time,
        s.counters.deadline_misses,
        s.counters.first_miss_tick.map_or(String::new(), |t| format!(" (first at tick {t})")),
        s.counters.late_answers,
        s.counters.overruns,
        s.counters.skipped_ticks,
        s.counters.seq_gaps,
        ctrl.stats.counters.seq_gaps,
        s.counters.dropped_records + ctrl.stats.counters.dropped_records
    );
    if s.counters.safe_mode_entries > 0 {
        let _ = writeln!(
            out,
            "safe mode: entered {} time(s), left {} time(s), {} ticks in it",
            s.counters.safe_mode_entries, s.counters.safe_mode_exits, s.counters.safe_mode_ticks
        );
    }
    if let Some(first) = s.first_drive_fault_tick {
        let _ = writeln!(
            out,
            "DRIVE FAULT: the drives reported a fault (no torque) for {} ticks from tick {first}",
            s.drive_fault_ticks
        );
    }
    if ctrl.stats.intruder_states > 0 {
        let _ = writeln!(
            out,
            "INTRUSION: {} states from a publisher the controller is not paired with, none answered",
            ctrl.stats.intruder_states
        );
    }
    if s.counters.intruder_torques > 0 {
        let _ = writeln!(
            out,
            "INTRUSION: {} torque samples from a publisher the plant is not paired with, none applied \
             (plant-events.csv names its process)",
            s.counters.intruder_torques
        );
    }

    let _ = writeln!(
        out,
        "\ntiming budget: period {:.1} us, answer deadline {:.1} us after the tick it answers ({})",
        period as f64 / 1e3,
        s.deadline_ns as f64 / 1e3,
        s.apply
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
        let _ =
            writeln!(out, "  loop: lockstep (no deadline): {} states, every one answered", s.counters.states_published);
    } else {
        let on_time = 100.0 * s.counters.answered_in_time as f64 / s.counters.states_published.max(1) as f64;
        let _ = writeln!(
            out,
            "  loop: round trip p99.99 {:.2} us, max {:.2} us; {on_time:.3} % of ticks answered before the deadline -> {}",
            rtt.p9999_ns as f64 / 1e3,
            rtt.max_ns as f64 / 1e3,
            if s.counters.deadline_misses == 0 {
                "MET on every tick".to_string()
            } else {
                format!("MISSED {} ticks", s.counters.deadline_misses)
            }
        );
    }
}

/// Deaths, restarts, safe mode and overruns, in the order they happened.
fn supervision(out: &mut String, outcome: &Outcome, merged: &Merged) {
    let run_start = merged.run_start_ns.unwrap_or(0);
    let mut lines: Vec<(f64, String)> =
        outcome.happenings.iter().map(|h| (h.at_ns.saturating_sub(run_start) as f64 * 1e-9, h.text.clone())).collect();
    let sessions = outcome.plant_sessions > 1;
    let tag = |session: u32| if sessions { format!("plant session {session}, ") } else { String::new() };
    let overruns: Vec<_> = merged.events.iter().filter(|e| e.event == "overrun").collect();
    for e in merged.events.iter().filter(|e| e.event != "overrun") {
        lines.push((e.t_s, format!("{}{}", tag(e.session), e.describe())));
    }
    for e in overruns.iter().take(LISTED_OVERRUNS) {
        lines.push((e.t_s, format!("{}{}", tag(e.session), e.describe())));
    }
    lines.sort_by(|a, b| a.0.total_cmp(&b.0));
    let _ = writeln!(
        out,
        "\nsupervision: {} plant session(s), {} controller session(s), {} restart(s){}",
        outcome.plant_sessions,
        outcome.controller_sessions,
        outcome.restarts,
        if lines.is_empty() { "; nothing happened" } else { "" }
    );
    for (t, line) in &lines {
        let _ = writeln!(out, "  t = {t:8.3} s  {line}");
    }
    if overruns.len() > LISTED_OVERRUNS {
        let skipped: u64 = overruns.iter().filter_map(|e| e.count).sum();
        let _ = writeln!(
            out,
            "  ... {} overruns in all, {skipped} ticks skipped (plant-events.csv lists each)",
            overruns.len()
        );
    }
    for s in &merged.without_stats {
        let _ = writeln!(out, "  {s}");
    }
    if let Some(why) = &outcome.failure {
        let _ = writeln!(out, "  the run FAILED: {why}");
    }
}
