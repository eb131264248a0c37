//! CLOCK_MONOTONIC, the one clock both processes stamp samples with (shared
//! by all processes on a host, so cross-process latencies are differences).

/// Now on CLOCK_MONOTONIC [ns]. A vDSO call, no system call.
#[inline]
pub fn monotonic_ns() -> u64 {
    let mut ts = libc::timespec { tv_sec: 0, tv_nsec: 0 };
    // SAFETY: valid pointer to a timespec; CLOCK_MONOTONIC always exists on Linux.
    unsafe { libc::clock_gettime(libc::CLOCK_MONOTONIC, &mut ts) };
    ts.tv_sec as u64 * 1_000_000_000 + ts.tv_nsec as u64
}

/// Sleep to an absolute CLOCK_MONOTONIC deadline [ns] (no drift from wake-up
/// latency accumulating over ticks). Returns at once for a past deadline.
#[inline]
pub fn sleep_until_ns(deadline_ns: u64) {
    let ts = libc::timespec {
        tv_sec: (deadline_ns / 1_000_000_000) as libc::time_t,
        tv_nsec: (deadline_ns % 1_000_000_000) as libc::c_long,
    };
    loop {
        // SAFETY: valid timespec; a null remainder is allowed with TIMER_ABSTIME.
        let rc =
            unsafe { libc::clock_nanosleep(libc::CLOCK_MONOTONIC, libc::TIMER_ABSTIME, &ts, core::ptr::null_mut()) };
        // EINTR (a signal): sleep on to the same absolute deadline, unless it passed.
        if rc != libc::EINTR || monotonic_ns() >= deadline_ns {
            return;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sleeps_to_an_absolute_deadline() {
        let start = monotonic_ns();
        sleep_until_ns(start + 2_000_000);
        assert!(monotonic_ns() >= start + 2_000_000);
        let before = monotonic_ns();
        sleep_until_ns(before - 1);
        assert!(monotonic_ns() - before < 1_000_000_000, "a past deadline returns at once");
    }
}
