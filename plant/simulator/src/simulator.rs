//! The robot simulator: the full nonholonomic model advanced one control
//! period at a time with the torque held constant (zero-order hold), as a
//! real drive applies a setpoint until the next one arrives.

use crate::drive::Drive;
use crate::integrator::rk4_span;
use crate::sensors::{BodyAccel, Sensors};
use balbot_hardware::Applied;
use balbot_model::{Actuation, Model, Push, RobotState, Scenario};
use balbot_plant::estimator::{specific_force_m_s2, ImuReading};
use balbot_wire::{ns_to_s, plant_time_ns};
use nalgebra::Vector2;

#[derive(Debug, Clone)]
pub struct Simulator {
    model: Model,
    form: Actuation,
    drive: Drive,
    sensors: Sensors,
    state: RobotState,
    period_ns: u64,
    substeps: u32,
    tick: u64,
    /// A force on the body during part of the run.
    push: Option<Push>,
    /// The torque delivered over the last period: what accelerates the
    /// body as the accelerometer reads it [N·m].
    last_tau_nm: Vector2<f64>,
}

impl Simulator {
    /// The period is integral nanoseconds, as on the wire, so the offline
    /// simulator and the two processes see bit-identical times.
    pub fn new(
        model: Model,
        form: Actuation,
        drive: Drive,
        initial: RobotState,
        period_ns: u64,
        substeps: u32,
    ) -> Self {
        Self {
            model,
            form,
            drive,
            sensors: Sensors::perfect(),
            state: initial,
            period_ns,
            substeps: substeps.max(1),
            tick: 0,
            push: None,
            last_tau_nm: Vector2::zeros(),
        }
    }

    /// With a push on the body.
    pub fn with_push(mut self, push: Option<Push>) -> Self {
        self.push = push;
        self
    }

    /// With a sensor model: [`Self::measure`] then reports what it would.
    pub fn with_sensors(mut self, sensors: Sensors) -> Self {
        self.sensors = sensors;
        self
    }

    /// The scenario's robot at its initial state, with its drive and (when
    /// `plant.realistic`) sensor model.
    pub fn for_scenario(scenario: &Scenario) -> Self {
        let sensors = match scenario.robot.sensors {
            Some(model) if scenario.spec.plant.realistic => {
                Sensors::new(model, scenario.spec.control_period_s, scenario.robot.r_m, scenario.robot.g_m_s2)
            }
            _ => Sensors::perfect(),
        };
        Self::new(
            Model::new(scenario.robot),
            scenario.actuation(),
            Drive::for_scenario(scenario),
            scenario.initial_state(),
            scenario.period_ns(),
            scenario.spec.substeps,
        )
        .with_sensors(sensors)
        .with_push(scenario.spec.push)
    }

    pub fn model(&self) -> &Model {
        &self.model
    }

    pub fn form(&self) -> Actuation {
        self.form
    }

    pub fn drive(&self) -> &Drive {
        &self.drive
    }

    pub fn state(&self) -> &RobotState {
        &self.state
    }

    pub fn period_ns(&self) -> u64 {
        self.period_ns
    }

    /// Control periods advanced so far.
    pub fn tick(&self) -> u64 {
        self.tick
    }

    /// Plant time [ns], tick × period.
    pub fn t_ns(&self) -> u64 {
        plant_time_ns(self.tick, self.period_ns)
    }

    /// Plant time [s] (no accumulated rounding).
    pub fn t_s(&self) -> f64 {
        ns_to_s(self.t_ns())
    }

    /// What the sensors report of the current state (advances their noise).
    pub fn measure(&mut self) -> RobotState {
        let accel = self.body_accel();
        self.sensors.measure_moving(&self.state, &accel)
    }

    /// The body's acceleration now, under the torque of the last period
    /// (and the push, if one acts).
    pub fn body_accel(&self) -> BodyAccel {
        let force = self.push.map_or(0.0, |p| p.force_at(self.t_s()));
        let a = self.model.accel_pushed(self.form, &self.state, &self.last_tau_nm, force);
        BodyAccel { forward_m_s2: self.model.forward_speed(&a.eta_dot) }
    }

    /// What an ideal IMU at the axle reads now (no noise, no bias): what a
    /// stand-in device hands to an adapter's estimator.
    pub fn ideal_imu(&self) -> ImuReading {
        let (fx, fz) =
            specific_force_m_s2(self.state.alpha(), self.body_accel().forward_m_s2, self.model.params.g_m_s2);
        ImuReading { gyro_rad_s: self.state.alpha_dot, accel_x_m_s2: fx, accel_z_m_s2: fz }
    }

    /// What the robot's raw IMU reads now — its noise and bias when the
    /// scenario is realistic and the robot has one, else the ideal reading
    /// (advances the noise): what a stand-in device hands to an adapter.
    pub fn imu(&mut self) -> ImuReading {
        let accel = self.body_accel();
        self.sensors.imu_reading(&self.state, &accel).unwrap_or_else(|| self.ideal_imu())
    }

    /// What the drives would deliver for `command` now, without advancing them.
    pub fn preview(&self, command: &Vector2<f64>) -> Applied {
        self.drive.preview(&self.state, command)
    }

    /// Advance one period with `tau_nm` held exactly (no drive model). A
    /// push switches on and off at its own times, not at an integrator
    /// stage's: the period is split at its edges, the force constant over
    /// each piece (without an edge inside, one piece: plain RK4).
    pub fn advance(&mut self, tau_nm: &Vector2<f64>) {
        let (t0, span) = (self.t_s(), ns_to_s(self.period_ns));
        let t1 = t0 + span;
        let mut cuts = [t0, t1, t1, t1];
        let mut pieces = 1;
        if let Some(p) = self.push {
            for edge in [p.at_s, p.at_s + p.duration_s] {
                if edge > cuts[pieces - 1] && edge < t1 {
                    cuts[pieces] = edge;
                    pieces += 1;
                    cuts[pieces] = t1;
                }
            }
        }
        let (model, form, tau) = (&self.model, self.form, *tau_nm);
        let mut y = self.state.to_vector();
        for i in 0..pieces {
            let (a, b) = (cuts[i], if i + 1 == pieces { t1 } else { cuts[i + 1] });
            let force = self.push.map_or(0.0, |p| p.force_at(0.5 * (a + b)));
            let mut f = |_t: f64, y: &_| model.state_derivative_pushed(form, &RobotState::from_vector(y), &tau, force);
            let span = if pieces == 1 { span } else { b - a };
            y = rk4_span(&mut f, a, &y, span, self.substeps);
        }
        self.state = RobotState::from_vector(&y);
        self.last_tau_nm = tau;
        self.tick += 1;
    }

    /// Drive then physics: the plant's whole reaction to one command.
    pub fn step(&mut self, command: &Vector2<f64>) -> Applied {
        let applied = self.drive.apply(&self.state, command);
        self.advance(&applied.tau_nm);
        applied
    }
}
