//! The simulated rig: balbot's robot physics behind two simulated ODrive
//! axes on one CAN bus with its timing. Pure: the caller hands in the
//! host's frames and the time, and takes the frames for the host. The
//! wheel torque is each axis's motor torque through the gear, with its
//! direction; each encoder reads its motor against the body (the wheel's
//! angle less the body's pitch, through the gear). The robot stands still
//! (held, as on its stand) until both drives are first armed.

use crate::axis::{SimAxis, SimAxisConfig};
use crate::bus::{Side, SimBus};
use balbot_model::nalgebra::Vector2;
use balbot_model::state::q_index;
use balbot_model::RobotState;
use balbot_odrive::cansimple::Firmware;
use balbot_odrive::frame::CanFrame;
use balbot_odrive::iio::ImuSample;
use balbot_simulator::simulator::Simulator;
use std::f64::consts::TAU;

/// How the rig is built (what a real robot's ODrives would be set to).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RigConfig {
    pub firmware: Firmware,
    pub bitrate_bps: u32,
    /// Right and left axes.
    pub nodes: [u8; 2],
    pub directions: [i8; 2],
    /// Motor turns per wheel turn.
    pub gear_ratio: f64,
    pub torque_constant_nm_per_a: f64,
    /// At the motor [N·m].
    pub torque_limit_nm: f64,
    pub watchdog_timeout_ns: u64,
    pub heartbeat_period_ns: u64,
    pub encoder_period_ns: u64,
}

/// The rig.
pub struct Rig {
    cfg: RigConfig,
    sim: Simulator,
    axes: [SimAxis; 2],
    bus: SimBus,
    start_ns: u64,
    /// Physics steps taken.
    steps: u64,
    /// The largest |α| so far [rad].
    pub max_abs_alpha_rad: f64,
    /// The true state after each step, with the torque that led to it
    /// (the run's trajectory: the simulated robot's, not the adapter's
    /// estimate of it).
    pub rows: Vec<balbot_files::TrajectoryRow>,
    /// Each axis's error as last reported by [`Rig::new_errors`].
    reported_errors: [u32; 2],
    /// Axes cut off the bus (an injected fault): they neither hear nor speak.
    cut: [bool; 2],
}

/// The motor fault the simulator injects (`--fault axis-error@S`).
pub const INJECTED_AXIS_ERROR: u32 = 0x200;

/// Answers an axis may give within one bus delivery round.
const ANSWERS: usize = 16;

impl Rig {
    /// The rig at `start_ns`, its robot as `sim` starts it.
    pub fn new(cfg: RigConfig, sim: Simulator, start_ns: u64) -> Self {
        let axis = |i: usize| {
            SimAxis::new(SimAxisConfig {
                node: cfg.nodes[i],
                firmware: cfg.firmware,
                torque_limit_nm: cfg.torque_limit_nm as f32,
                watchdog_timeout_ns: cfg.watchdog_timeout_ns,
                heartbeat_period_ns: cfg.heartbeat_period_ns,
                encoder_period_ns: cfg.encoder_period_ns,
                torque_constant_nm_per_a: cfg.torque_constant_nm_per_a as f32,
            })
        };
        let mut rig = Self {
            cfg,
            sim,
            axes: [axis(0), axis(1)],
            bus: SimBus::new(cfg.bitrate_bps),
            start_ns,
            steps: 0,
            max_abs_alpha_rad: 0.0,
            rows: Vec::new(),
            reported_errors: [0; 2],
            cut: [false; 2],
        };
        rig.update_encoders();
        rig
    }

    /// The host put `frame` on the bus at `now_ns`; false when the bus's
    /// queue had no room (the dongle refuses it).
    pub fn host_frame(&mut self, frame: CanFrame, now_ns: u64) -> bool {
        self.bus.submit(frame, Side::Host, now_ns)
    }

    /// Run everything to `now_ns`; frames for the host go to `to_host`.
    /// Returns whether the physics stepped (the IMU has a new reading).
    pub fn run_to(&mut self, now_ns: u64, mut to_host: impl FnMut(CanFrame)) -> bool {
        let mut stepped = false;
        // Held on its stand until both drives are armed, as a robot is: the
        // physics (and its clock) start at the first closed-loop moment.
        if !self.armed() && self.steps == 0 {
            self.start_ns = now_ns;
        }
        while self.next_physics_ns() <= now_ns {
            // What reached the drives before the step acts in it.
            self.deliver(self.next_physics_ns(), &mut to_host);
            self.step_physics();
            stepped = true;
        }
        for (axis, cut) in self.axes.iter_mut().zip(self.cut) {
            let bus = &mut self.bus;
            axis.poll(now_ns, |f| {
                if !cut {
                    bus.submit(f, Side::Drives, now_ns);
                }
            });
        }
        self.deliver(now_ns, &mut to_host);
        stepped
    }

    fn armed(&self) -> bool {
        self.axes.iter().all(|a| a.state == balbot_odrive::cansimple::axis_state::CLOSED_LOOP_CONTROL)
    }

    fn next_physics_ns(&self) -> u64 {
        self.start_ns + (self.steps + 1) * self.sim.period_ns()
    }

    /// Frames whose last bit passed by `at_ns`: the host's to the axes
    /// (their answers back on the bus), the drives' to the host.
    fn deliver(&mut self, at_ns: u64, to_host: &mut impl FnMut(CanFrame)) {
        loop {
            let mut answers = [None; ANSWERS];
            let mut n = 0;
            let (axes, cut) = (&mut self.axes, self.cut);
            self.bus.advance(at_ns, |from, frame, done_ns| match from {
                Side::Host => {
                    for (axis, _) in axes.iter_mut().zip(cut).filter(|(_, cut)| !cut) {
                        if let Some(a) = axis.on_frame(&frame, done_ns) {
                            if n < ANSWERS {
                                answers[n] = Some((a, done_ns));
                                n += 1;
                            }
                        }
                    }
                }
                Side::Drives => to_host(frame),
            });
            if n == 0 {
                return;
            }
            for (frame, t) in answers.into_iter().flatten() {
                let _ = self.bus.submit(frame, Side::Drives, t);
            }
        }
    }

    fn wheel_torque_nm(&self) -> Vector2<f64> {
        let t =
            |i: usize| f64::from(self.cfg.directions[i]) * f64::from(self.axes[i].torque_nm()) * self.cfg.gear_ratio;
        Vector2::new(t(0), t(1))
    }

    fn step_physics(&mut self) {
        let tau = self.wheel_torque_nm();
        let before = *self.sim.state();
        let t_s = self.sim.t_s();
        self.sim.advance(&tau);
        self.steps += 1;
        self.max_abs_alpha_rad = self.max_abs_alpha_rad.max(self.sim.state().alpha().abs());
        // The push is the scenario's (a [push] table): the rig does not see it
        // apart from the physics, so the row's contact forces omit it.
        let row = balbot_files::TrajectoryRow::new(self.sim.model(), self.sim.form(), t_s, &before, &tau, 0.0, None);
        self.rows.push(row.with_alpha_est(before.q[q_index::ALPHA]));
        self.update_encoders();
    }

    /// Each motor against the body, through the gear, with its direction.
    fn update_encoders(&mut self) {
        let s = self.sim.state();
        let (alpha, alpha_dot) = (s.q[q_index::ALPHA], s.alpha_dot);
        let wheels = [(s.q[q_index::PHI1], s.eta[0]), (s.q[q_index::PHI2], s.eta[1])];
        for (i, (phi, eta)) in wheels.into_iter().enumerate() {
            let per_rad = f64::from(self.cfg.directions[i]) * self.cfg.gear_ratio / TAU;
            self.axes[i].set_motion(((phi - alpha) * per_rad) as f32, ((eta - alpha_dot) * per_rad) as f32);
        }
    }

    /// What the IMU at the axle reads now (the robot's own noise and bias
    /// in a realistic scenario).
    pub fn imu(&mut self) -> ImuSample {
        let r = self.sim.imu();
        ImuSample { gyro_pitch_rad_s: r.gyro_rad_s, accel_forward_m_s2: r.accel_x_m_s2, accel_up_m_s2: r.accel_z_m_s2 }
    }

    /// Inject a motor fault on axis `i`: it disarms with [`INJECTED_AXIS_ERROR`].
    pub fn inject_axis_error(&mut self, i: usize) {
        self.axes[i].error |= INJECTED_AXIS_ERROR;
        self.axes[i].state = balbot_odrive::cansimple::axis_state::IDLE;
    }

    /// Cut axis `i` off the bus (a broken cable).
    pub fn cut(&mut self, i: usize) {
        self.cut[i] = true;
    }

    /// Simulated time since the drives were first armed [s].
    pub fn t_s(&self) -> f64 {
        self.sim.t_s()
    }

    pub fn firmware(&self) -> balbot_odrive::cansimple::Firmware {
        self.cfg.firmware
    }

    /// The simulated robot's true state.
    pub fn state(&self) -> &RobotState {
        self.sim.state()
    }

    /// When `run_to` next has work: a frame off the wire or a physics
    /// step (the caller also wakes for the axes' cyclic messages).
    pub fn next_event_ns(&self) -> u64 {
        self.bus.next_event_ns().unwrap_or(u64::MAX).min(self.next_physics_ns())
    }

    /// Axes whose error changed since the last call: (node, error, its
    /// silence when it tripped [ns]) — what the simulator reports.
    pub fn new_errors(&mut self, now_ns: u64) -> [Option<(u8, u32, u64)>; 2] {
        let mut out = [None; 2];
        for (i, axis) in self.axes.iter().enumerate() {
            if axis.error != self.reported_errors[i] {
                self.reported_errors[i] = axis.error;
                out[i] = Some((axis.cfg.node, axis.error, axis.silent_ns(now_ns)));
            }
        }
        out
    }

    /// The bus's figures so far.
    pub fn bus(&self) -> &SimBus {
        &self.bus
    }

    /// The axes (for the tests).
    pub fn axes(&self) -> &[SimAxis; 2] {
        &self.axes
    }
}
