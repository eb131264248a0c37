//! A plant that breaks one point of the contract on purpose, for the
//! conformance checker's own tests (`tests/check_plant.rs`): a check that
//! never fails proves nothing. Not a starting point for an adapter — that is
//! `balbot-loopback` or the `adapter_template` example.
//!
//! `faulty_plant FAULT SCENARIO [plant options]`, FAULT one of:
//! - `ignore-torques`: the drives deliver nothing, whatever they are sent;
//! - `silent-clamp`: clamps commands beyond the peak torque itself and never
//!   says SATURATED;
//! - `saturated-sometimes`: clamps commands beyond the peak torque itself
//!   and says SATURATED for only every third of them (a driver that reads
//!   its drive's limit flag from a slower status message);
//! - `stays-when-refused`: a second copy on the same robot does not exit
//!   when its state publisher is refused, it hangs on;
//! - `nan-state`: every 500th state has a NaN wheel speed (a driver that
//!   publishes a failed read as it is).

use anyhow::{bail, Result};
use balbot_hardware::nalgebra::Vector2;
use balbot_hardware::{Backend, BackendError};
use balbot_plant::cli::PlantArgs;
use balbot_plant::process::PlantError;
use balbot_plant::wire::ports::PortError;
use balbot_plant::{app, Applied, RobotState};
use clap::Parser;

#[derive(Clone, Copy, PartialEq)]
enum Fault {
    IgnoreTorques,
    SilentClamp,
    SaturatedSometimes,
    StaysWhenRefused,
    NanState,
}

struct Faulty {
    fault: Fault,
    /// `silent-clamp`, `saturated-sometimes`: the drive's own limit [N·m].
    limit_nm: f64,
    /// `saturated-sometimes`: clamped commands so far.
    clamped: u64,
}

impl Backend for Faulty {
    fn name(&self) -> &'static str {
        "faulty"
    }
    fn configure(&mut self, _period_ns: u64) -> Result<(), BackendError> {
        Ok(())
    }
    fn activate(&mut self) -> Result<(), BackendError> {
        Ok(())
    }
    fn read(&mut self, tick: u64) -> Result<RobotState, BackendError> {
        let mut s = RobotState::default();
        if self.fault == Fault::NanState && tick % 500 == 499 {
            s.eta[0] = f64::NAN;
        }
        Ok(s)
    }
    fn write(&mut self, tau_nm: &Vector2<f64>) -> Result<Applied, BackendError> {
        let tau_nm = match self.fault {
            Fault::IgnoreTorques => Vector2::zeros(),
            Fault::SilentClamp | Fault::SaturatedSometimes => tau_nm.map(|t| t.clamp(-self.limit_nm, self.limit_nm)),
            Fault::StaysWhenRefused | Fault::NanState => *tau_nm,
        };
        let mut saturated = false;
        if self.fault == Fault::SaturatedSometimes && tau_nm.iter().any(|t| t.abs() >= self.limit_nm) {
            self.clamped += 1;
            saturated = self.clamped % 3 == 1;
        }
        Ok(Applied { tau_nm, saturated })
    }
    fn deactivate(&mut self) {}
}

fn run() -> Result<()> {
    let mut argv: Vec<String> = std::env::args().collect();
    if argv.len() < 2 {
        bail!("usage: faulty_plant ignore-torques|silent-clamp|saturated-sometimes|stays-when-refused|nan-state SCENARIO [plant options]");
    }
    let fault = match argv.remove(1).as_str() {
        "ignore-torques" => Fault::IgnoreTorques,
        "silent-clamp" => Fault::SilentClamp,
        "saturated-sometimes" => Fault::SaturatedSometimes,
        "stays-when-refused" => Fault::StaysWhenRefused,
        "nan-state" => Fault::NanState,
        other => bail!("unknown fault `{other}`"),
    };
    let args = PlantArgs::parse_from(argv);
    let (scenario, mut cfg) = app::setup(&args)?;
    let limit_nm = cfg.tick.command_limit_nm.unwrap_or(1.0);
    if matches!(fault, Fault::SilentClamp | Fault::SaturatedSometimes) {
        // The loop would clamp and flag it; this plant leaves it to a drive that says nothing.
        cfg.tick.command_limit_nm = None;
    }
    match app::run_with(
        "faulty_plant",
        &args,
        &scenario,
        cfg,
        &balbot_files::CsvRecorder,
        Faulty { fault, limit_nm, clamped: 0 },
    ) {
        Err(e) if fault == Fault::StaysWhenRefused && is_refusal(&e) => loop {
            // Refused, and it does not say so by exiting.
            std::thread::sleep(std::time::Duration::from_secs(1));
        },
        other => other,
    }
}

fn is_refusal(e: &anyhow::Error) -> bool {
    matches!(e.downcast_ref::<PlantError>(), Some(PlantError::Ports(PortError::SecondPlant { .. })))
}

fn main() -> std::process::ExitCode {
    match run() {
        Ok(()) => std::process::ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("faulty_plant: error: {e:#}");
            balbot_wire::exit::Exit::BadInput.into()
        }
    }
}
