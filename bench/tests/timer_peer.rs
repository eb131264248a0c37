//! The bench peer as a process: the OS timer floor counts every wake-up and
//! writes a readable histogram; bad options are refused by name.

use balbot_bench::peer::PeerResult;
use balbot_runtime::latency::Hgrm;
use std::process::Command;

#[test]
fn timer_floor_records_every_wake_up() {
    let dir = tempfile::tempdir().unwrap();
    let o = Command::new(env!("CARGO_BIN_EXE_balbot-bench-peer"))
        .args(["timer", "--instance", "t", "--rate", "1000", "--duration", "0.2", "--name", "timer"])
        .arg("--out")
        .arg(dir.path())
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let r = PeerResult::read(dir.path(), "timer").unwrap();
    assert_eq!(r.ticks, 201, "0.2 s at 1 kHz, both ends");
    assert_eq!(r.latency.count, 201);
    assert_eq!(Hgrm::read(&dir.path().join("timer.hgrm")).unwrap().total_count, 201);
}

#[test]
fn unknown_wake_mode_is_named() {
    let o = Command::new(env!("CARGO_BIN_EXE_balbot-bench-peer"))
        .args(["ping", "--instance", "t", "--wait", "often", "--out", "/tmp", "--name", "x"])
        .output()
        .unwrap();
    assert!(!o.status.success());
    assert!(String::from_utf8_lossy(&o.stderr).contains("often"));
}
