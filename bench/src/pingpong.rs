//! The transport floor: a raw iceoryx2 ping-pong between two processes with
//! balbot's payload types, services, QoS and wake modes — the plant's tick
//! and deadline, without physics or law. With `--mechanism` it also shows
//! what each way of waiting costs (`mechanism.rs`).

use crate::mechanism::Waiter;
use crate::peer::{sleep_to_tick, Measured, PeerArgs, PeerResult};
use anyhow::{anyhow, Result};
use balbot_runtime::cpu::CpuTime;
use balbot_runtime::latency::Latency;
use balbot_runtime::WaitMode;
use balbot_wire::clock::monotonic_ns;
use balbot_wire::ports::{ControllerPorts, PlantPorts};
use balbot_wire::services::ServiceNames;
use balbot_wire::{state_flags, StateSample, TorqueCommand};

/// How long a side waits for its peer to appear, or to go on, before it
/// writes what it has and ends [ns].
const PEER_PATIENCE_NS: u64 = 10_000_000_000;

/// The plant's side: publish at each tick, wait for the echo until the deadline.
pub fn ping(args: &PeerArgs) -> Result<()> {
    let names = ServiceNames::new(&args.instance)?;
    let ports = PlantPorts::open("ping", &names)?;
    let (publisher, subscriber, notifier, listener) =
        (&ports.state, &ports.torque, &ports.state_ready, &ports.torque_ready);
    let rt = args.realtime();
    let waiter = Waiter::new(args.mechanism);
    let start_wait = monotonic_ns();
    while !ports.services.controller_connected() {
        if monotonic_ns() - start_wait > PEER_PATIENCE_NS {
            return Err(anyhow!("no pong on {}", args.instance));
        }
        std::thread::sleep(std::time::Duration::from_millis(1));
    }
    let (period, ticks) = (args.period_ns(), args.ticks());
    let mut rtt = Latency::new();
    let mut misses = 0;
    let cpu = CpuTime::process();
    let start = monotonic_ns() + period;
    for seq in 0..=ticks {
        let scheduled = start + seq * period;
        sleep_to_tick(scheduled, args.wait, period);
        let deadline = scheduled + args.deadline_ns();
        let sample = publisher.loan_uninit().map_err(|e| anyhow!("{e:?}"))?;
        let sent = monotonic_ns();
        let flags = if seq == ticks { state_flags::FINAL } else { 0 };
        let sample = sample.write_payload(StateSample {
            seq,
            publish_time_ns: sent,
            period_ns: period,
            flags,
            ..Default::default()
        });
        sample.send().map_err(|e| anyhow!("{e:?}"))?;
        notifier.notify().map_err(|e| anyhow!("{e:?}"))?;
        let mut answered = false;
        loop {
            while let Ok(Some(t)) = subscriber.receive() {
                answered |= t.seq == seq;
            }
            let now = monotonic_ns();
            if answered {
                rtt.record_ns(now - sent);
                break;
            }
            if now >= deadline {
                misses += 1;
                break;
            }
            match args.wait {
                WaitMode::Spin => core::hint::spin_loop(),
                WaitMode::Event => {
                    waiter.until(listener, deadline);
                }
            }
        }
    }
    let cpu = CpuTime::process().since(&cpu);
    let m = Measured { ticks: ticks + 1, misses, misses_next_tick: 0, latency: &rtt, cpu, note: None };
    PeerResult::write(&args.out, &args.name, m, &rt)?;
    Ok(())
}

/// The controller's side: echo every state at once, end after FINAL (or
/// when the plant has been gone for a while: what was served is kept).
pub fn pong(args: &PeerArgs) -> Result<()> {
    let names = ServiceNames::new(&args.instance)?;
    // Set-up first: ping's clock starts once our torque publisher exists.
    let rt = args.realtime();
    let waiter = Waiter::new(args.mechanism);
    let ports = ControllerPorts::open("pong", &names)?;
    let (subscriber, publisher, listener, notifier) =
        (&ports.state, &ports.torque, &ports.state_ready, &ports.torque_ready);
    let mut served = 0;
    let cpu = CpuTime::process();
    let mut last_seen = monotonic_ns() + (args.duration * 1e9) as u64;
    let note = 'serve: loop {
        while let Ok(Some(s)) = subscriber.receive() {
            let s = *s;
            last_seen = monotonic_ns();
            let t = publisher.loan_uninit().map_err(|e| anyhow!("{e:?}"))?;
            let t =
                t.write_payload(TorqueCommand { seq: s.seq, publish_time_ns: monotonic_ns(), ..Default::default() });
            t.send().map_err(|e| anyhow!("{e:?}"))?;
            notifier.notify().map_err(|e| anyhow!("{e:?}"))?;
            served += 1;
            if s.has(state_flags::FINAL) {
                break 'serve None;
            }
            // As balbot's controller: under RT throttling, spin only the
            // second half of each period.
            if args.wait == WaitMode::Spin && rt.throttled() {
                balbot_wire::clock::sleep_until_ns(last_seen + s.period_ns / 2);
            }
        }
        if !ports.services.plant_connected() && served > 0 {
            break 'serve Some("the ping side is gone".to_string());
        }
        if monotonic_ns() > last_seen + PEER_PATIENCE_NS {
            break 'serve Some(format!("no state for {} s", PEER_PATIENCE_NS / 1_000_000_000));
        }
        match args.wait {
            WaitMode::Spin => core::hint::spin_loop(),
            WaitMode::Event => {
                waiter.until(listener, monotonic_ns() + 100_000_000);
            }
        }
    };
    let cpu = CpuTime::process().since(&cpu);
    let m = Measured { ticks: served, misses: 0, misses_next_tick: 0, latency: &Latency::new(), cpu, note };
    PeerResult::write(&args.out, &args.name, m, &rt)?;
    Ok(())
}
