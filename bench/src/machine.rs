//! Machine facts a latency figure needs beside it.

use std::process::Command;

pub struct Machine {
    pub cpu_model: String,
    pub cores: usize,
    pub kernel: String,
    pub preemption: String,
    pub rt_runtime_us: String,
    pub clocksource: String,
    pub cyclictest: bool,
}

fn read(path: &str) -> Option<String> {
    std::fs::read_to_string(path).ok().map(|s| s.trim().to_string())
}

pub fn facts() -> Machine {
    let cpu_model = read("/proc/cpuinfo")
        .and_then(|t| {
            t.lines()
                .find(|l| l.starts_with("model name"))
                .and_then(|l| l.split(':').nth(1))
                .map(|s| s.trim().to_string())
        })
        .unwrap_or_else(|| "unknown".into());
    let uname = |flag: &str| {
        Command::new("uname")
            .arg(flag)
            .output()
            .ok()
            .map(|o| String::from_utf8_lossy(&o.stdout).trim().to_string())
            .unwrap_or_default()
    };
    let version = uname("-v");
    let preemption = read("/sys/kernel/debug/sched/preempt")
        .or_else(|| {
            ["PREEMPT_RT", "PREEMPT_DYNAMIC", "PREEMPT "]
                .iter()
                .find(|k| version.contains(*k))
                .map(|k| k.trim().to_string())
        })
        .unwrap_or_else(|| "none (voluntary)".into());
    Machine {
        cpu_model,
        cores: std::thread::available_parallelism().map(|n| n.get()).unwrap_or(1),
        kernel: uname("-r"),
        preemption,
        rt_runtime_us: read("/proc/sys/kernel/sched_rt_runtime_us").unwrap_or_else(|| "unknown".into()),
        clocksource: read("/sys/devices/system/clocksource/clocksource0/current_clocksource")
            .unwrap_or_else(|| "unknown".into()),
        cyclictest: Command::new("cyclictest").arg("--help").output().is_ok(),
    }
}
