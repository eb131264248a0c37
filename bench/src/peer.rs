//! What every bench peer process shares: its options, its real-time set-up,
//! and the file it leaves (`<name>.hgrm` plus `<name>.toml` with counts).

use crate::mechanism::WakeMechanism;
use balbot_runtime::latency::{Latency, Percentiles};
use balbot_runtime::realtime::{RtArgs, RtStatus};
use balbot_runtime::WaitMode;
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

#[derive(Debug, Clone, clap::Args)]
pub struct PeerArgs {
    /// Robot instance (iceoryx2) or socket name (UDS) to meet the other peer on.
    #[arg(long)]
    pub instance: String,
    #[arg(long, default_value_t = 1000.0)]
    pub rate: f64,
    #[arg(long, default_value_t = 1.0)]
    pub duration: f64,
    #[arg(long, default_value = "event")]
    pub wait: WaitMode,
    #[command(flatten)]
    pub rt: RtArgs,
    /// Where to write `<name>.hgrm` and `<name>.toml`.
    #[arg(long)]
    pub out: PathBuf,
    /// File stem of the outputs.
    #[arg(long)]
    pub name: String,
    /// Event mode: how to wait for the peer with a deadline.
    #[arg(long, value_enum, default_value_t = WakeMechanism::Balbot)]
    pub mechanism: WakeMechanism,
}

impl PeerArgs {
    pub fn period_ns(&self) -> u64 {
        (1e9 / self.rate).round() as u64
    }

    pub fn ticks(&self) -> u64 {
        (self.duration * self.rate).round() as u64
    }

    /// The deadline the plant uses in same-tick mode: half a period after the tick.
    pub fn deadline_ns(&self) -> u64 {
        self.period_ns() / 2
    }

    /// The deadline the plant uses in next-tick mode: the next tick, less
    /// the default apply margin.
    pub fn next_tick_deadline_ns(&self) -> u64 {
        let p = self.period_ns();
        p - balbot_plant::process::DEFAULT_APPLY_MARGIN_NS.min(p / 20)
    }

    pub fn realtime(&self) -> RtStatus {
        self.rt.apply("balbot-bench-peer", self.wait == WaitMode::Spin)
    }
}

/// `<name>.toml`: what one peer measured.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PeerResult {
    pub name: String,
    /// Ticks attempted (or samples served).
    pub ticks: u64,
    /// Ticks whose answer (or wake-up) came after the deadline.
    pub misses: u64,
    /// Timer floor: wake-ups later than the next-tick deadline (the next
    /// tick less the apply margin).
    #[serde(default)]
    pub misses_next_tick: u64,
    pub latency: Percentiles,
    pub realtime: String,
    /// CPU the process used over the measurement (user + system) [ns].
    #[serde(default)]
    pub cpu_ns: u64,
    /// Why the measurement ended early, if it did (a peer that vanished).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub note: Option<String>,
}

/// What a peer hands to [`PeerResult::write`].
pub struct Measured<'a> {
    pub ticks: u64,
    pub misses: u64,
    pub misses_next_tick: u64,
    pub latency: &'a Latency,
    pub cpu: balbot_runtime::cpu::CpuTime,
    pub note: Option<String>,
}

impl PeerResult {
    pub fn write(dir: &Path, name: &str, m: Measured<'_>, rt: &RtStatus) -> std::io::Result<()> {
        std::fs::create_dir_all(dir)?;
        m.latency.write_hgrm(&dir.join(format!("{name}.hgrm")))?;
        let r = PeerResult {
            name: name.to_string(),
            ticks: m.ticks,
            misses: m.misses,
            misses_next_tick: m.misses_next_tick,
            latency: m.latency.percentiles(),
            realtime: rt.describe(),
            cpu_ns: m.cpu.total_ns(),
            note: m.note,
        };
        std::fs::write(dir.join(format!("{name}.toml")), toml::to_string(&r).map_err(std::io::Error::other)?)
    }

    /// CPU per tick (or served sample) [µs].
    pub fn cpu_per_tick_us(&self) -> f64 {
        self.cpu_ns as f64 / self.ticks.max(1) as f64 / 1e3
    }

    pub fn read(dir: &Path, name: &str) -> std::io::Result<Self> {
        let text = std::fs::read_to_string(dir.join(format!("{name}.toml")))?;
        toml::from_str(&text).map_err(std::io::Error::other)
    }
}

/// Sleep to an absolute tick (spin mode: sleep to a margin before it, then spin),
/// as the plant does. Returns the wake-up lateness [ns].
pub fn sleep_to_tick(scheduled_ns: u64, wait: WaitMode, period_ns: u64) -> u64 {
    use balbot_wire::clock::{monotonic_ns, sleep_until_ns};
    match wait {
        WaitMode::Event => sleep_until_ns(scheduled_ns),
        WaitMode::Spin => {
            let margin = balbot_plant::process::DEFAULT_SPIN_MARGIN_NS.min(period_ns / 4);
            sleep_until_ns(scheduled_ns.saturating_sub(margin));
            while monotonic_ns() < scheduled_ns {
                core::hint::spin_loop();
            }
        }
    }
    monotonic_ns().saturating_sub(scheduled_ns)
}
