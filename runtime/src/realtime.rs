//! Real-time set-up of a loop thread: SCHED_FIFO, CPU pinning, locked and
//! prefaulted memory. Each step degrades to a warning where the system does
//! not permit it, so balbot runs (with honest figures) on any Linux box.

use thread_priority::{
    set_thread_priority_and_policy, thread_native_id, NormalThreadSchedulePolicy, RealtimeThreadSchedulePolicy,
    ThreadPriority, ThreadPriorityValue, ThreadSchedulePolicy,
};

/// Stack touched before the loop so its pages are resident [bytes].
const STACK_PREFAULT_BYTES: usize = 256 * 1024;

/// The real-time options every balbot loop process takes.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, clap::Args)]
pub struct RtArgs {
    /// SCHED_FIFO priority (1-99) for the loop thread.
    #[arg(long, value_parser = clap::value_parser!(u8).range(1..=99))]
    pub priority: Option<u8>,
    /// Pin the loop thread to this CPU.
    #[arg(long)]
    pub cpu: Option<usize>,
    /// Do not mlockall.
    #[arg(long)]
    pub no_mlock: bool,
}

impl RtArgs {
    /// These options as arguments again (what a launcher hands a child).
    pub fn to_argv(&self) -> Vec<String> {
        let RtArgs { priority, cpu, no_mlock } = *self;
        let mut v = Vec::new();
        if let Some(p) = priority {
            v.extend(["--priority".to_string(), p.to_string()]);
        }
        if let Some(c) = cpu {
            v.extend(["--cpu".to_string(), c.to_string()]);
        }
        if no_mlock {
            v.push("--no-mlock".to_string());
        }
        v
    }

    /// Apply to the calling thread, printing each warning as `program: warning: …`.
    pub fn apply(&self, program: &str, busy_poll: bool) -> RtStatus {
        let status = setup_current_thread(&RtRequest {
            fifo_priority: self.priority,
            cpu: self.cpu,
            lock_memory: !self.no_mlock,
            busy_poll,
        });
        for w in &status.warnings {
            crate::tell!("{program}: warning: {w}");
        }
        status
    }
}

/// A flag set by SIGINT, SIGTERM or SIGHUP: loops finish their tick and stop.
pub fn termination_flag() -> std::io::Result<std::sync::Arc<std::sync::atomic::AtomicBool>> {
    let flag = std::sync::Arc::new(std::sync::atomic::AtomicBool::new(false));
    // SIGHUP too: a closed terminal or a dying launcher's session stops us
    // the same clean way (drives disabled, records written).
    for signal in [signal_hook::consts::SIGINT, signal_hook::consts::SIGTERM, signal_hook::consts::SIGHUP] {
        signal_hook::flag::register(signal, std::sync::Arc::clone(&flag))?;
    }
    Ok(flag)
}

/// What the process asks for.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct RtRequest {
    /// SCHED_FIFO priority 1..=99; None keeps the default scheduler.
    pub fifo_priority: Option<u8>,
    /// Pin the loop thread to this CPU.
    pub cpu: Option<usize>,
    /// mlockall(MCL_CURRENT | MCL_FUTURE) and prefault the stack.
    pub lock_memory: bool,
    /// The loop busy-polls (spin mode): RT throttling matters.
    pub busy_poll: bool,
}

/// What actually took effect.
#[derive(Debug, Clone, PartialEq, Eq, Default)]
pub struct RtStatus {
    pub fifo_priority: Option<u8>,
    pub cpu: Option<usize>,
    pub memory_locked: bool,
    /// One line per request that could not be honoured.
    pub warnings: Vec<String>,
    /// /proc/sys/kernel/sched_rt_runtime_us (−1: RT throttling off).
    pub rt_runtime_us: Option<i64>,
}

impl RtStatus {
    /// SCHED_FIFO took effect and the kernel throttles RT threads: a thread
    /// that never sleeps would be stopped for part of every second.
    pub fn throttled(&self) -> bool {
        self.fifo_priority.is_some() && self.rt_runtime_us.is_some_and(|v| v >= 0)
    }

    pub fn describe(&self) -> String {
        format!(
            "SCHED_FIFO {}, cpu {}, mlockall {}, sched_rt_runtime_us {}",
            self.fifo_priority.map_or("off".to_string(), |p| format!("prio {p}")),
            self.cpu.map_or("any".to_string(), |c| c.to_string()),
            if self.memory_locked { "on" } else { "off" },
            self.rt_runtime_us.map_or("unknown".to_string(), |v| v.to_string()),
        )
    }
}

/// The RT throttling budget per second, if the kernel exposes it.
pub fn rt_runtime_us() -> Option<i64> {
    std::fs::read_to_string("/proc/sys/kernel/sched_rt_runtime_us").ok()?.trim().parse().ok()
}

/// Apply `req` to the calling thread. Never fails: what cannot be done is
/// reported in `warnings` (and should be printed by the caller).
pub fn setup_current_thread(req: &RtRequest) -> RtStatus {
    let mut status = RtStatus { rt_runtime_us: rt_runtime_us(), ..RtStatus::default() };
    // Before pinning: helper threads return to this set.
    let _ = process_affinity();

    // Normal threads' timers may fire up to 50 µs late by default (timer
    // slack, merged wake-ups); an absolute-deadline loop wants them exact.
    // SAFETY: plain prctl on the calling thread.
    if unsafe { libc::prctl(libc::PR_SET_TIMERSLACK, 1 as libc::c_ulong, 0, 0, 0) } != 0 {
        status.warnings.push(format!("could not set timer slack: {}", std::io::Error::last_os_error()));
    }

    if req.lock_memory {
        // SAFETY: plain syscall; failure is reported through the return value.
        let rc = unsafe { libc::mlockall(libc::MCL_CURRENT | libc::MCL_FUTURE) };
        if rc == 0 {
            status.memory_locked = true;
            prefault_stack();
        } else {
            status
                .warnings
                .push(format!("mlockall failed ({}): page faults may add latency", std::io::Error::last_os_error()));
        }
    }

    if let Some(cpu) = req.cpu {
        let cores = core_affinity::get_core_ids().unwrap_or_default();
        match cores.iter().find(|c| c.id == cpu) {
            Some(core) if core_affinity::set_for_current(*core) => status.cpu = Some(cpu),
            Some(_) => status.warnings.push(format!("could not pin to CPU {cpu}")),
            None => status.warnings.push(format!("CPU {cpu} does not exist (have {})", cores.len())),
        }
    }

    if let Some(prio) = req.fifo_priority {
        let result = ThreadPriorityValue::try_from(prio).map_err(|e| format!("{e:?}")).and_then(|value| {
            set_thread_priority_and_policy(
                thread_native_id(),
                ThreadPriority::Crossplatform(value),
                ThreadSchedulePolicy::Realtime(RealtimeThreadSchedulePolicy::Fifo),
            )
            .map_err(|e| format!("{e:?}"))
        });
        match result {
            Ok(()) => {
                status.fifo_priority = Some(prio);
                if req.busy_poll && status.throttled() {
                    status.warnings.push(format!(
                        "RT throttling is on (sched_rt_runtime_us = {}): a thread that busy-polls under \
                         SCHED_FIFO is stopped for the rest of each second once it used that budget; \
                         spin mode therefore sleeps through part of each period (cold caches, a wake-up \
                         of latency); `sysctl kernel.sched_rt_runtime_us=-1` lets it spin throughout",
                        status.rt_runtime_us.unwrap_or_default()
                    ));
                }
            }
            Err(e) => status
                .warnings
                .push(format!("SCHED_FIFO priority {prio} not permitted ({e}): running with the default scheduler")),
        }
    }
    status
}

/// The CPUs the process may run on, as it started (before any loop thread
/// pinned itself): a service manager's `CPUAffinity=` or `taskset`.
fn process_affinity() -> libc::cpu_set_t {
    static INITIAL: std::sync::OnceLock<libc::cpu_set_t> = std::sync::OnceLock::new();
    *INITIAL.get_or_init(|| {
        // SAFETY: a zeroed cpu_set_t is a valid empty set for sched_getaffinity to fill.
        let mut set: libc::cpu_set_t = unsafe { core::mem::zeroed() };
        // SAFETY: valid pointer and size; on failure the set stays empty and is not used.
        let rc = unsafe { libc::sched_getaffinity(0, core::mem::size_of::<libc::cpu_set_t>(), &mut set) };
        if rc != 0 {
            for core in core_affinity::get_core_ids().unwrap_or_default() {
                if core.id < libc::CPU_SETSIZE as usize {
                    // SAFETY: id below CPU_SETSIZE: the write stays inside the set.
                    unsafe { libc::CPU_SET(core.id, &mut set) };
                }
            }
        }
        set
    })
}

/// Give the calling thread back to the default scheduler on the CPUs the
/// process started with: a helper thread (record writer) must not inherit
/// the SCHED_FIFO priority and the pinning of the loop thread that spawned
/// it. Best effort.
pub fn demote_current_thread() {
    let _ = set_thread_priority_and_policy(
        thread_native_id(),
        ThreadPriority::Crossplatform(ThreadPriorityValue::try_from(0u8).unwrap_or_default()),
        ThreadSchedulePolicy::Normal(NormalThreadSchedulePolicy::Other),
    );
    let set = process_affinity();
    // SAFETY: a valid cpu_set_t and its size; failure leaves the affinity as it was.
    unsafe { libc::sched_setaffinity(0, core::mem::size_of::<libc::cpu_set_t>(), &set) };
}

/// Touch the stack the loop will use, so its pages are mapped and locked.
#[inline(never)]
fn prefault_stack() {
    let mut buf = [0u8; STACK_PREFAULT_BYTES];
    for i in (0..buf.len()).step_by(4096) {
        buf[i] = 1;
    }
    std::hint::black_box(&buf);
}

/// Resident set size of this process [kB] (VmRSS), for soak checks.
pub fn rss_kb() -> Option<u64> {
    let status = std::fs::read_to_string("/proc/self/status").ok()?;
    let line = status.lines().find(|l| l.starts_with("VmRSS:"))?;
    line.split_whitespace().nth(1)?.parse().ok()
}
