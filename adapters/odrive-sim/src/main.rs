//! `balbot-odrive-sim`: the robot of a scenario behind two simulated ODrive
//! axes, on a pseudo-terminal that speaks slcan (its path written to
//! `--link`, a symlink), with the IMU as a fake IIO tree under `--iio-root`.
//! Runs until SIGTERM; `balbot run --hil odrive` starts it.

use anyhow::{Context, Result};
use balbot_model::Scenario;
use balbot_odrive::cansimple::Firmware;
use balbot_odrive::slcan;
use balbot_odrive::transport::Pty;
use balbot_odrive_sim::iio::FakeIio;
use balbot_odrive_sim::rig::{Rig, RigConfig};
use balbot_odrive_sim::serve::{run_detached, serve, Dongle, Served};
use balbot_odrive_sim::summary::{BusSummary, RobotSummary};
use balbot_simulator::simulator::Simulator;
use balbot_wire::clock::monotonic_ns;
use clap::Parser;
use std::path::PathBuf;

/// The IIO device name the simulator's IMU has.
pub const IMU_NAME: &str = "balbot-sim-imu";

#[derive(Debug, Parser)]
#[command(
    name = "balbot-odrive-sim",
    version,
    about = "a simulated robot on two simulated ODrives, over slcan on a pty"
)]
struct Args {
    /// Built-in scenario name or TOML file: the robot and its initial state.
    scenario: String,
    /// Where to put a symlink to the pty the adapter opens.
    #[arg(long)]
    link: PathBuf,
    /// The directory of the fake IIO tree.
    #[arg(long)]
    iio_root: PathBuf,
    /// Serve IIO's buffered interface too, its character device a FIFO in
    /// this directory (the adapter's `[imu.buffer] dev_root`).
    #[arg(long)]
    iio_dev: Option<PathBuf>,
    #[arg(long, default_value_t = 1_000_000)]
    bitrate: u32,
    #[arg(long, default_value = "0.6")]
    firmware: String,
    /// Right and left node ids.
    #[arg(long, default_value_t = 0)]
    right_node: u8,
    #[arg(long, default_value_t = 1)]
    left_node: u8,
    /// The axes' watchdog [ms] (0: none). 50 here: a loop that is not
    /// real-time on a busy machine can stall 20 ms; on a robot, set it near
    /// a few periods (docs/odrive.md).
    #[arg(long, default_value_t = 50)]
    watchdog_ms: u64,
    /// Cyclic encoder estimates [ms].
    #[arg(long, default_value_t = 1)]
    encoder_ms: u64,
    /// Heartbeats [ms] (ODrive's `heartbeat_rate_ms`; 10 here, so arming is
    /// confirmed within a few ticks).
    #[arg(long, default_value_t = 10)]
    heartbeat_ms: u64,
    /// Write the simulated robot's trajectory here at the end (CSV).
    #[arg(long)]
    trajectory: Option<PathBuf>,
    /// Write what the bus carried here at the end (TOML: frames, busy
    /// time, longest wait; `balbot bench`'s bus budget reads it).
    #[arg(long)]
    summary: Option<PathBuf>,
    /// Inject a fault: `axis-error@S` (the right axis disarms in error),
    /// `cut@S` (the left axis off the bus), `close-link@S` (the dongle
    /// unplugged); S seconds after the drives were armed. Repeatable.
    #[arg(long)]
    fault: Vec<balbot_odrive_sim::serve::Fault>,
}

fn main() -> std::process::ExitCode {
    balbot_runtime::say::guard_std_streams();
    match run(Args::parse()) {
        Ok(()) => std::process::ExitCode::SUCCESS,
        Err(e) => {
            balbot_runtime::tell!("balbot-odrive-sim: error: {e:#}");
            balbot_wire::exit::Exit::BadInput.into()
        }
    }
}

fn run(args: Args) -> Result<()> {
    let scenario = Scenario::load(&args.scenario)?;
    let firmware = match args.firmware.as_str() {
        "0.5" => Firmware::V05,
        "0.6" => Firmware::V06,
        other => anyhow::bail!("--firmware {other}: 0.5 or 0.6"),
    };
    let code = slcan::bitrate_code(args.bitrate)
        .with_context(|| format!("--bitrate {}: slcan sets only {:?}", args.bitrate, slcan::BITRATES_BPS))?;
    let stop = balbot_runtime::realtime::termination_flag().context("installing signal handlers")?;
    let pty = Pty::open().context("opening a pseudo-terminal")?;
    let _ = std::fs::remove_file(&args.link);
    std::os::unix::fs::symlink(&pty.path, &args.link).with_context(|| format!("--link {}", args.link.display()))?;
    let mut imu =
        FakeIio::create(&args.iio_root, IMU_NAME).with_context(|| format!("--iio-root {}", args.iio_root.display()))?;
    if let Some(dev) = &args.iio_dev {
        imu = imu.with_buffer(dev).with_context(|| format!("--iio-dev {}", dev.display()))?;
    }
    let robot = scenario.robot;
    let peak = robot.drive.and_then(|d| d.max_torque_nm).unwrap_or(10.0);
    let cfg = RigConfig {
        firmware,
        bitrate_bps: args.bitrate,
        nodes: [args.right_node, args.left_node],
        directions: [1, -1],
        gear_ratio: 1.0,
        torque_constant_nm_per_a: 0.083,
        torque_limit_nm: peak,
        watchdog_timeout_ns: args.watchdog_ms * 1_000_000,
        heartbeat_period_ns: args.heartbeat_ms * 1_000_000,
        encoder_period_ns: args.encoder_ms * 1_000_000,
    };
    let mut rig = Rig::new(cfg, Simulator::for_scenario(&scenario), monotonic_ns());
    imu.write(&rig.imu())?;
    let mut dongle = Dongle::new(pty.master_fd(), code);
    balbot_runtime::tell!(
        "balbot-odrive-sim: {} on {} ({} bit/s), IMU `{IMU_NAME}` under {}",
        scenario.spec.name,
        args.link.display(),
        args.bitrate,
        args.iio_root.display()
    );
    if serve(&mut rig, &mut dongle, &imu, &stop, &args.fault)? == Served::LinkClosed {
        drop(pty);
        balbot_runtime::tell!("balbot-odrive-sim: the serial link is closed (the dongle unplugged)");
        run_detached(&mut rig, &imu, &stop)?;
    }
    let stats = dongle.stats;
    let mut summary = BusSummary::of(args.bitrate, &stats);
    summary.robot = RobotSummary::of(&rig.rows, stats.physics_steps, rig.max_abs_alpha_rad);
    balbot_runtime::tell!(
        "balbot-odrive-sim: {} frames from the host, {} to it, {} refused; {} physics steps; bus busy {:.1} ms \
         ({:.1} % of the time driven), longest wait for the bus {:.0} us, {} frames dropped",
        stats.frames_from_host,
        stats.frames_to_host,
        stats.refused,
        stats.physics_steps,
        summary.busy_ns as f64 / 1e6,
        summary.load() * 100.0,
        summary.max_wait_ns as f64 / 1e3,
        summary.dropped
    );
    if let Some(path) = &args.summary {
        std::fs::write(path, toml::to_string(&summary)?).with_context(|| format!("writing {}", path.display()))?;
    }
    let s = rig.state();
    balbot_runtime::tell!(
        "balbot-odrive-sim: the robot: max |alpha| {:.4} rad, final alpha {:.4} rad, x {:.3} m, y {:.3} m",
        rig.max_abs_alpha_rad,
        s.alpha(),
        s.q[0],
        s.q[1]
    );
    if let Some(path) = &args.trajectory {
        balbot_files::trajectory::write_csv(path, &rig.rows).with_context(|| format!("writing {}", path.display()))?;
    }
    let _ = std::fs::remove_file(&args.link);
    Ok(())
}
