//! # The smallest plant that keeps balbot's contract: start your adapter here.
//!
//! A loopback device: it reports a robot at rest on a stand (upright, wheels
//! still) and "applies" every torque by handing it straight back as the
//! torque delivered. Everything else a plant owes — the clock, publishing,
//! deadlines, the watchdog and safe mode, clamping to the peak torque,
//! SATURATED, FALLEN, skipped ticks, refusing a second instance, the clean
//! stop — comes from the shared plant shell (`balbot_plant::app`), so
//! this file is only the [`Backend`]: replace `read` and `write` with your
//! device's I/O. The crate depends on balbot-plant alone, the plant runtime
//! with the hardware interface (no simulator, no csv, no rand); its events go to stderr ([`LogRecorder`]). Record a run
//! whole with `balbot record`, or add balbot-files and pass its
//! `CsvRecorder` for the simulator's CSV files.
//!
//! The `adapter_template` example (`examples/`) is the other starting point: a simulated
//! device behind raw units (encoder counts, IMU degrees, motor currents),
//! for the conversions a real driver needs.
//!
//! ```sh
//! balbot check-plant -- target/release/balbot-loopback balance-body --duration 60
//! ```

use balbot_plant::nalgebra::Vector2;
use balbot_plant::{app, Applied, Backend, BackendError, LogRecorder, RobotState};

#[derive(Default)]
struct Loopback {
    enabled: bool,
}

impl Backend for Loopback {
    fn name(&self) -> &'static str {
        "loopback"
    }

    fn configure(&mut self, _period_ns: u64) -> Result<(), BackendError> {
        // Open your devices here; leave the drives disabled.
        Ok(())
    }

    fn activate(&mut self) -> Result<(), BackendError> {
        self.enabled = true;
        Ok(())
    }

    fn read(&mut self, _tick: u64) -> Result<RobotState, BackendError> {
        // Your encoders and IMU, in SI units (docs/wire.md has the signs).
        Ok(RobotState::default())
    }

    fn write(&mut self, tau_nm: &Vector2<f64>) -> Result<Applied, BackendError> {
        // Your drives' setpoints; report what they deliver.
        let tau_nm = if self.enabled { *tau_nm } else { Vector2::zeros() };
        Ok(Applied { tau_nm, saturated: false })
    }

    fn deactivate(&mut self) {
        self.enabled = false;
    }
}

fn main() -> std::process::ExitCode {
    app::main_with("balbot-loopback", &LogRecorder, |_scenario| Ok(Loopback::default()))
}
