//! # A hardware adapter template: copy this file to drive your own robot.
//!
//! A hardware adapter takes the simulator's place: the same services, the
//! same wire types, the same loop (clock, watchdog, histograms, records) —
//! only the [`Backend`] differs. The controller does not change at all.
//!
//! This template runs here without hardware: its "device" is a loopback
//! that answers like a real drive and IMU would (raw encoder counts, a raw
//! gyro in degrees per second and accelerometer in g, motor current
//! setpoints in amperes), backed by the simulator. The pitch the wire
//! carries comes from balbot's [`TiltEstimator`] fed with the gyro, the
//! accelerometer and the encoders — keep it when your IMU gives raw
//! readings; skip it if your IMU chip reports an attitude. Replace [`LoopbackDevice`] with your driver (ODrive, moteus,
//! VESC over CAN/USB/UART; your IMU over SPI/I²C) and keep the rest.
//!
//! Start-up and shut-down order, enforced by the shared loop:
//! 1. `configure` — open the devices, check the period; drives stay disabled.
//! 2. the loop waits until a controller is connected;
//! 3. `activate` — enable the drives; torque is zero until the first valid
//!    command, and the watchdog arms only then;
//! 4. every tick: `read` (encoders, IMU) → publish → controller answers →
//!    `write` (current setpoints);
//! 5. `deactivate` — zero current and disable, on every exit path
//!    (end of run, SIGINT/SIGTERM, error).
//!
//! An example (a starting point, not a shipped binary):
//! `cargo build --release --example adapter_template`. Check it before it
//! touches a robot:
//! `balbot check-plant -- target/release/examples/adapter_template balance-body --duration 30`

use anyhow::Result;
use balbot_files::CsvRecorder;
use balbot_hardware::{Backend, BackendError};
use balbot_model::state::q_index;
use balbot_model::{RobotState, Scenario};
use balbot_plant::estimator::{EstimatorConfig, ImuReading, TiltEstimator};
use balbot_plant::{app, Applied};
use balbot_simulator::Simulator;
use nalgebra::Vector2;
use std::f64::consts::PI;

/// Encoder resolution of the loopback wheels [counts/rev].
const ENCODER_CPR: f64 = 4096.0;
/// Motor torque constant × gear ratio at the wheel [N·m/A].
const TORQUE_CONSTANT_NM_PER_A: f64 = 0.05;
/// The drives' current limit [A]; the adapter clamps before sending.
const MAX_CURRENT_A: f64 = 20.0;
/// Standard gravity: the accelerometer's unit [m/s² per g].
const G_M_S2: f64 = 9.80665;
/// The IMU's datasheet noise per sample: gyro [°/s], accelerometer [g].
const GYRO_NOISE_DEG_S: f64 = 0.3;
const ACCEL_NOISE_G: f64 = 0.005;

/// What a real driver hands back: raw device units.
struct RawReading {
    encoder_counts: [i64; 2],
    /// Encoder speed as the drive reports it [counts/s].
    encoder_speed_cps: [f64; 2],
    gyro_pitch_deg_s: f64,
    /// Specific force along the body's forward and up axes [g].
    accel_g: [f64; 2],
}

/// The stand-in for your drives and IMU. Replace this.
struct LoopbackDevice {
    sim: Simulator,
    enabled: bool,
    last_torque: Vector2<f64>,
}

impl LoopbackDevice {
    fn open(sim: Simulator) -> Result<Self, BackendError> {
        Ok(Self { sim, enabled: false, last_torque: Vector2::zeros() })
    }

    fn enable(&mut self, on: bool) {
        self.enabled = on;
    }

    /// A real device's time runs by itself; the stand-in's simulator must be
    /// brought to the tick the loop asks about (ticks skip after an overrun).
    fn catch_up(&mut self, tick: u64) {
        while self.sim.tick() < tick {
            self.sim.step(&self.last_torque);
        }
    }

    fn read_raw(&mut self) -> RawReading {
        let s = self.sim.measure();
        let imu = self.sim.ideal_imu();
        let counts = |phi: f64| (phi / (2.0 * PI) * ENCODER_CPR).round() as i64;
        RawReading {
            encoder_counts: [counts(s.q[q_index::PHI1]), counts(s.q[q_index::PHI2])],
            encoder_speed_cps: [s.eta[0] / (2.0 * PI) * ENCODER_CPR, s.eta[1] / (2.0 * PI) * ENCODER_CPR],
            gyro_pitch_deg_s: imu.gyro_rad_s.to_degrees(),
            accel_g: [imu.accel_x_m_s2 / G_M_S2, imu.accel_z_m_s2 / G_M_S2],
        }
    }

    /// Send current setpoints [A]; the device integrates one period.
    fn write_current(&mut self, amps: [f64; 2]) -> Applied {
        self.last_torque =
            if self.enabled { Vector2::new(amps[0], amps[1]) * TORQUE_CONSTANT_NM_PER_A } else { Vector2::zeros() };
        self.sim.step(&self.last_torque)
    }

    /// Pose from odometry; a real adapter integrates the wheel angles.
    fn odometry(&self) -> (f64, f64, f64) {
        let q = &self.sim.state().q;
        (q[q_index::X], q[q_index::Y], q[q_index::THETA])
    }
}

/// The backend: unit conversions between the device and balbot's SI state.
struct AdapterBackend {
    device: Option<LoopbackDevice>,
    sim: Option<Simulator>,
    /// Wheel radius [m]: encoder counts to distance for the estimator.
    wheel_radius_m: f64,
    estimator: Option<TiltEstimator>,
}

impl AdapterBackend {
    fn device(&mut self) -> Result<&mut LoopbackDevice, BackendError> {
        self.device.as_mut().ok_or(BackendError::failed("adapter-template", "not configured"))
    }
}

impl Backend for AdapterBackend {
    fn name(&self) -> &'static str {
        "adapter-template"
    }

    fn configure(&mut self, period_ns: u64) -> Result<(), BackendError> {
        let sim = self.sim.take().ok_or(BackendError::failed("adapter-template", "configured twice"))?;
        if sim.period_ns() != period_ns {
            return Err(BackendError::failed("adapter-template", "device period mismatch"));
        }
        let mut device = LoopbackDevice::open(sim)?;
        device.enable(false); // drives stay off until the controller answers
        self.device = Some(device);
        self.estimator = Some(TiltEstimator::new(EstimatorConfig {
            period_s: period_ns as f64 * 1e-9,
            g_m_s2: G_M_S2,
            gyro_noise_rad_s: GYRO_NOISE_DEG_S.to_radians(),
            accel_noise_m_s2: ACCEL_NOISE_G * G_M_S2,
            encoder_step_m: self.wheel_radius_m * 2.0 * PI / ENCODER_CPR,
        }));
        Ok(())
    }

    fn activate(&mut self) -> Result<(), BackendError> {
        self.device()?.enable(true);
        Ok(())
    }

    fn read(&mut self, tick: u64) -> Result<RobotState, BackendError> {
        let device = self.device()?;
        device.catch_up(tick);
        let raw = device.read_raw();
        let (x, y, theta) = device.odometry();
        let rad = |counts: f64| counts / ENCODER_CPR * 2.0 * PI;
        let mut s = RobotState::default();
        s.q[q_index::X] = x;
        s.q[q_index::Y] = y;
        s.q[q_index::THETA] = theta;
        s.q[q_index::PHI1] = rad(raw.encoder_counts[0] as f64);
        s.q[q_index::PHI2] = rad(raw.encoder_counts[1] as f64);
        s.eta = Vector2::new(rad(raw.encoder_speed_cps[0]), rad(raw.encoder_speed_cps[1]));
        // Pitch from the raw IMU, the body's own acceleration taken out
        // with the encoders' distance.
        let distance_m = self.wheel_radius_m * (s.q[q_index::PHI1] + s.q[q_index::PHI2]) / 2.0;
        let imu = ImuReading {
            gyro_rad_s: raw.gyro_pitch_deg_s.to_radians(),
            accel_x_m_s2: raw.accel_g[0] * G_M_S2,
            accel_z_m_s2: raw.accel_g[1] * G_M_S2,
        };
        let estimator = self.estimator.as_mut().ok_or(BackendError::failed("adapter-template", "not configured"))?;
        let tilt = estimator.update(distance_m, &imu);
        s.q[q_index::ALPHA] = tilt.alpha_rad;
        s.alpha_dot = tilt.alpha_dot_rad_s;
        Ok(s)
    }

    fn write(&mut self, tau_nm: &Vector2<f64>) -> Result<Applied, BackendError> {
        // N·m at the wheel → A at the motor, clamped to the drive's limit.
        let amps = [0, 1].map(|i| (tau_nm[i] / TORQUE_CONSTANT_NM_PER_A).clamp(-MAX_CURRENT_A, MAX_CURRENT_A));
        let mut applied = self.device()?.write_current(amps);
        applied.saturated |= amps.iter().any(|a| a.abs() >= MAX_CURRENT_A);
        Ok(applied)
    }

    fn deactivate(&mut self) {
        if let Some(device) = self.device.as_mut() {
            device.write_current([0.0, 0.0]);
            device.enable(false);
        }
    }
}

fn main() -> std::process::ExitCode {
    app::main_with("adapter_template", &CsvRecorder, |scenario: &Scenario| {
        Ok(AdapterBackend {
            device: None,
            sim: Some(Simulator::for_scenario(scenario)),
            wheel_radius_m: scenario.robot.r_m,
            estimator: None,
        })
    })
}
