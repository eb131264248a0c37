//! `balbot bench --quick` produces a complete report: every cell with every
//! floor, every histogram readable, counts that add up. No latency figure is
//! asserted (those belong to the report, not to a test on a noisy machine).
//! Reads the report CI made (BALBOT_BENCH_DIR) or makes its own.

use balbot_bench::mechanism::WakeMechanism;
use balbot_bench::peer::PeerResult;
use balbot_bench::suite::{cells, mechanism_dir, MECHANISM_RATES_HZ};
use balbot_files::files::PlantStatsFile;
use balbot_runtime::latency::Hgrm;
use std::path::PathBuf;

#[test]
fn quick_bench_report_is_complete() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = match std::env::var_os("BALBOT_BENCH_DIR") {
        Some(d) => PathBuf::from(d),
        None => {
            let out = tmp.path().join("bench");
            let o = std::process::Command::new(env!("CARGO_BIN_EXE_balbot"))
                .args(["bench", "--quick", "--out"])
                .arg(&out)
                .output()
                .unwrap();
            assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
            out
        }
    };
    let report = std::fs::read_to_string(dir.join("report.md")).unwrap();
    for section in [
        "## Machine",
        "## Compute floor",
        "## Cells",
        "## Apply modes side by side",
        "## Waiting mechanisms",
        "## CPU per tick",
        "## Ratios",
        "## Timing budget",
        "## The clock under a frozen controller",
        "## Targets",
    ] {
        assert!(report.contains(section), "report lacks {section}");
    }
    for name in ["compute-controller-step.hgrm", "compute-plant-step.hgrm"] {
        assert!(Hgrm::read(&dir.join(name)).unwrap().total_count > 1000, "{name}");
    }
    let all = cells();
    assert_eq!(all.len(), 12, "3 rates x 2 wake modes x 2 scheduling");
    for cell in all {
        let tag = cell.tag();
        assert!(report.contains(&format!("### {tag}")), "report lacks cell {tag}");
        let c = dir.join("cells").join(&tag);
        for (run, apply) in [("balbot", "same-tick"), ("balbot-next-tick", "next-tick")] {
            let plant = PlantStatsFile::read(&c.join(run).join("plant-stats.toml")).unwrap();
            assert_eq!(plant.stats.apply, apply, "{tag} {run}");
            let ticks = plant.stats.counters.states_published;
            assert!(ticks > 100, "{tag} {run}: {ticks} ticks");
            let rtt = Hgrm::read(&c.join(run).join("plant-round-trip.hgrm")).unwrap();
            assert_eq!(
                rtt.total_count + plant.stats.counters.deadline_misses,
                ticks,
                "{tag} {run}: every tick answered or missed"
            );
            assert!(plant.stats.cpu_process.total_ns() > 0, "{tag} {run}: CPU accounted");
        }
        for floor in ["transport-floor", "uds-loop", "timer-floor"] {
            let r = PeerResult::read(&c, floor).unwrap_or_else(|e| panic!("{tag} {floor}: {e}"));
            let h = Hgrm::read(&c.join(format!("{floor}.hgrm"))).unwrap();
            assert_eq!(h.total_count, r.latency.count, "{tag} {floor}");
            assert!(r.ticks > 100, "{tag} {floor}: {} ticks", r.ticks);
            if floor != "timer-floor" {
                assert_eq!(r.latency.count + r.misses, r.ticks, "{tag} {floor}: answered or missed");
            } else {
                assert_eq!(r.latency.count, r.ticks, "{tag} timer: every wake-up recorded");
            }
        }
        let timer = PeerResult::read(&c, "timer-floor").unwrap();
        assert!(timer.misses_next_tick <= timer.misses, "{tag}: the later deadline is overrun less often");
        let png = std::fs::read(c.join("percentiles.png")).unwrap();
        assert!(png.starts_with(b"\x89PNG"), "{tag} plot");
        assert!(report.contains(&format!("cells/{tag}/percentiles.png")));
    }
    for rate in MECHANISM_RATES_HZ {
        for m in WakeMechanism::ALL {
            let d = mechanism_dir(&dir, m, rate);
            let (ping, deadline) = (PeerResult::read(&d, "ping").unwrap(), PeerResult::read(&d, "deadline").unwrap());
            assert_eq!(ping.latency.count + ping.misses, ping.ticks, "{} {rate}: answered or missed", m.name());
            assert!(deadline.ticks > 10 && deadline.latency.count == deadline.ticks, "{} {rate}", m.name());
            assert!(
                report.contains(&format!("| {rate:.0} Hz | {} |", m.name())),
                "report lacks {} at {rate}",
                m.name()
            );
        }
    }
    let fault: balbot_bench::faults::FaultTiming =
        toml::from_str(&std::fs::read_to_string(dir.join("clock-under-fault/clock-under-fault.toml")).unwrap())
            .unwrap();
    assert!(fault.served_jitter.count > 100 && fault.frozen_jitter.count > 100, "{fault:?}");
    assert!(fault.frozen_overshoot.count > 0, "unanswered deadlines while frozen: {fault:?}");
    let flood: balbot_bench::flood::FloodResult =
        toml::from_str(&std::fs::read_to_string(dir.join("notification-flood/flood.toml")).unwrap()).unwrap();
    assert!(flood.notifications > 100_000, "the flood ran: {flood:?}");
    assert!(flood.quiet.ticks > 1000 && flood.busy.ticks > 1000 && flood.flooded.ticks > 1000, "{flood:?}");
    assert!(flood.flooded.flooded_waits_controller > 0, "the controller's guard saw the flood: {flood:?}");
    assert_eq!(flood.quiet.flooded_waits_controller + flood.quiet.flooded_waits_plant, 0, "no flood, no guard");
    assert!(report.contains("## The loop under a notification flood"), "report lacks the flood section");
    let bus: balbot_bench::bus::BusBudget =
        toml::from_str(&std::fs::read_to_string(dir.join("bus-budget/bus-budget.toml")).unwrap()).unwrap();
    let cells = balbot_bench::bus::RATES_HZ.len() * balbot_bench::bus::BITRATES_BPS.len();
    assert_eq!(bus.cells.len(), cells, "every rate at every bitrate: {bus:?}");
    for c in &bus.cells {
        let window_ms = c.bus.window_ns as f64 / 1e6;
        assert!(c.ticks > 100 && window_ms > 500.0, "{c:?}");
        // The drives' cyclic frames run on the simulator's clock: two
        // encoder estimates a millisecond, whatever the host does.
        assert!(c.bus.frames_to_host as f64 >= 1.5 * window_ms, "{c:?}");
        assert!(c.bus.frames_from_host * 10 >= 18 * c.ticks, "two torque commands a tick: {c:?}");
        assert!(c.bus.load() > 0.0 && c.bus.load() <= 1.0 + 1e-9, "{c:?}");
    }
    for rate in balbot_bench::bus::RATES_HZ {
        let at = |bps| bus.cells.iter().find(|c| c.rate_hz == rate && c.bitrate_bps == bps).unwrap().bus.load();
        let (fast, slow) = (at(1_000_000), at(500_000));
        // Half the bitrate, twice the time per frame: about twice the load
        // where 1 Mbit/s has room, a bus all but full where it has not.
        if fast < 0.6 {
            assert!(slow > 1.5 * fast, "{rate} Hz: {slow:.3} at 500 kbit/s vs {fast:.3} at 1 Mbit/s");
        } else {
            assert!(slow > 0.9, "{rate} Hz: {slow:.3} at 500 kbit/s vs {fast:.3} at 1 Mbit/s");
        }
    }
    assert!(report.contains("## The CAN bus budget"), "report lacks the bus budget");
    assert!(report.contains("## The Zenoh bridge"), "report lacks the bridge");
    let bridge = std::fs::read_to_string(dir.join("zenoh-bridge/report.md")).unwrap();
    let latency = bridge.lines().find(|l| l.starts_with("remote command latency over")).expect("the latency line");
    let commands: usize = latency.split_whitespace().nth(4).and_then(|n| n.parse().ok()).unwrap_or(0);
    assert!(commands >= 10, "remote commands measured: {latency}");
    assert!(bridge.contains("| A1 |") && bridge.contains("| B1 |"), "both rounds: {bridge}");
}
