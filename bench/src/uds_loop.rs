//! The peer loop: the same two-process controller/plant loop over a Unix
//! domain datagram socket, std only — what a user who does not use iceoryx2
//! would write. Same scenario, rate, deadline, wake modes (`event`: blocking
//! receive with a timeout; `spin`: non-blocking receive in a busy loop) and
//! histograms; every sample is copied through the kernel twice per tick.

use crate::peer::{sleep_to_tick, Measured, PeerArgs, PeerResult};
use anyhow::{anyhow, Context, Result};
use balbot_core::control::Controller;
use balbot_model::{RobotState, Scenario};
use balbot_runtime::cpu::CpuTime;
use balbot_runtime::latency::Latency;
use balbot_runtime::WaitMode;
use balbot_simulator::Simulator;
use balbot_wire::clock::monotonic_ns;
use balbot_wire::{state_flags, StateSample, TorqueCommand};
use std::os::unix::net::UnixDatagram;
use std::path::PathBuf;
use std::time::Duration;

/// The scenario both sides run.
pub const SCENARIO: &str = "balance-body";
/// How long a side waits for its peer before it writes what it has and ends.
const PEER_PATIENCE: Duration = Duration::from_secs(10);

fn socket_path(instance: &str, side: &str) -> PathBuf {
    std::env::temp_dir().join(format!("balbot-uds-{instance}-{side}.sock"))
}

fn bind(instance: &str, side: &str) -> Result<UnixDatagram> {
    let path = socket_path(instance, side);
    let _ = std::fs::remove_file(&path);
    UnixDatagram::bind(&path).with_context(|| format!("binding {}", path.display()))
}

/// One datagram as a sample: the wire types are plain bytes (`bytemuck::Pod`).
fn recv<T: bytemuck::Pod>(sock: &UnixDatagram, buf: &mut [u8]) -> Option<T> {
    let n = sock.recv(buf).ok()?;
    (n == std::mem::size_of::<T>()).then(|| bytemuck::pod_read_unaligned(&buf[..n]))
}

/// Read and drop whatever is queued, without blocking.
fn drain(sock: &UnixDatagram, buf: &mut [u8], wait: WaitMode) -> Result<()> {
    if wait == WaitMode::Event {
        sock.set_nonblocking(true)?;
    }
    while sock.recv(buf).is_ok() {}
    if wait == WaitMode::Event {
        sock.set_nonblocking(false)?;
    }
    Ok(())
}

/// The plant side: the real simulator on a fixed clock.
pub fn plant(args: &PeerArgs) -> Result<()> {
    let scenario = Scenario::load(SCENARIO)?.with_period(1.0 / args.rate)?;
    let mut sim = Simulator::for_scenario(&scenario);
    let sock = bind(&args.instance, "plant")?;
    let peer = socket_path(&args.instance, "controller");
    let rt = args.realtime();
    let wait_start = monotonic_ns();
    while sock.connect(&peer).is_err() {
        if monotonic_ns() - wait_start > 10_000_000_000 {
            return Err(anyhow!("no UDS controller at {}", peer.display()));
        }
        std::thread::sleep(Duration::from_millis(1));
    }
    sock.set_nonblocking(args.wait == WaitMode::Spin)?;
    let (period, ticks) = (args.period_ns(), args.ticks());
    let mut rtt = Latency::new();
    let mut misses = 0;
    let mut held = nalgebra::Vector2::zeros();
    let mut buf = [0u8; 256];
    let cpu = CpuTime::process();
    let start = monotonic_ns() + period;
    for seq in 0..=ticks {
        let scheduled = start + seq * period;
        sleep_to_tick(scheduled, args.wait, period);
        let deadline = scheduled + args.deadline_ns();
        // Late replies of earlier ticks still queue in our socket: drain them,
        // or the controller blocks sending and the two deadlock.
        drain(&sock, &mut buf, args.wait)?;
        let s = sim.state();
        let sent = monotonic_ns();
        let sample = StateSample {
            seq,
            plant_time_ns: seq * period,
            publish_time_ns: sent,
            q: s.q.into(),
            eta: s.eta.into(),
            alpha_dot: s.alpha_dot,
            period_ns: period,
            flags: if seq == ticks { state_flags::FINAL } else { 0 },
            ..Default::default()
        };
        if !send_state(&sock, &sample, seq == ticks) {
            // The controller's queue is full (it fell behind): this tick is lost.
            misses += 1;
            sim.step(&held);
            continue;
        }
        loop {
            let now = monotonic_ns();
            if now >= deadline {
                misses += 1;
                break;
            }
            if args.wait == WaitMode::Event {
                sock.set_read_timeout(Some(Duration::from_nanos((deadline - now).max(1_000))))?;
            }
            match recv::<TorqueCommand>(&sock, &mut buf) {
                Some(t) if t.seq == seq => {
                    rtt.record_ns(monotonic_ns() - sent);
                    held = nalgebra::Vector2::from(t.tau_nm);
                    break;
                }
                Some(_) => {}
                None if args.wait == WaitMode::Spin => core::hint::spin_loop(),
                None => {}
            }
        }
        sim.step(&held);
    }
    let _ = std::fs::remove_file(socket_path(&args.instance, "plant"));
    let cpu = CpuTime::process().since(&cpu);
    let m = Measured { ticks: ticks + 1, misses, misses_next_tick: 0, latency: &rtt, cpu, note: None };
    PeerResult::write(&args.out, &args.name, m, &rt)?;
    Ok(())
}

/// Send one state; the final one must arrive (the controller ends on it),
/// so it is retried for a while. False when the state could not be sent.
fn send_state(sock: &UnixDatagram, sample: &StateSample, last: bool) -> bool {
    if sock.send(bytemuck::bytes_of(sample)).is_ok() {
        return true;
    }
    if !last {
        return false;
    }
    let give_up = std::time::Instant::now() + PEER_PATIENCE;
    while std::time::Instant::now() < give_up {
        std::thread::sleep(Duration::from_millis(1));
        if sock.send(bytemuck::bytes_of(sample)).is_ok() {
            return true;
        }
    }
    false
}

/// The controller side: the real law, one answer per state.
pub fn controller(args: &PeerArgs) -> Result<()> {
    let scenario = Scenario::load(SCENARIO)?;
    let mut controller =
        Controller::for_scenario(&scenario).context("the controller's design")?.context("scenario has a controller")?;
    let sock = bind(&args.instance, "controller")?;
    let rt = args.realtime();
    sock.set_nonblocking(args.wait == WaitMode::Spin)?;
    if args.wait == WaitMode::Event {
        sock.set_read_timeout(Some(Duration::from_secs(1)))?;
    }
    let mut buf = [0u8; 256];
    let mut compute = Latency::new();
    let mut served = 0;
    let cpu = CpuTime::process();
    let mut last_seen = monotonic_ns() + (args.duration * 1e9) as u64;
    let note = loop {
        let Some(s) = recv::<StateSample>(&sock, &mut buf) else {
            // The plant may have given up on a full queue: keep what was served.
            if monotonic_ns() > last_seen + PEER_PATIENCE.as_nanos() as u64 {
                break Some(format!(
                    "no state for {} s: the plant ended without its final state",
                    PEER_PATIENCE.as_secs()
                ));
            }
            if args.wait == WaitMode::Spin {
                core::hint::spin_loop();
            }
            continue;
        };
        last_seen = monotonic_ns();
        let t0 = monotonic_ns();
        let out = controller.step(&RobotState::from_arrays(&s.q, &s.eta, s.alpha_dot), s.plant_time_s());
        compute.record_ns(monotonic_ns() - t0);
        let reply = TorqueCommand {
            seq: s.seq,
            tau_nm: out.tau_nm.into(),
            publish_time_ns: monotonic_ns(),
            ..Default::default()
        };
        let _ = sock.send_to(bytemuck::bytes_of(&reply), socket_path(&args.instance, "plant"));
        served += 1;
        if s.has(state_flags::FINAL) {
            break None;
        }
        // As balbot's controller: under RT throttling, spin only the second half of each period.
        if args.wait == WaitMode::Spin && rt.throttled() {
            balbot_wire::clock::sleep_until_ns(last_seen + s.period_ns / 2);
        }
    };
    let _ = std::fs::remove_file(socket_path(&args.instance, "controller"));
    let cpu = CpuTime::process().since(&cpu);
    let m = Measured { ticks: served, misses: 0, misses_next_tick: 0, latency: &compute, cpu, note };
    PeerResult::write(&args.out, &args.name, m, &rt)?;
    Ok(())
}
