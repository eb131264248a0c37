//! What the wheel drives make of a torque command: optional saturation at the
//! robot's peak torque and a wheel-speed limit, and — in the realistic model —
//! a transport delay of whole periods and a first-order torque response
//! (the current loop's bandwidth). Preallocated: no heap on the hot path.

use balbot_hardware::Applied;
use balbot_model::params::MAX_DELAY_PERIODS;
use balbot_model::{DriveLimits, RobotState, Scenario};
use nalgebra::Vector2;

/// The drive model in force.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Drive {
    limits: Option<DriveLimits>,
    /// Share of the way to the setpoint the torque covers per period,
    /// 1 − e^(−2π f_c T); 1 = instantaneous.
    response: f64,
    delay: usize,
    /// Commands in flight, oldest at `head` (ring of `delay` slots).
    pipeline: [Vector2<f64>; MAX_DELAY_PERIODS as usize],
    head: usize,
    /// Torque the motors deliver now.
    actual: Vector2<f64>,
}

impl Default for Drive {
    fn default() -> Self {
        Self::ideal()
    }
}

impl Drive {
    pub fn ideal() -> Self {
        Self {
            limits: None,
            response: 1.0,
            delay: 0,
            pipeline: [Vector2::zeros(); MAX_DELAY_PERIODS as usize],
            head: 0,
            actual: Vector2::zeros(),
        }
    }

    /// Limits only (saturation and speed limit), no dynamics.
    pub fn limited(limits: DriveLimits) -> Self {
        Self { limits: Some(limits), ..Self::ideal() }
    }

    /// Limits, delay and bandwidth, for a control period of `period_s`.
    pub fn realistic(limits: DriveLimits, period_s: f64) -> Self {
        let response = limits.bandwidth_hz.map_or(1.0, |f| 1.0 - (-2.0 * std::f64::consts::PI * f * period_s).exp());
        let delay = limits.delay_periods.unwrap_or(0).min(MAX_DELAY_PERIODS) as usize;
        Self { limits: Some(limits), response, delay, ..Self::ideal() }
    }

    /// The scenario's drive: realistic, limits only (`saturate`), or ideal.
    pub fn for_scenario(scenario: &Scenario) -> Self {
        match scenario.robot.drive {
            Some(limits) if scenario.spec.plant.realistic => Self::realistic(limits, scenario.spec.control_period_s),
            Some(limits) if scenario.spec.plant.saturate => Self::limited(limits),
            _ => Self::ideal(),
        }
    }

    /// Whether the drive carries state between periods (delay, bandwidth).
    pub fn is_dynamic(&self) -> bool {
        self.delay > 0 || self.response < 1.0
    }

    /// The limits alone, for a state and a command: clip to ±max torque; at
    /// the speed limit (motor speed relative to the body, η_i − α̇) no torque
    /// that would spin the motor faster. Pure.
    pub fn limit(&self, state: &RobotState, command: &Vector2<f64>) -> Applied {
        let Some(limits) = self.limits else {
            return Applied { tau_nm: *command, saturated: false };
        };
        let mut tau = *command;
        let mut saturated = false;
        for i in 0..2 {
            if let Some(max) = limits.max_torque_nm {
                let clipped = tau[i].clamp(-max, max);
                saturated |= clipped != tau[i];
                tau[i] = clipped;
            }
            if let Some(max_speed) = limits.max_wheel_speed_rad_s {
                let relative = state.eta[i] - state.alpha_dot;
                if relative.abs() >= max_speed && tau[i] * relative > 0.0 {
                    tau[i] = 0.0;
                    saturated = true;
                }
            }
        }
        Applied { tau_nm: tau, saturated }
    }

    /// One period: the command enters the delay line, the motors move toward
    /// the delayed setpoint, the limits apply. Returns the torque held over
    /// the period.
    pub fn apply(&mut self, state: &RobotState, command: &Vector2<f64>) -> Applied {
        let setpoint = if self.delay == 0 {
            *command
        } else {
            let out = self.pipeline[self.head];
            self.pipeline[self.head] = *command;
            self.head = (self.head + 1) % self.delay;
            out
        };
        self.actual += (setpoint - self.actual) * self.response;
        let applied = self.limit(state, &self.actual);
        self.actual = applied.tau_nm;
        applied
    }

    /// What [`Self::apply`] would deliver, without advancing the drive.
    pub fn preview(&self, state: &RobotState, command: &Vector2<f64>) -> Applied {
        self.clone().apply(state, command)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn limits() -> DriveLimits {
        DriveLimits { max_torque_nm: Some(0.38), max_wheel_speed_rad_s: Some(17.0), ..Default::default() }
    }

    #[test]
    fn clips_torque_and_stops_at_speed_limit() {
        let mut drive = Drive::limited(limits());
        let mut s = RobotState::default();
        let a = drive.apply(&s, &Vector2::new(1.0, -0.1));
        assert_eq!(a.tau_nm, Vector2::new(0.38, -0.1));
        assert!(a.saturated);
        s.eta = Vector2::new(18.0, 18.0);
        let a = drive.apply(&s, &Vector2::new(0.1, -0.1));
        assert_eq!(a.tau_nm, Vector2::new(0.0, -0.1), "braking stays allowed");
        assert_eq!(Drive::ideal().apply(&s, &Vector2::new(5.0, 5.0)).tau_nm, Vector2::new(5.0, 5.0));
    }

    #[test]
    fn delay_shifts_commands_by_whole_periods() {
        let l = DriveLimits { delay_periods: Some(2), ..Default::default() };
        let mut drive = Drive::realistic(l, 1e-3);
        let s = RobotState::default();
        let out: Vec<f64> = (1..=5).map(|k| drive.apply(&s, &Vector2::repeat(k as f64)).tau_nm[0]).collect();
        assert_eq!(out, vec![0.0, 0.0, 1.0, 2.0, 3.0]);
    }

    /// A step settles as 1 − e^(−2π f_c t): 63 % after one time constant.
    #[test]
    fn bandwidth_is_a_first_order_lag() {
        let l = DriveLimits { bandwidth_hz: Some(10.0), ..Default::default() };
        let mut drive = Drive::realistic(l, 1e-3);
        let s = RobotState::default();
        let tau_c = 1.0 / (2.0 * std::f64::consts::PI * 10.0);
        let steps = (tau_c / 1e-3).round() as usize;
        let mut last = 0.0;
        for _ in 0..steps {
            last = drive.apply(&s, &Vector2::repeat(1.0)).tau_nm[0];
        }
        let want = 1.0 - (-(steps as f64) * 1e-3 / tau_c).exp();
        assert!((last - want).abs() < 1e-12, "{last} vs {want}");
        assert!((want - 0.632).abs() < 0.02);
    }
}
