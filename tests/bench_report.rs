//! `balbot bench --quick` produces a complete report: every cell with every
//! floor, every histogram readable, counts that add up. No latency figure is
//! asserted (those belong to the report, not to a test on a noisy machine).
//! Reads the report CI made (BALBOT_BENCH_DIR) or makes its own.

use balbot_bench::peer::PeerResult;
use balbot_bench::suite::cells;
use balbot_interfaces::latency::Hgrm;
use balbot_plant::output::PlantStatsFile;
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
    for section in ["## Machine", "## Compute floor", "## Cells", "## Ratios", "## Timing budget", "## Targets"] {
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
        let plant = PlantStatsFile::read(&c.join("balbot/plant-stats.toml")).unwrap();
        let ticks = plant.stats.states_published;
        assert!(ticks > 100, "{tag}: {ticks} ticks");
        let rtt = Hgrm::read(&c.join("balbot/plant-round-trip.hgrm")).unwrap();
        assert_eq!(rtt.total_count + plant.stats.deadline_misses, ticks, "{tag}: every tick answered or missed");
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
        let png = std::fs::read(c.join("percentiles.png")).unwrap();
        assert!(png.starts_with(b"\x89PNG"), "{tag} plot");
        assert!(report.contains(&format!("cells/{tag}/percentiles.png")));
    }
}
