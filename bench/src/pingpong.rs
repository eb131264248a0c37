//! The transport floor: a raw iceoryx2 ping-pong between two processes with
//! balbot's payload types, services, QoS and wake modes — the plant's tick
//! and deadline, without physics or law.

use crate::peer::{sleep_to_tick, PeerArgs, PeerResult};
use anyhow::{anyhow, Result};
use balbot_interfaces::clock::monotonic_ns;
use balbot_interfaces::latency::Latency;
use balbot_interfaces::services::{self, ServiceNames, WaitMode};
use balbot_interfaces::wait::EventWait;
use balbot_interfaces::wire::{state_flags, StateSample, TorqueCommand};
use iceoryx2::prelude::PortFactory;

/// The plant's side: publish at each tick, wait for the echo until the deadline.
pub fn ping(args: &PeerArgs) -> Result<()> {
    let names = ServiceNames::new(&args.instance)?;
    let node = services::create_node("ping", &names)?;
    let state = services::state_service(&node, &names)?;
    let torque = services::torque_service(&node, &names)?;
    let publisher = state.publisher_builder().create().map_err(|e| anyhow!("{e:?}"))?;
    let subscriber = torque.subscriber_builder().create().map_err(|e| anyhow!("{e:?}"))?;
    let notifier = services::event_service(&node, &names.state_ready)?
        .notifier_builder()
        .create()
        .map_err(|e| anyhow!("{e:?}"))?;
    let torque_event = services::event_service(&node, &names.torque_ready)?;
    let listener = torque_event.listener_builder().create().map_err(|e| anyhow!("{e:?}"))?;
    let rt = args.realtime();
    let wait = EventWait::calibrated();
    let start_wait = monotonic_ns();
    while torque.dynamic_config().number_of_publishers() == 0 || state.dynamic_config().number_of_subscribers() == 0 {
        if monotonic_ns() - start_wait > 10_000_000_000 {
            return Err(anyhow!("no pong on {}", args.instance));
        }
        std::thread::sleep(std::time::Duration::from_millis(1));
    }
    let (period, ticks) = (args.period_ns(), args.ticks());
    let mut rtt = Latency::new();
    let mut misses = 0;
    let start = monotonic_ns() + period;
    for seq in 0..=ticks {
        let scheduled = start + seq * period;
        sleep_to_tick(scheduled, args.wait, period);
        let deadline = scheduled + args.deadline_ns();
        let mut sample = publisher.loan_uninit().map_err(|e| anyhow!("{e:?}"))?;
        let sent = monotonic_ns();
        let flags = if seq == ticks { state_flags::FINAL } else { 0 };
        sample.payload_mut().write(StateSample {
            seq,
            publish_time_ns: sent,
            period_ns: period,
            flags,
            ..Default::default()
        });
        // SAFETY: written above.
        unsafe { sample.assume_init() }.send().map_err(|e| anyhow!("{e:?}"))?;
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
                    wait.until(&listener, deadline);
                }
            }
        }
    }
    PeerResult::write(&args.out, &args.name, ticks + 1, misses, &rtt, &rt)?;
    Ok(())
}

/// The controller's side: echo every state at once, exit after FINAL.
pub fn pong(args: &PeerArgs) -> Result<()> {
    let names = ServiceNames::new(&args.instance)?;
    let node = services::create_node("pong", &names)?;
    let state = services::state_service(&node, &names)?;
    let torque = services::torque_service(&node, &names)?;
    let subscriber = state.subscriber_builder().create().map_err(|e| anyhow!("{e:?}"))?;
    let state_event = services::event_service(&node, &names.state_ready)?;
    let listener = state_event.listener_builder().create().map_err(|e| anyhow!("{e:?}"))?;
    let notifier = services::event_service(&node, &names.torque_ready)?
        .notifier_builder()
        .create()
        .map_err(|e| anyhow!("{e:?}"))?;
    let publisher = torque.publisher_builder().create().map_err(|e| anyhow!("{e:?}"))?;
    let rt = args.realtime();
    let wait = EventWait::calibrated();
    let mut served = 0;
    let idle_limit = monotonic_ns() + (args.duration * 1e9) as u64 + 20_000_000_000;
    loop {
        while let Ok(Some(s)) = subscriber.receive() {
            let s = *s;
            let mut t = publisher.loan_uninit().map_err(|e| anyhow!("{e:?}"))?;
            t.payload_mut().write(TorqueCommand { seq: s.seq, publish_time_ns: monotonic_ns(), ..Default::default() });
            // SAFETY: written above.
            unsafe { t.assume_init() }.send().map_err(|e| anyhow!("{e:?}"))?;
            notifier.notify().map_err(|e| anyhow!("{e:?}"))?;
            served += 1;
            if s.has(state_flags::FINAL) {
                PeerResult::write(&args.out, &args.name, served, 0, &Latency::new(), &rt)?;
                return Ok(());
            }
            // As balbot's controller: under RT throttling, spin only the
            // second half of each period.
            if args.wait == WaitMode::Spin && rt.throttled() {
                balbot_interfaces::clock::sleep_until_ns(s.publish_time_ns + s.period_ns / 2);
            }
        }
        if monotonic_ns() > idle_limit {
            return Err(anyhow!("ping never finished"));
        }
        match args.wait {
            WaitMode::Spin => core::hint::spin_loop(),
            WaitMode::Event => {
                wait.until(&listener, monotonic_ns() + 100_000_000);
            }
        }
    }
}
