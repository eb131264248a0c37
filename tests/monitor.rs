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

/// A WebSocket client speaking Foxglove's protocol subscribes to `/state`
/// on `balbot monitor --foxglove` and gets the robot's own values.
#[test]
fn foxglove_clients_receive_the_robots_states() {
    use tungstenite::client::IntoClientRequest;
    use tungstenite::Message;
    let inst = common::unique_instance("fox");
    let dir = tempfile::tempdir().unwrap();
    let run = common::spawn(
        "balbot",
        &["run", "paper-fig3", "--duration", "6", "--instance", &inst, "--out", dir.path().to_str().unwrap()],
    );
    let mut tick = common::Tick::attach(&inst);
    assert!(common::wait_until(Duration::from_secs(20), || tick.poll().is_some()));
    let port = std::net::TcpListener::bind("127.0.0.1:0").unwrap().local_addr().unwrap().port();
    let addr = format!("127.0.0.1:{port}");
    let mut server = common::spawn("balbot", &["monitor", "--instance", &inst, "--foxglove", &addr]);
    let mut request = format!("ws://{addr}").into_client_request().unwrap();
    request.headers_mut().insert("Sec-WebSocket-Protocol", "foxglove.sdk.v1".parse().unwrap());
    let mut socket = None;
    common::wait_until(Duration::from_secs(20), || {
        socket = tungstenite::connect(request.clone()).ok().map(|(s, _)| s);
        socket.is_some()
    });
    let mut socket = socket.expect("the Foxglove server accepts a client");
    let mut state_channel = None;
    let mut states: Vec<(u64, f64)> = Vec::new();
    let start = Instant::now();
    while states.len() < 200 && start.elapsed() < Duration::from_secs(20) {
        match socket.read().unwrap() {
            Message::Text(t) => {
                let v: serde_json::Value = serde_json::from_str(&t).unwrap();
                if v["op"] == "advertise" {
                    for c in v["channels"].as_array().unwrap() {
                        if c["topic"] == "/state" && state_channel.is_none() {
                            state_channel = c["id"].as_u64();
                            let sub = serde_json::json!({ "op": "subscribe", "subscriptions": [{ "id": 7, "channelId": state_channel }] });
                            socket.send(Message::Text(sub.to_string().into())).unwrap();
                        }
                    }
                }
            }
            Message::Binary(b) => {
                assert_eq!(
                    (b[0], u32::from_le_bytes(b[1..5].try_into().unwrap())),
                    (1, 7),
                    "message data on our subscription"
                );
                let v: serde_json::Value = serde_json::from_slice(&b[13..]).unwrap();
                states.push((v["seq"].as_u64().unwrap(), v["q"][5].as_f64().unwrap()));
            }
            _ => {}
        }
    }
    common::kill9(&mut server);
    assert!(states.len() >= 200, "{} states over Foxglove", states.len());
    let o = common::finish(run, Duration::from_secs(60));
    assert!(o.status.success());
    let rows = balbot_files::trajectory::read_csv(&dir.path().join("trajectory.csv")).unwrap();
    let alpha: std::collections::HashMap<u64, f64> =
        rows.iter().map(|r| ((r.t * 1e3).round() as u64, r.alpha)).collect();
    let matched = states.iter().filter(|(seq, a)| alpha.get(seq) == Some(a)).count();
    println!("{} states over Foxglove, {matched} equal to trajectory.csv", states.len());
    assert_eq!(matched, states.len(), "every state a Foxglove client got is the robot's");
}
