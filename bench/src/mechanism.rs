//! The ways a process can wait for its peer's wake-up event with a deadline,
//! side by side, so the benchmark can say why balbot waits the way it does
//! (`balbot_wire::wait`): what each costs per wake, and how late each
//! ends a wait nobody answers.

use balbot_wire::clock::monotonic_ns;
use balbot_wire::wait::{EventWait, Wake};
use iceoryx2::port::listener::Listener;
use iceoryx2::prelude::ipc;

/// A waiting mechanism.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, clap::ValueEnum)]
pub enum WakeMechanism {
    /// iceoryx2's `Listener::timed_wait`: SO_RCVTIMEO, kept in jiffies.
    TimedWait,
    /// `ppoll` on the listener's descriptor for every wait.
    Ppoll,
    /// balbot's: jiffy-timed while the deadline is far, `ppoll` near it.
    #[default]
    Balbot,
}

impl WakeMechanism {
    pub const ALL: [WakeMechanism; 3] = [WakeMechanism::TimedWait, WakeMechanism::Ppoll, WakeMechanism::Balbot];

    pub fn name(self) -> &'static str {
        match self {
            WakeMechanism::TimedWait => "timed-wait",
            WakeMechanism::Ppoll => "ppoll",
            WakeMechanism::Balbot => "balbot",
        }
    }
}

/// One mechanism, ready to wait.
#[derive(Debug, Clone, Copy)]
pub struct Waiter {
    mechanism: WakeMechanism,
    balbot: EventWait,
}

impl Waiter {
    pub fn new(mechanism: WakeMechanism) -> Self {
        let balbot = match mechanism {
            WakeMechanism::Balbot => EventWait::calibrated(),
            _ => EventWait::PRECISE,
        };
        Self { mechanism, balbot }
    }

    /// Wait until a notification or `deadline_ns`, the mechanism's way.
    pub fn until(&self, listener: &Listener<ipc::Service>, deadline_ns: u64) -> Wake {
        match self.mechanism {
            WakeMechanism::TimedWait => {
                let now = monotonic_ns();
                // iceoryx2 blocks forever on a timeout below 1 µs.
                if deadline_ns < now + 1_000 {
                    return Wake::Deadline;
                }
                let timeout = core::time::Duration::from_nanos(deadline_ns - now);
                match listener.timed_wait(|_| {}, timeout) {
                    Ok(n) if n > 0 => Wake::Notified,
                    _ if monotonic_ns() >= deadline_ns => Wake::Deadline,
                    _ => Wake::Early,
                }
            }
            WakeMechanism::Ppoll | WakeMechanism::Balbot => self.balbot.until(listener, deadline_ns),
        }
    }
}
