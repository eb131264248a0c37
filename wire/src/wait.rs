//! Waiting for the peer's wake-up event, with a deadline that holds.
//!
//! iceoryx2 0.10's `Listener::timed_wait` turns its timeout into
//! SO_RCVTIMEO on the listener's Unix datagram socket, which the kernel keeps
//! in whole jiffies: a 1 µs–2 ms wait with no notification returns after
//! ~8 ms at HZ 250, and a timeout below 1 µs (a zero `timeval`) blocks
//! forever. A drive's clock cannot wait on that. `ppoll(2)` on the
//! listener's file descriptor ends at a nanosecond deadline (an hrtimer, with
//! the thread's timer slack, 1 ns after the real-time set-up) — but every
//! such wait programs the timer hardware, and on a virtual machine that is a
//! trap to the hypervisor twice per wait (arm, then cancel when the peer
//! answers first): on this project's VMs it tripled a 10 kHz round trip.
//!
//! So a far deadline is waited for in two parts: the blocking, jiffy-timed
//! wait while the deadline is more than two of its granularities away (no
//! timer hardware touched; the peer's notification ends it at once), then
//! `ppoll` for the rest. The granularity is measured once ([`EventWait::calibrated`]).
//! Deadlines within a few jiffies — every answer deadline at a kHz rate — are
//! waited for with `ppoll` alone.

use crate::clock::monotonic_ns;
use iceoryx2::port::listener::Listener;
use iceoryx2::prelude::*;

/// How a wait ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Wake {
    /// A notification arrived (and was consumed): look for the sample.
    Notified,
    /// The deadline passed first.
    Deadline,
    /// Returned before the deadline without a notification (a signal, the
    /// end of the coarse part): check, then wait again.
    Early,
}

/// Calibration waits: the longest of these is the granularity.
const CALIBRATION_WAITS: usize = 3;

/// How a process waits on one listener.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct EventWait {
    /// How late iceoryx2's timed wait may return [ns]; 0: never use it.
    coarse_granularity_ns: u64,
}

impl EventWait {
    /// Every wait through `ppoll`: exact, one timer programming per wait.
    pub const PRECISE: Self = Self { coarse_granularity_ns: 0 };

    /// Measure how late a 1 µs receive timeout on a Unix datagram socket
    /// returns on this kernel — the kernel path under iceoryx2's
    /// `timed_wait` — on a private socket pair no peer can notify, and wait
    /// coarsely where that lateness cannot reach the deadline. Takes a few
    /// jiffies, once, at set-up; where it cannot be measured, every wait is
    /// precise.
    pub fn calibrated() -> Self {
        let measure = || -> std::io::Result<u64> {
            let (_keep, socket) = std::os::unix::net::UnixDatagram::pair()?;
            socket.set_read_timeout(Some(core::time::Duration::from_micros(1)))?;
            let mut worst = 0;
            for _ in 0..CALIBRATION_WAITS {
                let start = monotonic_ns();
                let _ = socket.recv(&mut [0u8; 1]);
                worst = worst.max(monotonic_ns() - start);
            }
            Ok(worst)
        };
        Self { coarse_granularity_ns: measure().unwrap_or(0) }
    }

    /// The measured lateness of the coarse wait [ns] (0: not used).
    pub fn granularity_ns(&self) -> u64 {
        self.coarse_granularity_ns
    }

    /// Wait on `listener` until a notification arrives or CLOCK_MONOTONIC
    /// reaches `deadline_ns`; returns at once for a past deadline. An
    /// unanswered wait ends within the OS timer's own lateness of the deadline.
    #[inline]
    pub fn until(&self, listener: &Listener<ipc::Service>, deadline_ns: u64) -> Wake {
        let now = monotonic_ns();
        if now >= deadline_ns {
            return Wake::Deadline;
        }
        let remaining = deadline_ns - now;
        let g = self.coarse_granularity_ns;
        if g > 0 && remaining > 2 * g {
            // Returns by `remaining − g/2` at the latest: the fine part follows.
            let coarse = core::time::Duration::from_nanos(remaining - g - g / 2);
            return match listener.timed_wait(|_| {}, coarse) {
                Ok(n) if n > 0 => Wake::Notified,
                _ => Wake::Early,
            };
        }
        precise_wait(listener, remaining)
    }
}

/// `ppoll` on the listener's descriptor for `remaining_ns`, then iceoryx2's
/// non-blocking drain (`try_wait`: a `recvfrom` or two) if it became readable.
fn precise_wait(listener: &Listener<ipc::Service>, remaining_ns: u64) -> Wake {
    let timeout = libc::timespec {
        tv_sec: (remaining_ns / 1_000_000_000) as libc::time_t,
        tv_nsec: (remaining_ns % 1_000_000_000) as libc::c_long,
    };
    // SAFETY: the descriptor belongs to `listener`, which outlives this call;
    // reading its number does not transfer or close it.
    let fd = unsafe { listener.file_descriptor().native_handle() };
    let mut poll = libc::pollfd { fd, events: libc::POLLIN, revents: 0 };
    // SAFETY: one valid pollfd, a valid timespec, no signal mask.
    let rc = unsafe { libc::ppoll(&mut poll, 1, &timeout, core::ptr::null()) };
    match rc {
        0 => Wake::Deadline,
        n if n > 0 => {
            // Drain the socket, or it stays readable and the next wait spins.
            let _ = listener.try_wait(|_| {});
            Wake::Notified
        }
        _ => Wake::Early,
    }
}

/// Consume every notification already queued (before a loop starts, so a
/// stale one does not end its first wait).
pub fn drain_events(listener: &Listener<ipc::Service>) {
    let _ = listener.try_wait(|_| {});
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::services::{create_node, event_service, ServiceNames};

    fn until_not_early(wait: &EventWait, listener: &Listener<ipc::Service>, deadline: u64) -> Wake {
        loop {
            match wait.until(listener, deadline) {
                Wake::Early => continue,
                other => return other,
            }
        }
    }

    /// An unanswered wait ends at its deadline (not at the next jiffy, not
    /// never), for deadlines from the past to tens of milliseconds out, both
    /// precise and with the coarse part; a notification ends it at once.
    /// Lateness bounds are loose (a loaded host wakes late); the figures come
    /// from `balbot bench`.
    #[test]
    fn a_wait_ends_at_its_deadline_or_at_the_notification() {
        let names = ServiceNames::new(&format!("deadline-{}", std::process::id())).unwrap();
        let node = create_node("deadline", &names).unwrap();
        let event = event_service(&node, &names.state_ready).unwrap();
        let listener = event.listener_builder().create().unwrap();
        let notifier = event.notifier_builder().create().unwrap();
        let calibrated = EventWait::calibrated();
        assert!(calibrated.granularity_ns() > 0);
        println!("iceoryx2 timed-wait granularity here: {:.3} ms", calibrated.granularity_ns() as f64 / 1e6);
        for wait in [EventWait::PRECISE, calibrated] {
            for wait_ns in [0u64, 1, 500, 999, 1_000, 20_000, 2_000_000, 50_000_000] {
                let deadline = monotonic_ns() + wait_ns;
                assert_eq!(until_not_early(&wait, &listener, deadline), Wake::Deadline, "{wait_ns} ns");
                let now = monotonic_ns();
                assert!(now >= deadline, "{wait_ns} ns: woke before the deadline");
                assert!(now - deadline < 1_000_000_000, "{wait_ns} ns: woke {} ns late", now - deadline);
            }
            notifier.notify().unwrap();
            let start = monotonic_ns();
            assert_eq!(until_not_early(&wait, &listener, start + 10_000_000_000), Wake::Notified);
            assert!(monotonic_ns() - start < 5_000_000_000, "a notification ends the wait");
            // Drained: the next wait runs to its deadline again.
            assert_eq!(until_not_early(&wait, &listener, monotonic_ns() + 1_000_000), Wake::Deadline);
        }
    }
}
