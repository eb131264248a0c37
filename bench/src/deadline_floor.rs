//! The deadline floor: how late a wait nobody answers ends, per waiting
//! mechanism — the plant's wait for an answer that does not come (a dead or
//! frozen controller). Each wait runs half a period (the same-tick deadline)
//! on a private listener no peer notifies; the lateness past the deadline
//! goes to the histogram, the process's CPU per wait beside it.

use crate::mechanism::Waiter;
use crate::peer::{Measured, PeerArgs, PeerResult};
use anyhow::{anyhow, Result};
use balbot_runtime::cpu::CpuTime;
use balbot_runtime::latency::Latency;
use balbot_wire::clock::monotonic_ns;
use balbot_wire::services::{self, ServiceNames};
use balbot_wire::wait::Wake;

/// Unanswered waits of half a period, for at most `args.duration` seconds
/// (a mechanism that oversleeps by jiffies gets fewer).
pub fn run(args: &PeerArgs) -> Result<()> {
    let names = ServiceNames::new(&args.instance)?;
    let node = services::create_node("deadline-floor", &names)?;
    let event = services::event_service(&node, &names.torque_ready)?;
    let listener = event.listener_builder().create().map_err(|e| anyhow!("{e:?}"))?;
    let rt = args.realtime();
    let waiter = Waiter::new(args.mechanism);
    let (wait_ns, waits) = (args.deadline_ns(), args.ticks());
    let end = monotonic_ns() + (args.duration * 1e9) as u64;
    let mut late = Latency::new();
    let mut done = 0;
    let cpu = CpuTime::process();
    while done <= waits && monotonic_ns() < end {
        let deadline = monotonic_ns() + wait_ns;
        while waiter.until(&listener, deadline) != Wake::Deadline {}
        late.record_ns(monotonic_ns().saturating_sub(deadline));
        done += 1;
    }
    let cpu = CpuTime::process().since(&cpu);
    let m = Measured { ticks: done, misses: 0, misses_next_tick: 0, latency: &late, cpu, note: None };
    PeerResult::write(&args.out, &args.name, m, &rt)?;
    Ok(())
}
