//! Shared helpers for the tests that launch real processes: spawning the
//! binaries, a monitor that records every sample on a robot's services, and
//! stand-in peers that inject what a faulty plant or controller would send.
#![allow(dead_code)]

use balbot_wire::ports::MonitorPorts;
use balbot_wire::services::ServiceNames;
use balbot_wire::{StateSample, TorqueCommand};
use std::path::Path;
use std::process::{Child, Command, Output, Stdio};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

pub fn unique_instance(tag: &str) -> String {
    format!("t-{tag}-{}", std::process::id())
}

pub fn binary(name: &str) -> std::path::PathBuf {
    balbot_harness::binaries::sibling(name).expect("workspace binaries are built")
}

pub fn spawn(name: &str, args: &[&str]) -> Child {
    Command::new(binary(name))
        .args(args)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap_or_else(|e| panic!("spawning {name}: {e}"))
}

pub fn run(name: &str, args: &[&str]) -> Output {
    Command::new(binary(name)).args(args).output().unwrap_or_else(|e| panic!("running {name}: {e}"))
}

pub fn kill9(child: &mut Child) {
    balbot_harness::child::signal(child, libc::SIGKILL);
    let _ = child.wait();
}

pub fn sigterm(child: &Child) {
    balbot_harness::child::signal(child, libc::SIGTERM);
}

/// Wait for exit (SIGKILL after `limit`); return the output. The pipes are
/// read while it runs: a child that writes more than a pipe holds must not
/// block on it.
pub fn finish(mut child: Child, limit: Duration) -> Output {
    use std::io::Read;
    let drain = |pipe: Option<Box<dyn Read + Send>>| {
        std::thread::spawn(move || {
            let mut buf = Vec::new();
            if let Some(mut p) = pipe {
                let _ = p.read_to_end(&mut buf);
            }
            buf
        })
    };
    let out = drain(child.stdout.take().map(|p| Box::new(p) as Box<dyn Read + Send>));
    let err = drain(child.stderr.take().map(|p| Box::new(p) as Box<dyn Read + Send>));
    let start = Instant::now();
    while child.try_wait().unwrap().is_none() {
        if start.elapsed() > limit {
            let _ = child.kill();
            break;
        }
        std::thread::sleep(Duration::from_millis(10));
    }
    let status = child.wait().unwrap();
    Output { status, stdout: out.join().unwrap(), stderr: err.join().unwrap() }
}

pub fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

pub fn assert_success(what: &str, o: &Output) {
    assert!(
        o.status.success(),
        "{what} failed ({}):\nstderr:\n{}\nstdout:\n{}",
        o.status,
        stderr(o),
        String::from_utf8_lossy(&o.stdout)
    );
}

/// `balbot run` went to its end with both processes doing their job; what
/// the robot went through (safe mode, a fall) is the test's to judge.
pub fn assert_completed(what: &str, o: &Output) {
    assert!(
        balbot_harness::exit::run_completed(&o.status),
        "{what} failed ({}):\nstderr:\n{}\nstdout:\n{}",
        o.status,
        stderr(o),
        String::from_utf8_lossy(&o.stdout)
    );
}

/// Everything seen on a robot's two sample services.
#[derive(Default, Debug)]
pub struct Recording {
    pub states: Vec<StateSample>,
    pub torques: Vec<TorqueCommand>,
}

/// A monitor subscribed to both services until stopped.
pub struct Monitor {
    stop: Arc<AtomicBool>,
    handle: JoinHandle<Recording>,
}

impl Monitor {
    pub fn start(instance: &str) -> Self {
        let names = ServiceNames::new(instance).unwrap();
        let stop = Arc::new(AtomicBool::new(false));
        let flag = Arc::clone(&stop);
        let (ready_tx, ready_rx) = std::sync::mpsc::channel();
        let handle = std::thread::spawn(move || {
            let ports = MonitorPorts::open("monitor", &names).unwrap();
            let (state_sub, torque_sub) = (&ports.state, &ports.torque);
            ready_tx.send(()).unwrap();
            let mut rec = Recording::default();
            loop {
                let stopping = flag.load(Ordering::Relaxed);
                while let Ok(Some(s)) = state_sub.receive() {
                    rec.states.push(*s);
                }
                while let Ok(Some(t)) = torque_sub.receive() {
                    rec.torques.push(*t);
                }
                if stopping {
                    return rec;
                }
                std::thread::sleep(Duration::from_micros(200));
            }
        });
        ready_rx.recv().unwrap();
        Self { stop, handle }
    }

    pub fn stop(self) -> Recording {
        self.stop.store(true, Ordering::Relaxed);
        self.handle.join().unwrap()
    }
}

/// Every torque a controller published was finite.
pub fn assert_all_torques_finite(rec: &Recording) {
    assert!(!rec.torques.is_empty(), "the monitor saw no torque at all");
    let bad: Vec<_> = rec.torques.iter().filter(|t| !t.tau_nm.iter().all(|v| v.is_finite())).collect();
    assert!(bad.is_empty(), "non-finite torques published: {bad:?}");
}

pub fn wait_until(limit: Duration, mut cond: impl FnMut() -> bool) -> bool {
    let start = Instant::now();
    while start.elapsed() < limit {
        if cond() {
            return true;
        }
        std::thread::sleep(Duration::from_millis(2));
    }
    false
}

pub fn read_toml<T: serde::de::DeserializeOwned>(path: &Path) -> T {
    toml::from_str(&std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{}: {e}", path.display())))
        .unwrap_or_else(|e| panic!("{}: {e}", path.display()))
}

/// The pid of the running `binary` whose command line names robot `instance`.
pub fn pid_of(binary: &str, instance: &str) -> Option<i32> {
    balbot_harness::child::find_process(binary, instance)
}

/// Resident memory of process `pid` [kB].
pub fn rss_kb(pid: i32) -> Option<u64> {
    let status = std::fs::read_to_string(format!("/proc/{pid}/status")).ok()?;
    status.lines().find(|l| l.starts_with("VmRSS:"))?.split_whitespace().nth(1)?.parse().ok()
}

#[allow(unused_imports)]
pub use balbot_harness::child::signal_pid;

/// The newest state on a robot, from a subscriber of its own.
pub struct Tick(balbot_harness::probe::Probe);

impl Tick {
    pub fn attach(instance: &str) -> Self {
        Self(balbot_harness::probe::Probe::attach(instance).unwrap())
    }

    pub fn poll(&mut self) -> Option<StateSample> {
        self.0.newest()
    }

    pub fn wait_for(&mut self, seq: u64, limit: Duration) -> bool {
        self.0.wait_for(seq, limit)
    }
}

/// hold-position-real without its push, for a commander: 6 s, drive limits 0.4 m/s.
pub const HOLD_FOR_DRIVE: &str = r#"
name = "drive-target"
description = "hold-position-real without its push, for a commander"
duration_s = 6.0
control_period_s = 0.001
substeps = 4
mode = "sampled"
robot = { preset = "nxtway-gs-imu" }
plant = { actuation = "body", realistic = true }

[controller]
gains = { k_m = [50.0, 50.0], k_p = 225.0, k_d = 30.0 }

[motion]
gains = { position = 0.8, velocity = 1.5, integral = 0.4, heading = 3.0, cross_track = 5.0, yaw_rate = 10.0, lean_filter_rad_s = 10.0 }
limits = { speed_m_s = 0.4, accel_m_s2 = 0.5, jerk_m_s3 = 2.0, yaw_rate_rad_s = 2.0, yaw_accel_rad_s2 = 3.0, lean_rad = 0.15 }
"#;
