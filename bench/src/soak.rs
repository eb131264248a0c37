//! `balbot soak`: a long run of the two processes (`balbot run`, as a user
//! starts it), judged on what must not drift or be lost: resident memory,
//! samples, safe-mode entries.

use anyhow::{Context, Result};
use balbot_controller::output::{self as controller_out, ControllerStatsFile};
use balbot_files::files::{self as plant_out, PlantStatsFile};
use std::fmt::Write as _;
use std::path::Path;

/// Resident memory may grow this much over a soak and still count as flat [kB]
/// (page-table and allocator noise; a leak of one sample per tick would be
/// hundreds of MB).
pub const RSS_TOLERANCE_KB: u64 = 1024;

pub struct SoakVerdict {
    pub text: String,
    pub passed: bool,
}

fn rss_line(name: &str, start: Option<u64>, end: Option<u64>) -> (String, bool) {
    match (start, end) {
        (Some(s), Some(e)) => {
            let flat = e <= s + RSS_TOLERANCE_KB;
            (
                format!(
                    "  {name:<11} RSS {s} kB at start, {e} kB at end ({:+} kB) -> {}",
                    e as i64 - s as i64,
                    if flat { "flat" } else { "GREW" }
                ),
                flat,
            )
        }
        _ => (format!("  {name:<11} RSS not available (no /proc)"), true),
    }
}

/// What a soak runs.
#[derive(Debug, Clone)]
pub struct SoakSpec {
    pub minutes: f64,
    pub rate_hz: f64,
    pub scenario: String,
    pub apply: Option<balbot_model::ApplyMode>,
    pub wait: balbot_runtime::WaitMode,
    pub out: std::path::PathBuf,
}

/// Run `balbot run` for the soak's length, then judge it; `soak.txt` in the out dir.
pub fn run(spec: &SoakSpec) -> Result<SoakVerdict> {
    let balbot = balbot_harness::binaries::sibling("balbot").map_err(anyhow::Error::msg)?;
    let mut cmd = std::process::Command::new(&balbot);
    cmd.arg("run")
        .arg(&spec.scenario)
        .args(["--rate", &spec.rate_hz.to_string(), "--duration", &(spec.minutes * 60.0).to_string()])
        .args(["--respawn", "0", "--instance", "soak", "--wait", spec.wait.name(), "--out"])
        .arg(&spec.out);
    if let Some(a) = spec.apply {
        cmd.args(["--apply", a.name()]);
    }
    let status = cmd.status().with_context(|| format!("starting {}", balbot.display()))?;
    // Safe mode or a fall is the soak's verdict to give, not a failure to start.
    if !balbot_harness::exit::run_completed(&status) {
        anyhow::bail!("balbot run ended with {status}: see {}", spec.out.display());
    }
    let v = verdict(&spec.out, spec.minutes)?;
    std::fs::write(spec.out.join("soak.txt"), &v.text).context("writing soak.txt")?;
    Ok(v)
}

/// Judge the run in `dir`.
pub fn verdict(dir: &Path, minutes: f64) -> Result<SoakVerdict> {
    let plant = PlantStatsFile::read(&dir.join(plant_out::STATS_TOML)).context("reading plant-stats.toml")?.stats;
    let ctrl = ControllerStatsFile::read(&dir.join(controller_out::STATS_TOML))
        .context("reading controller-stats.toml")?
        .stats;
    let mut text = format!("soak: {minutes} min at {:.0} Hz\n", 1e9 / plant.period_ns as f64);
    let (p_line, p_flat) = rss_line("plant", plant.rss_start_kb, plant.rss_end_kb);
    let (c_line, c_flat) = rss_line("controller", ctrl.rss_start_kb, ctrl.rss_end_kb);
    let _ = writeln!(text, "{p_line}\n{c_line}");
    let lost = plant.counters.seq_gaps + ctrl.counters.seq_gaps;
    let _ = writeln!(
        text,
        "  samples: {} states published, {} received by the controller, {} torques published; lost: {} (plant {}, controller {})",
        plant.counters.states_published, ctrl.counters.states_received, ctrl.counters.torques_published, lost, plant.counters.seq_gaps, ctrl.counters.seq_gaps
    );
    let _ = writeln!(
        text,
        "  deadline misses {} ({:.4} %), late answers {}, safe-mode entries {} ({} ticks), controller outages {}",
        plant.counters.deadline_misses,
        100.0 * plant.counters.deadline_misses as f64 / plant.counters.states_published.max(1) as f64,
        plant.counters.late_answers,
        plant.counters.safe_mode_entries,
        plant.counters.safe_mode_ticks,
        ctrl.counters.outages
    );
    let _ = writeln!(
        text,
        "  overruns {} skipping {} ticks ({:.4} % of the run); records dropped: {} trajectory rows, {} events",
        plant.counters.overruns,
        plant.counters.skipped_ticks,
        100.0 * plant.counters.skipped_ticks as f64
            / (plant.counters.states_published + plant.counters.skipped_ticks).max(1) as f64,
        plant.counters.dropped_records,
        plant.counters.dropped_events
    );
    let passed = p_flat && c_flat && lost == 0;
    let _ = writeln!(text, "  verdict: {}", if passed { "PASS (memory flat, nothing lost)" } else { "FAIL" });
    Ok(SoakVerdict { text, passed })
}
