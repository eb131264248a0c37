//! `balbot-odrive`: two ODrive axes over CAN and an IIO IMU as a balbot
//! plant — every option of `balbot-plant`, plus `--config` (the bus, the
//! axes, the IMU; see docs/odrive.md).
//!
//! ```sh
//! balbot-odrive balance-body --config /etc/balbot/odrive.toml --duration 0
//! ```

use anyhow::{Context, Result};
use balbot_odrive::backend::OdriveBackend;
use balbot_odrive::config::{AdapterConfig, TransportKind};
use balbot_odrive::iio::open_imu;
use balbot_odrive::transport::{CanTransport, SlcanSerial, SocketCan};
use balbot_plant::cli::PlantArgs;
use balbot_plant::{app, LogRecorder};
use clap::Parser;
use std::path::PathBuf;

#[derive(Debug, Parser)]
#[command(name = "balbot-odrive", version, about = "balbot's plant for two ODrive axes over CAN (CANSimple)")]
struct Args {
    #[command(flatten)]
    plant: PlantArgs,
    /// The adapter's configuration: [bus], [odrive] with both axes, [imu].
    #[arg(long)]
    config: PathBuf,
}

fn main() -> std::process::ExitCode {
    balbot_runtime::say::guard_std_streams();
    let args = Args::parse();
    match run(args) {
        Ok(()) => std::process::ExitCode::SUCCESS,
        Err(e) => {
            balbot_runtime::tell!("balbot-odrive: error: {e:#}");
            app::exit_code(&e).into()
        }
    }
}

fn run(args: Args) -> Result<()> {
    let cfg = AdapterConfig::load(&args.config)?;
    app::run("balbot-odrive", args.plant, &LogRecorder, |scenario| {
        let bus: Box<dyn CanTransport> = match cfg.bus.transport {
            TransportKind::Slcan => Box::new(SlcanSerial::open(&cfg.serial_device(), cfg.bus.bitrate_bps)?),
            TransportKind::Socketcan => Box::new(SocketCan::open(&cfg.bus.device)?),
        };
        let imu = open_imu(&cfg.imu).with_context(|| format!("{}: [imu]", args.config.display()))?;
        Ok(OdriveBackend::new(cfg.clone(), scenario.robot, bus, imu))
    })
}
