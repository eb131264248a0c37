//! CPU time from the kernel's accounting (getrusage), so a benchmark can say
//! what a tick costs in CPU, not only how long it took: a loop that waits in
//! the kernel and one that spins can show the same latency at very different
//! prices.

use serde::{Deserialize, Serialize};

/// User and system CPU time [ns].
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
pub struct CpuTime {
    pub user_ns: u64,
    pub system_ns: u64,
}

impl CpuTime {
    /// The calling thread so far.
    pub fn thread() -> Self {
        usage(libc::RUSAGE_THREAD)
    }

    /// The whole process so far (all threads, the record writers included).
    pub fn process() -> Self {
        usage(libc::RUSAGE_SELF)
    }

    pub fn total_ns(&self) -> u64 {
        self.user_ns + self.system_ns
    }

    /// Add `other` (CPU of another session of the same role).
    pub fn add(&mut self, other: &CpuTime) {
        self.user_ns += other.user_ns;
        self.system_ns += other.system_ns;
    }

    /// CPU used since `earlier`.
    pub fn since(&self, earlier: &CpuTime) -> CpuTime {
        CpuTime {
            user_ns: self.user_ns.saturating_sub(earlier.user_ns),
            system_ns: self.system_ns.saturating_sub(earlier.system_ns),
        }
    }
}

fn usage(who: libc::c_int) -> CpuTime {
    // SAFETY: a zeroed rusage is a valid out-parameter for getrusage.
    let mut ru: libc::rusage = unsafe { core::mem::zeroed() };
    // SAFETY: valid pointer; `who` is RUSAGE_SELF or RUSAGE_THREAD.
    if unsafe { libc::getrusage(who, &mut ru) } != 0 {
        return CpuTime::default();
    }
    let ns = |tv: libc::timeval| tv.tv_sec as u64 * 1_000_000_000 + tv.tv_usec as u64 * 1_000;
    CpuTime { user_ns: ns(ru.ru_utime), system_ns: ns(ru.ru_stime) }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn spinning_costs_user_time() {
        let before = CpuTime::thread();
        let start = std::time::Instant::now();
        let mut x = 0u64;
        while start.elapsed() < std::time::Duration::from_millis(50) {
            x = std::hint::black_box(x.wrapping_add(1));
        }
        let used = CpuTime::thread().since(&before);
        assert!(used.total_ns() > 0, "{used:?}");
        assert!(CpuTime::process().total_ns() >= used.total_ns());
    }
}
