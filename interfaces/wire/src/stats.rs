//! The stats a plant and a controller publish for monitors, at 10 Hz, on
//! `balbot/<instance>/stats/plant` and `…/stats/controller`: counters and
//! rolling latency percentiles. Computed off the loop (a writer thread fed
//! through a lock-free ring), so watching a robot costs its loop nothing.
//! Layout in `docs/wire.md`, pinned below.

#[cfg(feature = "ipc")]
use iceoryx2::prelude::ZeroCopySend;

/// iceoryx2 type name of [`StatsSample`].
pub const STATS_TYPE_NAME: &str = "balbot::StatsSample::v1";

/// [`StatsSample::role`] values.
pub mod stats_role {
    /// Published by the plant (or a hardware adapter on balbot's plant loop).
    pub const PLANT: u32 = 1;
    /// Published by the controller.
    pub const CONTROLLER: u32 = 2;
}

/// Percentiles of one latency over the last completed second and since the
/// start: p50, p99, p99.9, max [ns]; all 0 when nothing was measured.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, bytemuck::Pod, bytemuck::Zeroable)]
#[cfg_attr(feature = "ipc", derive(ZeroCopySend), type_name("balbot::LatencyStats::v1"))]
pub struct LatencyStats {
    /// p50, p99, p99.9, max over the last completed second [ns].
    pub last_second_ns: [u64; 4],
    /// p50, p99, p99.9, max since the start [ns].
    pub since_start_ns: [u64; 4],
}

/// One stats sample. 288 bytes, alignment 8.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, bytemuck::Pod, bytemuck::Zeroable)]
#[cfg_attr(feature = "ipc", derive(ZeroCopySend), type_name("balbot::StatsSample::v1"))]
pub struct StatsSample {
    /// Counts up with every sample of this publisher.
    pub seq: u64,
    /// CLOCK_MONOTONIC at publication [ns].
    pub publish_time_ns: u64,
    /// [`stats_role`].
    pub role: u32,
    /// Zero.
    pub reserved: u32,
    /// Since the first tick [ns].
    pub uptime_ns: u64,
    /// Plant: states published; controller: states received.
    pub ticks: u64,
    /// Plant: answered in time; controller: torques published.
    pub answered: u64,
    /// Plant: deadline misses (controller: 0).
    pub misses: u64,
    /// Ticks skipped after overruns.
    pub skipped: u64,
    /// Plant: safe-mode entries; controller: 0.
    pub safe_mode_entries: u64,
    /// Plant: ticks in safe mode; controller: states flagged SAFE_MODE.
    pub safe_mode_ticks: u64,
    /// Plant: commands rejected (non-finite, from the future); controller:
    /// states rejected (non-finite, future, bad period) and motion commands rejected.
    pub rejected_inputs: u64,
    /// Controller: new plant sessions seen (a restarted plant); plant: 0.
    pub restarts: u64,
    /// Plant: state published → answer; controller: 0.
    pub round_trip: LatencyStats,
    /// Controller: the law's compute time; plant: 0.
    pub compute: LatencyStats,
    /// Plant: wake-up lateness of the tick; controller: 0.
    pub jitter: LatencyStats,
}

#[cfg(test)]
mod tests {
    use super::*;
    use core::mem::{offset_of, size_of};

    #[test]
    fn stats_sample_layout_is_pinned() {
        assert_eq!(size_of::<LatencyStats>(), 64);
        assert_eq!(size_of::<StatsSample>(), 288);
        assert_eq!(offset_of!(StatsSample, role), 16);
        assert_eq!(offset_of!(StatsSample, uptime_ns), 24);
        assert_eq!(offset_of!(StatsSample, ticks), 32);
        assert_eq!(offset_of!(StatsSample, restarts), 88);
        assert_eq!(offset_of!(StatsSample, round_trip), 96);
        assert_eq!(offset_of!(StatsSample, compute), 160);
        assert_eq!(offset_of!(StatsSample, jitter), 224);
        // SAFETY: type_name only reads the attribute's constant.
        assert_eq!(unsafe { <StatsSample as ZeroCopySend>::type_name() }, STATS_TYPE_NAME);
    }
}
