//! What the wheel drives make of a torque command: optional saturation at the
//! robot's peak torque and a wheel-speed limit.

use balbot_interfaces::{DriveLimits, RobotState, Scenario};
use nalgebra::Vector2;

/// Torque a drive actually delivers.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Applied {
    pub tau_nm: Vector2<f64>,
    /// A limit changed the command.
    pub saturated: bool,
}

/// The drive limits in force (ideal drives when `None`).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Drive {
    limits: Option<DriveLimits>,
}

impl Drive {
    pub fn ideal() -> Self {
        Self { limits: None }
    }

    pub fn limited(limits: DriveLimits) -> Self {
        Self { limits: Some(limits) }
    }

    /// The robot's limits when the scenario asks for saturation, else ideal.
    pub fn for_scenario(scenario: &Scenario) -> Self {
        match scenario.robot.drive {
            Some(limits) if scenario.spec.plant.saturate => Self::limited(limits),
            _ => Self::ideal(),
        }
    }

    /// Clip to ±max torque; at the speed limit (motor speed relative to the
    /// body, η_i − α̇) a drive gives no torque that would spin it faster.
    pub fn apply(&self, state: &RobotState, command: &Vector2<f64>) -> Applied {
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
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn clips_torque_and_stops_at_speed_limit() {
        let drive = Drive::limited(DriveLimits { max_torque_nm: Some(0.38), max_wheel_speed_rad_s: Some(17.0) });
        let mut s = RobotState::default();
        let a = drive.apply(&s, &Vector2::new(1.0, -0.1));
        assert_eq!(a.tau_nm, Vector2::new(0.38, -0.1));
        assert!(a.saturated);
        s.eta = Vector2::new(18.0, 18.0);
        let a = drive.apply(&s, &Vector2::new(0.1, -0.1));
        assert_eq!(a.tau_nm, Vector2::new(0.0, -0.1), "braking stays allowed");
        assert_eq!(Drive::ideal().apply(&s, &Vector2::new(5.0, 5.0)).tau_nm, Vector2::new(5.0, 5.0));
    }
}
