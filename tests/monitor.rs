//! Watching a running robot: the stats services publish counters and
//! percentiles that agree with the robot; `balbot monitor --once` prints a
//! snapshot of a running robot and refuses a robot that is not running.

mod common;

use balbot_wire::services::{self, ServiceNames};
use balbot_wire::{stats_role, LatencyStats, StatsSample};
use std::process::Command;
use std::time::{Duration, Instant};

fn ordered(l: &LatencyStats) -> bool {
    let [a, b, c, d] = l.since_start_ns;
    let [e, f, g, h] = l.last_second_ns;
    a <= b && b <= c && c <= d && e <= f && f <= g && g <= h && h <= d && a > 0 && e > 0
}

#[test]
fn the_stats_services_and_the_monitor_describe_the_running_robot() {
    let inst = common::unique_instance("mon");
    let dir = tempfile::tempdir().unwrap();
    let run = common::spawn(
        "balbot",
        &["run", "paper-fig3", "--duration", "6", "--instance", &inst, "--out", dir.path().to_str().unwrap()],
    );
    let mut tick = common::Tick::attach(&inst);
    assert!(common::wait_until(Duration::from_secs(20), || tick.poll().is_some_and(|s| s.seq > 1500)));

    // The stats services, read directly.
    let names = ServiceNames::new(&inst).unwrap();
    let node = services::create_node("stats-test", &names).unwrap();
    let plant = services::stats_service(&node, &names.stats_plant).unwrap();
    let controller = services::stats_service(&node, &names.stats_controller).unwrap();
    let (ps, cs) = (plant.subscriber_builder().create().unwrap(), controller.subscriber_builder().create().unwrap());
    let (mut p, mut c): (Vec<StatsSample>, Vec<StatsSample>) = (Vec::new(), Vec::new());
    let start = Instant::now();
    while start.elapsed() < Duration::from_millis(1500) {
        while let Some(s) = ps.receive().unwrap() {
            p.push(*s);
        }
        while let Some(s) = cs.receive().unwrap() {
            c.push(*s);
        }
        std::thread::sleep(Duration::from_millis(5));
    }
    let newest = tick.poll().unwrap();
    println!("{} plant and {} controller stats samples in 1.5 s", p.len(), c.len());
    assert!(p.len() >= 5 && c.len() >= 5, "10 Hz: {} / {}", p.len(), c.len());
    let (lp, lc) = (p[p.len() - 1], c[c.len() - 1]);
    assert_eq!((lp.role, lc.role), (stats_role::PLANT, stats_role::CONTROLLER));
    assert!(p.windows(2).all(|w| w[1].seq > w[0].seq && w[1].ticks >= w[0].ticks), "counters only grow");
    assert!(
        lp.ticks <= newest.seq + 1 && lp.ticks + 2000 > newest.seq,
        "plant ticks {} vs state {}",
        lp.ticks,
        newest.seq
    );
    assert!(lp.answered + lp.misses <= lp.ticks && lc.answered <= lc.ticks);
    assert!(ordered(&lp.round_trip) && ordered(&lp.jitter) && ordered(&lc.compute), "{lp:?} {lc:?}");
    assert_eq!(lc.round_trip, LatencyStats::default(), "a controller measures no round trip");

    // The monitor's snapshot.
    let o =
        Command::new(env!("CARGO_BIN_EXE_balbot")).args(["monitor", "--instance", &inst, "--once"]).output().unwrap();
    let text = String::from_utf8_lossy(&o.stdout).to_string();
    println!("{text}");
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    for want in ["alpha ", "alpha_d", "tau ", "flags ", "misses", "round trip", "compute ", "goal "] {
        assert!(text.contains(want), "the snapshot shows {want:?}:\n{text}");
    }
    let seq: u64 = text.split("— state ").nth(1).and_then(|r| r.split(',').next()).unwrap().parse().unwrap();
    assert!(seq > newest.seq, "the snapshot is live: state {seq} after {}", newest.seq);
    let o = common::finish(run, Duration::from_secs(60));
    assert!(o.status.success());
}

#[test]
fn a_robot_that_is_not_running_is_refused_at_once() {
    let start = Instant::now();
    let o = Command::new(env!("CARGO_BIN_EXE_balbot"))
        .args(["monitor", "--instance", &common::unique_instance("none"), "--once"])
        .output()
        .unwrap();
    let took = start.elapsed();
    let err = String::from_utf8_lossy(&o.stderr);
    println!("{err} ({took:?})");
    assert_eq!(o.status.code(), Some(2));
    assert!(err.contains("is not running"), "{err}");
    assert!(took < Duration::from_secs(2), "{took:?}");
}
