//! Two ODrive axes and an IMU as a balbot plant backend. Configure: the
//! bus opened, both axes heard from (heartbeat) and refused if either
//! reports an error — the adapter never arms a drive in error — then set
//! to torque control. Activate: both axes into closed-loop control,
//! confirmed by their heartbeats. Each tick: the frames the bus delivered
//! taken without waiting (encoder estimates arrive cyclically, at the
//! drives' own rate), the IMU read, tilt estimated, pose integrated; the
//! torque sent to both axes as `Set_Input_Torque`, which also feeds each
//! axis's watchdog. A lost heartbeat, an axis error, stale encoders or a
//! failed bus put the drives' fault in `drive_status` and the torque to
//! zero, with a message; only `deactivate` (or a restart) arms them again.

use crate::cansimple::{self, axis_state, cmd, Firmware, FromAxis, Message};
use crate::config::{AdapterConfig, AxisConfig};
use crate::fault::FaultCause;
use crate::iio::{ImuSample, ImuSource};
use crate::transport::CanTransport;
use balbot_hardware::nalgebra::Vector2;
use balbot_hardware::{Applied, Backend, BackendError, RobotState};
use balbot_model::state::q_index;
use balbot_model::RobotParams;
use balbot_plant::estimator::{EstimatorConfig, ImuReading, TiltEstimator};
use balbot_wire::clock::monotonic_ns;
use balbot_wire::drive_status;
use std::f64::consts::TAU;

const NAME: &str = "odrive";
/// How long configure and activate wait for the drives [ns].
const HANDSHAKE_NS: u64 = 1_000_000_000;
/// Encoder estimates older than this are stale [ns]: fifty 1 kHz frames
/// missed, no longer a busy bus or a late wake-up but a lost encoder.
pub const STALE_ENCODER_NS: u64 = 50_000_000;
/// A dongle that refuses more frames than this within [`SATURATION_WINDOW_NS`]
/// sits on a saturated bus: commands are being lost, not delayed.
const SATURATION_REFUSALS: u32 = 10;
const SATURATION_WINDOW_NS: u64 = 100_000_000;
/// IMU noise figures for the estimator's gains (an MPU-6050's datasheet class).
const GYRO_NOISE_RAD_S: f64 = 0.0017;
const ACCEL_NOISE_M_S2: f64 = 0.04;
/// Encoder resolution assumed for the estimator [counts per motor turn].
const ENCODER_CPR: f64 = 8192.0;

/// What the adapter knows of one axis.
#[derive(Debug, Clone, Copy, Default)]
struct Axis {
    node: u8,
    direction: f64,
    heartbeat_ns: Option<u64>,
    axis_error: u32,
    state: u8,
    encoder_ns: Option<u64>,
    pos_turns: f64,
    vel_turns_s: f64,
    iq_measured_a: Option<f64>,
}

impl Axis {
    fn of(cfg: AxisConfig) -> Self {
        Self { node: cfg.node_id, direction: f64::from(cfg.direction), ..Self::default() }
    }
}

/// Why the drives are in fault (the first cause is kept, and told).
#[derive(Debug, Clone)]
pub struct Fault {
    pub status: u32,
    pub cause: FaultCause,
}

/// The backend.
pub struct OdriveBackend<T: CanTransport, I: ImuSource> {
    cfg: AdapterConfig,
    robot: RobotParams,
    bus: T,
    imu: I,
    axes: [Axis; 2],
    period_ns: u64,
    estimator: Option<TiltEstimator>,
    active: bool,
    fault: Option<Fault>,
    /// Pose by odometry and the wheel angles it last integrated.
    pose: (f64, f64, f64),
    last_phi: Option<[f64; 2]>,
    last_applied: Applied,
    /// Frames the dongle refused in the current window, and when it began.
    refusals: (u32, u64),
    /// Tells each fault off the loop (started by `configure`).
    fault_log: Option<balbot_runtime::sink::RecordSink<FaultCause>>,
}

fn err(reason: String) -> BackendError {
    BackendError::failed(NAME, reason)
}

impl<T: CanTransport, I: ImuSource> OdriveBackend<T, I> {
    pub fn new(cfg: AdapterConfig, robot: RobotParams, bus: T, imu: I) -> Self {
        let axes = [Axis::of(cfg.odrive.right), Axis::of(cfg.odrive.left)];
        Self {
            cfg,
            robot,
            bus,
            imu,
            axes,
            period_ns: 0,
            estimator: None,
            active: false,
            fault: None,
            pose: (0.0, 0.0, 0.0),
            last_phi: None,
            last_applied: Applied::default(),
            refusals: (0, 0),
            fault_log: None,
        }
    }

    /// The fault the drives are in, if any.
    /// The bus this backend speaks on (its counters; a test's stand-in drives).
    pub fn transport(&self) -> &T {
        &self.bus
    }

    pub fn transport_mut(&mut self) -> &mut T {
        &mut self.bus
    }

    pub fn fault(&self) -> Option<&Fault> {
        self.fault.as_ref()
    }

    fn firmware(&self) -> Firmware {
        self.cfg.odrive.firmware
    }

    /// The drives are in fault from now on: the first cause is kept and
    /// handed to the reporter thread (no allocation, no write here).
    fn trip(&mut self, status: u32, cause: FaultCause) {
        if self.fault.is_none() {
            if let Some(log) = &mut self.fault_log {
                log.push(cause.clone());
            }
            self.fault = Some(Fault { status: status | drive_status::FAULT, cause });
        }
    }

    /// One frame from the bus, into what the adapter knows.
    fn take(&mut self, frame: &crate::frame::CanFrame, now_ns: u64) {
        let Some(FromAxis { node, message }) = cansimple::decode(frame, self.firmware()) else { return };
        let Some(axis) = self.axes.iter_mut().find(|a| a.node == node) else { return };
        match message {
            Message::Heartbeat { axis_error, axis_state, .. } => {
                axis.heartbeat_ns = Some(now_ns);
                (axis.axis_error, axis.state) = (axis_error, axis_state);
            }
            Message::EncoderEstimates { pos_turns, vel_turns_s } => {
                axis.encoder_ns = Some(now_ns);
                (axis.pos_turns, axis.vel_turns_s) = (f64::from(pos_turns), f64::from(vel_turns_s));
            }
            Message::Iq { measured_a, .. } => axis.iq_measured_a = Some(f64::from(measured_a)),
            Message::Error { .. } => {}
        }
    }

    /// Every frame the bus has by `deadline_ns`.
    fn drain(&mut self, deadline_ns: u64) -> Result<(), crate::transport::TransportError> {
        while let Some(frame) = self.bus.recv(deadline_ns)? {
            self.take(&frame, monotonic_ns());
        }
        Ok(())
    }

    /// Listen until `done` holds for both axes, or fail naming who did not
    /// answer. An armed axis is fed a zero torque meanwhile, every 10 ms:
    /// its watchdog must not trip while the adapter waits for its heartbeat.
    fn await_axes(&mut self, what: &str, done: impl Fn(&Axis) -> bool) -> Result<(), BackendError> {
        let deadline = monotonic_ns() + HANDSHAKE_NS;
        while !self.axes.iter().all(&done) {
            if monotonic_ns() >= deadline {
                let missing: Vec<String> = self.axes.iter().filter(|a| !done(a)).map(|a| a.node.to_string()).collect();
                return Err(err(format!(
                    "ODrive node(s) {} did not {what} within {} ms on {} (node_id, bitrate, wiring, termination?)",
                    missing.join(", "),
                    HANDSHAKE_NS / 1_000_000,
                    self.bus.device()
                )));
            }
            let step = (monotonic_ns() + 10_000_000).min(deadline);
            while let Some(frame) =
                self.bus.recv(step).map_err(|e| BackendError::device(NAME, "receiving from the CAN bus", e))?
            {
                self.take(&frame, monotonic_ns());
                if self.axes.iter().all(&done) {
                    return Ok(());
                }
            }
            self.send_all(|n| cansimple::set_input_torque(n, 0.0))
                .map_err(|e| BackendError::device(NAME, "zeroing the torque", e))?;
        }
        Ok(())
    }

    fn send_all(
        &mut self,
        make: impl Fn(u8) -> crate::frame::CanFrame,
    ) -> Result<(), crate::transport::TransportError> {
        for i in 0..2 {
            let frame = make(self.axes[i].node);
            self.bus.send(&frame)?;
        }
        Ok(())
    }

    /// The checks of one tick: a saturated bus, heartbeats, axis errors,
    /// encoders, armed state.
    fn watch(&mut self, now_ns: u64) {
        let refused = self.bus.take_refusals();
        let (count, since) = &mut self.refusals;
        if now_ns.saturating_sub(*since) > SATURATION_WINDOW_NS {
            (*count, *since) = (0, now_ns);
        }
        *count += refused;
        if *count > SATURATION_REFUSALS {
            let n = *count;
            let cause = FaultCause::Saturated {
                device: self.bus.device(),
                refused: n,
                window_ms: SATURATION_WINDOW_NS / 1_000_000,
            };
            self.trip(drive_status::FAULT, cause);
        }
        let hb_timeout = self.cfg.odrive.heartbeat_timeout_ms * 1_000_000;
        let stale = STALE_ENCODER_NS;
        for i in 0..2 {
            let a = self.axes[i];
            if a.heartbeat_ns.is_none_or(|t| now_ns.saturating_sub(t) > hb_timeout) {
                self.trip(0, FaultCause::NoHeartbeat { node: a.node, timeout_ms: hb_timeout / 1_000_000 });
            } else if a.axis_error != 0 {
                let watchdog = a.axis_error & cansimple::watchdog_error(self.firmware()) != 0;
                self.trip(0, FaultCause::AxisError { node: a.node, error: a.axis_error, watchdog });
            } else if self.active && a.state != axis_state::CLOSED_LOOP_CONTROL {
                self.trip(0, FaultCause::LeftClosedLoop { node: a.node, state: a.state });
            } else if a.encoder_ns.is_none_or(|t| now_ns.saturating_sub(t) > stale) {
                let cause = FaultCause::NoEncoder { node: a.node, stale_ms: STALE_ENCODER_NS / 1_000_000 };
                self.trip(drive_status::ENCODER_ERROR, cause);
            }
        }
    }

    /// Wheel angle and speed (absolute: the encoder measures the wheel
    /// against the body, so the body's pitch is added) [rad, rad/s].
    fn wheel(&self, i: usize, alpha: f64, alpha_dot: f64) -> (f64, f64) {
        let a = &self.axes[i];
        let per_turn = a.direction * TAU / self.cfg.odrive.gear_ratio;
        (a.pos_turns * per_turn + alpha, a.vel_turns_s * per_turn + alpha_dot)
    }
}

impl<T: CanTransport, I: ImuSource> Backend for OdriveBackend<T, I> {
    fn name(&self) -> &'static str {
        NAME
    }

    fn configure(&mut self, period_ns: u64) -> Result<(), BackendError> {
        self.period_ns = period_ns;
        if self.fault_log.is_none() {
            let log = crate::fault::reporter().map_err(|e| err(format!("starting the fault reporter: {e}")))?;
            self.fault_log = Some(log);
        }
        self.await_axes("send a heartbeat", |a| a.heartbeat_ns.is_some())?;
        if let Some(a) = self.axes.iter().find(|a| a.axis_error != 0) {
            return Err(err(format!(
                "ODrive node {} reports axis error {:#x}: clear it (and its cause) before arming; balbot-odrive arms no drive in error",
                a.node, a.axis_error
            )));
        }
        let bus = |e: crate::transport::TransportError| BackendError::device(NAME, "setting the drives up", e);
        self.send_all(cansimple::set_torque_mode).map_err(bus)?;
        self.send_all(|n| cansimple::set_input_torque(n, 0.0)).map_err(bus)?;
        self.await_axes("send encoder estimates", |a| a.encoder_ns.is_some())?;
        // The motors' encoders turn with the body: the filter takes their
        // reading against it as it is.
        let cfg = EstimatorConfig {
            period_s: period_ns as f64 * 1e-9,
            g_m_s2: self.robot.g_m_s2,
            gyro_noise_rad_s: GYRO_NOISE_RAD_S,
            accel_noise_m_s2: ACCEL_NOISE_M_S2,
            encoder_step_m: self.robot.r_m * TAU / (ENCODER_CPR * self.cfg.odrive.gear_ratio),
        };
        self.estimator = Some(TiltEstimator::against_body(cfg, self.robot.r_m));
        Ok(())
    }

    fn activate(&mut self) -> Result<(), BackendError> {
        let bus = |e: crate::transport::TransportError| BackendError::device(NAME, "arming the drives", e);
        self.send_all(|n| cansimple::set_axis_state(n, axis_state::CLOSED_LOOP_CONTROL)).map_err(bus)?;
        self.await_axes("enter closed-loop control", |a| {
            a.state == axis_state::CLOSED_LOOP_CONTROL && a.heartbeat_ns.is_some()
        })
        .map_err(|e| {
            let errors: Vec<String> = self
                .axes
                .iter()
                .filter(|a| a.axis_error != 0)
                .map(|a| format!("node {}: {:#x}", a.node, a.axis_error))
                .collect();
            if errors.is_empty() {
                e
            } else {
                BackendError::device(NAME, format!("axis errors {}", errors.join(", ")), e)
            }
        })?;
        self.active = true;
        Ok(())
    }

    fn read(&mut self, _tick: u64) -> Result<RobotState, BackendError> {
        let now = monotonic_ns();
        if let Err(e) = self.drain(now) {
            self.trip(drive_status::FAULT, FaultCause::Bus(e));
        }
        self.watch(monotonic_ns());
        let sample = match self.imu.read() {
            Ok(s) => s,
            Err(e) => {
                self.trip(drive_status::FAULT, FaultCause::Imu(e));
                ImuSample::default()
            }
        };
        let imu = ImuReading {
            gyro_rad_s: sample.gyro_pitch_rad_s,
            accel_x_m_s2: sample.accel_forward_m_s2,
            accel_z_m_s2: sample.accel_up_m_s2,
        };
        // The encoders read the wheels against the body, ψ = φ − α: the
        // filter measures r (ψ1 + ψ2) / 2 = p − r α.
        let (psi_r, _) = self.wheel(0, 0.0, 0.0);
        let (psi_l, _) = self.wheel(1, 0.0, 0.0);
        let r = self.robot.r_m;
        let estimate = self
            .estimator
            .as_mut()
            .ok_or_else(|| err("read before configure".into()))?
            .update(r * (psi_r + psi_l) / 2.0, &imu);
        let (phi1, eta1) = self.wheel(0, estimate.alpha_rad, estimate.alpha_dot_rad_s);
        let (phi2, eta2) = self.wheel(1, estimate.alpha_rad, estimate.alpha_dot_rad_s);
        // Odometry: forward r(Δφ1+Δφ2)/2 along the heading, yaw r(Δφ1−Δφ2)/(2b).
        if let Some([p1, p2]) = self.last_phi {
            let (d1, d2) = (phi1 - p1, phi2 - p2);
            let (x, y, theta) = self.pose;
            let ds = r * (d1 + d2) / 2.0;
            let mid = theta + r * (d1 - d2) / (4.0 * self.robot.b_m);
            self.pose = (x + ds * mid.cos(), y + ds * mid.sin(), theta + r * (d1 - d2) / (2.0 * self.robot.b_m));
        }
        self.last_phi = Some([phi1, phi2]);
        let mut s = RobotState::default();
        s.q[q_index::X] = self.pose.0;
        s.q[q_index::Y] = self.pose.1;
        s.q[q_index::THETA] = self.pose.2;
        s.q[q_index::PHI1] = phi1;
        s.q[q_index::PHI2] = phi2;
        s.q[q_index::ALPHA] = estimate.alpha_rad;
        s.eta = Vector2::new(eta1, eta2);
        s.alpha_dot = estimate.alpha_dot_rad_s;
        Ok(s)
    }

    fn write(&mut self, tau_nm: &Vector2<f64>) -> Result<Applied, BackendError> {
        let gear = self.cfg.odrive.gear_ratio;
        let limit = self.robot.drive.and_then(|d| d.max_torque_nm).unwrap_or(f64::INFINITY);
        let faulted = self.fault.is_some() || !self.active;
        let mut applied = Applied::default();
        for i in 0..2 {
            let wanted = tau_nm[i];
            let wheel_nm = if faulted { 0.0 } else { wanted.clamp(-limit, limit) };
            applied.saturated |= wheel_nm != wanted && !faulted;
            let motor_nm = self.axes[i].direction * wheel_nm / gear;
            let node = self.axes[i].node;
            if let Err(e) = self.bus.send(&cansimple::set_input_torque(node, motor_nm as f32)) {
                self.trip(drive_status::FAULT, FaultCause::Bus(e));
            }
            // Delivered: the measured current where asked for, else what was sent.
            let kt = self.cfg.odrive.torque_constant_nm_per_a;
            // (The measurement is an f32 on the wire: rounding must not report
            // more than the peak the command was clamped to.)
            applied.tau_nm[i] = match (self.cfg.odrive.request_iq, self.axes[i].iq_measured_a) {
                (true, Some(iq)) if !faulted => (self.axes[i].direction * iq * kt * gear).clamp(-limit, limit),
                _ => wheel_nm,
            };
            if self.cfg.odrive.request_iq {
                let _ = self.bus.send(&cansimple::request(node, cmd::GET_IQ));
            }
        }
        self.last_applied = applied;
        Ok(applied)
    }

    fn deactivate(&mut self) {
        let _ = self.send_all(|n| cansimple::set_input_torque(n, 0.0));
        let _ = self.send_all(|n| cansimple::set_axis_state(n, axis_state::IDLE));
        self.active = false;
        // Every fault told before the process goes.
        if let Some(mut log) = self.fault_log.take() {
            log.finish();
        }
    }

    fn drive_status(&self) -> u32 {
        self.fault.as_ref().map_or(0, |f| f.status)
    }
}
