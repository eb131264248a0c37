//! Lean and acceleration: a robot that holds a constant lean α accelerates
//! at a(α) — the wheel acceleration the torque-free row gives when α̈ = 0,
//! α̇ = 0 — and the outer loops ask for an acceleration by asking for its
//! lean. Also what the drives and the ground allow: the limits a reference
//! is shaped within, with headroom left for balancing.

use balbot_model::motion::MotionLimits;
use balbot_model::{Actuation, Model, MotionSpec, RobotParams};
use nalgebra::Vector3;

/// Share of a physical limit the references may use; the rest is the
/// balancing loop's (it needs torque and wheel speed of its own to correct).
pub const HEADROOM: f64 = 0.5;
/// Share of the top wheel speed a reference may drive at (the balancing
/// loop's corrections ride on top of the forward speed).
pub const SPEED_HEADROOM: f64 = 0.6;

/// The steady-lean acceleration map of one robot.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LeanMap {
    model: Model,
    form: Actuation,
    /// da/dα at α = 0 [m/s² per rad].
    slope: f64,
}

impl LeanMap {
    pub fn new(model: Model, row_form: Actuation) -> Self {
        let mut map = Self { model, form: row_form, slope: 1.0 };
        let h = 1e-6;
        map.slope = (map.accel(h) - map.accel(-h)) / (2.0 * h);
        map
    }

    /// Forward acceleration of the robot held at lean `alpha_rad` [m/s²].
    pub fn accel(&self, alpha_rad: f64) -> f64 {
        let row = self.model.torque_free_row(self.form, alpha_rad, &Vector3::zeros());
        -self.model.params.r_m * row.f2 / (row.m21[0] + row.m21[1])
    }

    /// The lean that gives `accel_m_s2` (Newton from the linear guess; the
    /// map is monotonic well past any lean a balancing robot holds).
    pub fn lean(&self, accel_m_s2: f64) -> f64 {
        let mut alpha = accel_m_s2 / self.slope;
        for _ in 0..4 {
            let h = 1e-7;
            let slope = (self.accel(alpha + h) - self.accel(alpha - h)) / (2.0 * h);
            alpha -= (self.accel(alpha) - accel_m_s2) / slope;
        }
        alpha
    }

    /// The time scale τ of the non-minimum-phase zero, τ² = M22/(da/dα·M21·1/r):
    /// a(t) ≈ a(α) − r·M22/(M21·1)·α̈, zeros at ±1/τ [s].
    pub fn nmp_time_s(&self) -> f64 {
        let row = self.model.torque_free_row(self.form, 0.0, &Vector3::zeros());
        let alpha_ddot_gain = self.model.params.r_m * row.m22 / (row.m21[0] + row.m21[1]);
        (alpha_ddot_gain.abs() / self.slope.abs()).sqrt()
    }
}

/// The limits the references keep to: the scenario's (the same fields),
/// tightened to what the robot's drives and ground allow with [`HEADROOM`].
pub type Envelope = MotionLimits;

/// The scenario's limits within the robot's physics.
pub fn envelope(spec: &MotionSpec, robot: &RobotParams, friction_mu: Option<f64>, map: &LeanMap) -> Envelope {
    let l = &spec.limits;
    let r = robot.r_m;
    let drive = robot.drive.unwrap_or_default();
    let mut speed = l.speed_m_s;
    let mut accel = l.accel_m_s2.min(map.accel(l.lean_rad).abs());
    let mut yaw_rate = l.yaw_rate_rad_s;
    if let Some(w) = drive.max_wheel_speed_rad_s {
        speed = speed.min(SPEED_HEADROOM * r * w);
        // Turning spins one wheel faster by b·ω/r on top of the forward speed.
        yaw_rate = yaw_rate.min(SPEED_HEADROOM * r * w / robot.b_m);
    }
    if let Some(t) = drive.max_torque_nm {
        // Accelerating the whole robot takes τ1 + τ2 = (m r + 2 I_wa / r) a.
        let m = robot.m_b_kg + 2.0 * robot.m_w_kg;
        accel = accel.min(HEADROOM * 2.0 * t / (m * r + 2.0 * robot.i_wa_kg_m2 / r));
    }
    if let Some(mu) = friction_mu {
        accel = accel.min(HEADROOM * mu * robot.g_m_s2);
    }
    MotionLimits { speed_m_s: speed, accel_m_s2: accel, yaw_rate_rad_s: yaw_rate, ..*l }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Leaning forward accelerates forward, about g·tan α scaled by the
    /// body's share; lean() inverts accel().
    #[test]
    fn lean_and_acceleration_invert_each_other() {
        for (robot, form) in [(RobotParams::nxtway_gs(), Actuation::Body), (RobotParams::cyberpod(), Actuation::Paper)]
        {
            let map = LeanMap::new(Model::new(robot), form);
            assert!(map.accel(0.05) > 0.0 && map.accel(-0.05) < 0.0);
            for a in [-2.0, -0.3, 0.0, 0.05, 1.0] {
                assert!((map.accel(map.lean(a)) - a).abs() < 1e-9, "{a}");
            }
            let g = robot.g_m_s2;
            let ratio = map.accel(0.01) / (g * 0.01f64.tan());
            assert!(ratio > 0.5 && ratio < 2.0, "{ratio}");
            let tau = map.nmp_time_s();
            assert!(tau > 0.02 && tau < 1.0, "{tau}");
        }
    }
}
