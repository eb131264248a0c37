//! The CAN bus budget: `balbot run hold-position-real --hil odrive` at each
//! loop rate and bitrate, the adapter driving two simulated ODrives over
//! slcan with the bus's own timing. Per cell: the frames a tick puts on
//! the bus and the load they make (from the simulator's bus), the share of
//! ticks answered on time and the round trip (from the adapter's stats) —
//! what a real bus leaves of a period, measured side by side in one run.

use anyhow::{Context, Result};
use balbot_files::files::{self as pout, PlantStatsFile};
use balbot_harness::exit::run_completed;
use balbot_harness::hil::SUMMARY_FILE;
use balbot_odrive_sim::summary::BusSummary;
use balbot_runtime::latency::Percentiles;
use serde::{Deserialize, Serialize};
use std::fmt::Write as _;
use std::path::Path;
use std::process::{Command, Stdio};

/// The scenario of every cell: the robot holding its place.
pub const SCENARIO: &str = "hold-position-real";
/// Loop rates [Hz] ...
pub const RATES_HZ: [f64; 4] = [250.0, 500.0, 1000.0, 2000.0];
/// ... at each bitrate [bit/s].
pub const BITRATES_BPS: [u32; 2] = [1_000_000, 500_000];

/// One rate at one bitrate.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct BusCell {
    pub rate_hz: f64,
    pub bitrate_bps: u32,
    pub bus: BusSummary,
    pub ticks: u64,
    pub on_time: f64,
    pub safe_mode_entries: u64,
    pub round_trip: Percentiles,
    /// How `balbot run` ended (a saturated bus may fault the drives).
    pub exit: String,
}

/// `bus-budget.toml`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct BusBudget {
    pub duration_s: f64,
    pub cells: Vec<BusCell>,
}

/// Run every cell for `duration_s` into `dir`.
pub fn measure(dir: &Path, instance: &str, duration_s: f64) -> Result<BusBudget> {
    let mut cells = Vec::new();
    for bitrate_bps in BITRATES_BPS {
        for rate_hz in RATES_HZ {
            let tag = format!("{rate_hz:.0}hz-{}kbps", bitrate_bps / 1000);
            let out = dir.join(&tag);
            let cell = run_cell(&out, &format!("{instance}-{tag}"), rate_hz, bitrate_bps, duration_s)
                .with_context(|| format!("bus budget {tag}"))?;
            cells.push(cell);
        }
    }
    let budget = BusBudget { duration_s, cells };
    std::fs::write(dir.join("bus-budget.toml"), toml::to_string(&budget)?)?;
    Ok(budget)
}

fn run_cell(out: &Path, instance: &str, rate_hz: f64, bitrate_bps: u32, duration_s: f64) -> Result<BusCell> {
    std::fs::create_dir_all(out)?;
    let o = Command::new(crate::suite::sibling("balbot")?)
        .args(["run", SCENARIO, "--hil", "odrive", "--instance", instance, "--respawn", "0"])
        .arg("--rate")
        .arg(rate_hz.to_string())
        .arg("--bitrate")
        .arg(bitrate_bps.to_string())
        .arg("--duration")
        .arg(duration_s.to_string())
        .arg("--out")
        .arg(out)
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .output()
        .context("running balbot run --hil odrive")?;
    if !run_completed(&o.status) {
        anyhow::bail!("balbot run failed ({}): {}", o.status, String::from_utf8_lossy(&o.stderr).trim());
    }
    let bus = BusSummary::read(&out.join("hil").join(SUMMARY_FILE))?;
    let stats = PlantStatsFile::read(&out.join(pout::STATS_TOML)).context("the adapter's stats")?;
    let c = &stats.stats.counters;
    Ok(BusCell {
        rate_hz,
        bitrate_bps,
        bus,
        ticks: c.states_published,
        on_time: c.answered_in_time as f64 / c.states_published.max(1) as f64,
        safe_mode_entries: c.safe_mode_entries,
        round_trip: stats.latency.get("round_trip").copied().unwrap_or_default(),
        exit: balbot_harness::child::describe(&o.status),
    })
}

/// What the simulated robot did, in a few words.
fn robot(r: &balbot_odrive_sim::summary::RobotSummary) -> String {
    if r.physics_steps == 0 {
        return "never armed".to_string();
    }
    format!("max |α| {:.3} rad, {:.1} cm from start", r.max_abs_alpha_rad, r.max_offset_m * 100.0)
}

/// The report's section (also what `balbot bench-bus` prints).
pub fn render(b: &BusBudget) -> String {
    let mut s = String::from("\n## The CAN bus budget (ODrive over slcan, hardware in the loop)\n\n");
    let _ = writeln!(
        s,
        "`balbot run {SCENARIO} --hil odrive --rate R --bitrate B`, {} s per cell: the adapter drives two \
         simulated ODrives over slcan; each frame takes its bits' time on the simulated bus \
         (stuffing and CRC exact), frames queue while it is busy. Frames per tick and load are the bus's \
         (the host's first frame to the end); on time and round trip are the adapter's.\n",
        b.duration_s
    );
    s.push_str(
        "| rate | bitrate | frames per tick (host + drives) | bus load | host frame on the bus, mean / max | \
         drive frame, mean / max | longest wait | on time | loop round trip p50 / p99 | dropped | robot | run |\n\
         |---|---|---|---|---|---|---|---|---|---|---|---|\n",
    );
    let us = |ns: u64| ns as f64 / 1e3;
    for c in &b.cells {
        let per_tick = |frames: u64| frames as f64 / c.ticks.max(1) as f64;
        let _ = writeln!(
            s,
            "| {:.0} Hz | {} kbit/s | {:.2} + {:.2} | {:.1} % | {:.0} / {:.0} us | {:.0} / {:.0} us | {:.0} us | {:.2} % | \
             {:.1} / {:.1} us | {} | {} | {} |",
            c.rate_hz,
            c.bitrate_bps / 1000,
            per_tick(c.bus.frames_from_host),
            per_tick(c.bus.frames_to_host),
            c.bus.load() * 100.0,
            us(c.bus.host_delivery_mean_ns),
            us(c.bus.host_delivery_max_ns),
            us(c.bus.drive_delivery_mean_ns),
            us(c.bus.drive_delivery_max_ns),
            us(c.bus.max_wait_ns),
            c.on_time * 100.0,
            us(c.round_trip.p50_ns),
            us(c.round_trip.p99_ns),
            c.bus.dropped,
            robot(&c.bus.robot),
            c.exit
        );
    }
    let _ = writeln!(
        s,
        "\nA frame on the bus is queued → its last bit delivered. Past a full bus the lowest identifiers win every \
         arbitration (heartbeats, then node 0's messages) and the highest wait without end; the longest wait \
         shown is of a frame that got on the bus at last, a lower bound. The loop's own round trip (iceoryx2) \
         does not see it."
    );
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_table_shows_frames_per_tick_and_load() {
        let bus = BusSummary {
            frames_from_host: 4000,
            frames_to_host: 2200,
            busy_ns: 780_000_000,
            window_ns: 1_000_000_000,
            ..Default::default()
        };
        let cell = BusCell {
            rate_hz: 1000.0,
            bitrate_bps: 1_000_000,
            bus,
            ticks: 1000,
            on_time: 0.99,
            safe_mode_entries: 0,
            round_trip: Percentiles::default(),
            exit: "exit status 0".into(),
        };
        let text = render(&BusBudget { duration_s: 1.0, cells: vec![cell] });
        assert!(text.contains("| 1000 Hz | 1000 kbit/s | 4.00 + 2.20 | 78.0 % |"), "{text}");
    }
}
