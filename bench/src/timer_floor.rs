//! The OS timer floor: how late an absolute-deadline sleep wakes at the
//! loop's rate and priority (what cyclictest measures), and cyclictest
//! itself where rt-tests is installed.

use crate::peer::{sleep_to_tick, Measured, PeerArgs, PeerResult};
use anyhow::Result;
use balbot_runtime::cpu::CpuTime;
use balbot_runtime::latency::Latency;
use balbot_wire::clock::monotonic_ns;
use serde::{Deserialize, Serialize};
use std::process::Command;

/// Wake-up lateness of `ticks` absolute sleeps; a wake-up later than the
/// plant's deadline counts as an overrun — at half a period (same-tick) and
/// at the next tick less the margin (next-tick).
pub fn run(args: &PeerArgs) -> Result<()> {
    let rt = args.realtime();
    let (period, ticks) = (args.period_ns(), args.ticks());
    let mut late = Latency::new();
    let (mut overruns, mut overruns_next_tick) = (0, 0);
    let cpu = CpuTime::process();
    let start = monotonic_ns() + period;
    for k in 0..=ticks {
        let lateness = sleep_to_tick(start + k * period, args.wait, period);
        late.record_ns(lateness);
        overruns += u64::from(lateness >= args.deadline_ns());
        overruns_next_tick += u64::from(lateness >= args.next_tick_deadline_ns());
    }
    let cpu = CpuTime::process().since(&cpu);
    let m = Measured {
        ticks: ticks + 1,
        misses: overruns,
        misses_next_tick: overruns_next_tick,
        latency: &late,
        cpu,
        note: None,
    };
    PeerResult::write(&args.out, &args.name, m, &rt)?;
    Ok(())
}

/// cyclictest's summary for one thread.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Cyclictest {
    pub min_us: u64,
    pub avg_us: u64,
    pub max_us: u64,
    /// Samples beyond the histogram's range (`-h`).
    pub overflows: u64,
}

/// Run cyclictest at `interval_us` and `priority` (0 = SCHED_OTHER) on `cpu`
/// for `loops` wake-ups; None if it is not installed or fails.
pub fn cyclictest(interval_us: u64, priority: u8, cpu: usize, loops: u64) -> Option<Cyclictest> {
    let out = Command::new("cyclictest")
        .args(["-q", "-m", "-t1", "-h", "1000"])
        .arg(format!("-i{interval_us}"))
        .arg(format!("-p{priority}"))
        .arg(format!("-a{cpu}"))
        .arg(format!("-l{loops}"))
        .output()
        .ok()?;
    let text = String::from_utf8_lossy(&out.stdout);
    let field = |line: &str, key: &str| -> Option<u64> {
        let rest = line.split(key).nth(1)?;
        rest.split_whitespace().next()?.trim_start_matches('0').parse().ok().or(Some(0))
    };
    let mut result = Cyclictest { min_us: 0, avg_us: 0, max_us: 0, overflows: 0 };
    let mut seen = false;
    for line in text.lines() {
        if line.starts_with("# Min Latencies:") {
            result.min_us = field(line, ":")?;
            seen = true;
        } else if line.starts_with("# Avg Latencies:") {
            result.avg_us = field(line, ":")?;
        } else if line.starts_with("# Max Latencies:") {
            result.max_us = field(line, ":")?;
        } else if line.starts_with("# Histogram Overflows:") {
            result.overflows = field(line, ":")?;
        }
    }
    seen.then_some(result)
}
