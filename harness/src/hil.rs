//! `--hil odrive` (`balbot run`, `balbot check-plant`): the loop with a
//! real drive protocol in it. The launcher starts `balbot-odrive-sim` (the robot behind two simulated
//! ODrives, on a pty speaking slcan, its IMU a fake IIO tree), writes the
//! adapter's configuration for it, and runs `balbot-odrive` as the plant;
//! at the end it stops the simulator and takes its trajectory — the
//! simulated robot's truth — as the run's.

use crate::binaries::sibling;
use crate::child::dies_with_parent;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

/// The hardware a run can put in the loop.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum HilKind {
    /// Two ODrive axes over CAN (CANSimple), through an slcan dongle.
    Odrive,
}

/// How long the simulator may take to offer its pty and IMU.
const READY_TIMEOUT: Duration = Duration::from_secs(10);
/// The IIO device the simulator serves (its `IMU_NAME`).
const SIM_IMU: &str = "balbot-sim-imu";
/// What the simulator's bus carried (`--summary`), under `OUT/hil/`.
pub const SUMMARY_FILE: &str = "bus.toml";
/// The adapter that runs as the plant on the simulator.
pub const ADAPTER: &str = "balbot-odrive";

/// Why the simulated hardware did not start or stop.
#[derive(Debug, thiserror::Error)]
pub enum HilError {
    #[error("{what}: {source}")]
    Io { what: String, source: std::io::Error },
    #[error("{0}")]
    Binary(String),
    #[error("balbot-odrive-sim exited ({status}) before it was ready: {log}")]
    Exited { status: std::process::ExitStatus, log: String },
    #[error("balbot-odrive-sim offered no pty within {} s", READY_TIMEOUT.as_secs())]
    NotReady,
}

fn io(what: impl Into<String>) -> impl FnOnce(std::io::Error) -> HilError {
    let what = what.into();
    move |source| HilError::Io { what, source }
}

/// A running simulator and what the adapter needs to reach it.
pub struct Hil {
    child: Child,
    dir: PathBuf,
    config: PathBuf,
    trajectory: PathBuf,
}

impl Hil {
    /// Start the simulator of `scenario` under `out/hil` at `bitrate_bps`,
    /// with `faults` to inject (its `--fault`). With `priority` (a run with
    /// `--rt`) it runs SCHED_FIFO like the loops: it stands in for drives,
    /// which the host's load does not slow down.
    pub fn start(
        kind: HilKind,
        scenario: &str,
        out: &Path,
        bitrate_bps: u32,
        faults: &[String],
        priority: Option<u8>,
    ) -> Result<Self, HilError> {
        let HilKind::Odrive = kind;
        let dir = out.join("hil");
        std::fs::create_dir_all(&dir).map_err(io(format!("creating {}", dir.display())))?;
        let (link, iio, trajectory) = (dir.join("bus"), dir.join("iio"), dir.join("robot-trajectory.csv"));
        let dev = dir.join("dev");
        let _ = std::fs::remove_file(&link);
        let _ = std::fs::remove_dir_all(&iio);
        let _ = std::fs::remove_dir_all(&dev);
        let mut cmd = Command::new(sibling("balbot-odrive-sim").map_err(HilError::Binary)?);
        cmd.arg(scenario)
            .arg("--link")
            .arg(&link)
            .arg("--iio-root")
            .arg(&iio)
            .arg("--iio-dev")
            .arg(&dev)
            .arg("--bitrate")
            .arg(bitrate_bps.to_string())
            .arg("--trajectory")
            .arg(&trajectory)
            .arg("--summary")
            .arg(dir.join(SUMMARY_FILE))
            .args(faults.iter().flat_map(|f| ["--fault", f.as_str()]))
            .stdout(Stdio::null())
            .stderr(std::fs::File::create(dir.join("sim.log")).map_err(io("creating hil/sim.log"))?);
        dies_with_parent(&mut cmd);
        if let Some(p) = priority {
            real_time(&mut cmd, p);
        }
        let mut child = cmd.spawn().map_err(io("starting balbot-odrive-sim"))?;
        let started = Instant::now();
        while !(link.exists() && dev.join("iio:device0").exists()) {
            if let Some(status) = child.try_wait().map_err(io("waiting for balbot-odrive-sim"))? {
                let log = std::fs::read_to_string(dir.join("sim.log")).unwrap_or_default();
                return Err(HilError::Exited { status, log: log.trim().to_string() });
            }
            if started.elapsed() > READY_TIMEOUT {
                let _ = child.kill();
                return Err(HilError::NotReady);
            }
            std::thread::sleep(Duration::from_millis(5));
        }
        let config = dir.join("odrive.toml");
        std::fs::write(&config, adapter_config(&link, &iio, &dev, bitrate_bps))
            .map_err(io("writing hil/odrive.toml"))?;
        Ok(Self { child, dir, config, trajectory })
    }

    /// The adapter's arguments beside the plant's own ([`ADAPTER`] runs
    /// as the plant, on the simulator's bus).
    pub fn adapter_args(&self) -> Vec<String> {
        vec!["--config".into(), self.config.display().to_string()]
    }

    /// The adapter's whole command line on the simulator (for `check-plant`):
    /// `scenario`, until stopped.
    pub fn command(&self, scenario: &str) -> Result<Vec<String>, HilError> {
        let binary = sibling(ADAPTER).map_err(HilError::Binary)?;
        let mut command = vec![binary.display().to_string(), scenario.to_string(), "--duration".into(), "0".into()];
        command.extend(self.adapter_args());
        Ok(command)
    }

    /// Stop the simulator; put the simulated robot's trajectory at `target`;
    /// returns its closing lines (the bus's and the robot's figures).
    pub fn finish(mut self, target: &Path) -> Result<String, HilError> {
        crate::child::signal(&self.child, libc::SIGTERM);
        let _ = crate::child::wait_for(&mut self.child, Duration::from_secs(10))
            .map_err(io("stopping balbot-odrive-sim"))?;
        let log = std::fs::read_to_string(self.dir.join("sim.log")).unwrap_or_default();
        if self.trajectory.exists() {
            let _ = std::fs::remove_file(target);
            std::fs::copy(&self.trajectory, target).map_err(io(format!("copying {}", self.trajectory.display())))?;
        }
        Ok(log)
    }
}

/// The adapter's configuration for the simulator's rig (its defaults:
/// firmware 0.6, right node 0, left node 1, directions +1 and −1), the IMU
/// read through IIO's buffer, as a robot at kilohertz rates would.
fn adapter_config(link: &Path, iio: &Path, dev: &Path, bitrate_bps: u32) -> String {
    format!(
        "# Written by `balbot run --hil odrive` for balbot-odrive-sim.\n\
         [bus]\ntransport = \"slcan\"\ndevice = \"{}\"\nbitrate_bps = {bitrate_bps}\n\n\
         [odrive]\nfirmware = \"0.6\"\ntorque_constant_nm_per_a = 0.083\nrequest_iq = true\n\
         right = {{ node_id = 0, direction = 1 }}\nleft = {{ node_id = 1, direction = -1 }}\n\n\
         [imu]\ndevice = \"{SIM_IMU}\"\nroot = \"{}\"\n\n[imu.buffer]\ndev_root = \"{}\"\n",
        link.display(),
        iio.display(),
        dev.display()
    )
}

/// Run the child SCHED_FIFO at `priority`, all its threads (they inherit it).
fn real_time(cmd: &mut Command, priority: u8) {
    use std::os::unix::process::CommandExt as _;
    // SAFETY: between fork and exec only sched_setscheduler(2), which is
    // async-signal-safe, on the child itself, with a parameter on its stack.
    unsafe {
        cmd.pre_exec(move || {
            let param = libc::sched_param { sched_priority: i32::from(priority) };
            if libc::sched_setscheduler(0, libc::SCHED_FIFO, &param) != 0 {
                return Err(std::io::Error::last_os_error());
            }
            Ok(())
        });
    }
}
