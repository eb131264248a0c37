//! Wheel–ground contact forces and the no-slip check (model document §5).

use crate::model::Model;
use crate::state::{Accel, RobotState};
use nalgebra::Vector2;

/// Forces the ground must supply for the motion to happen without slip.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct ContactForces {
    /// Traction of each wheel along e1, + forward [N].
    pub traction_n: [f64; 2],
    /// Lateral force on both wheels together, along e2 [N] (the split is
    /// indeterminate; it is shared in proportion to the normal forces).
    pub lateral_sum_n: f64,
    /// Normal force of each wheel [N].
    pub normal_n: [f64; 2],
    /// Smallest friction coefficient that avoids slip on both wheels;
    /// +∞ when a wheel lifts off.
    pub mu_required: f64,
}

impl ContactForces {
    /// A wheel would leave the ground (the model has no roll freedom).
    pub fn lift_off(&self) -> bool {
        self.normal_n[0] <= 0.0 || self.normal_n[1] <= 0.0
    }
}

/// Contact forces for a state, the torque applied and the accelerations it
/// produced (the same expressions hold in both actuation forms).
pub fn contact_forces(model: &Model, state: &RobotState, tau: &Vector2<f64>, accel: &Accel) -> ContactForces {
    let p = &model.params;
    let (r, b) = (p.r_m, p.b_m);
    let m0 = model.m0_kg;
    let mbl = model.body_moment_kg_m();
    let (s, c) = state.alpha().sin_cos();
    let ad = state.alpha_dot;
    let v = model.forward_speed(&state.eta);
    let td = model.yaw_rate(&state.eta);
    let tdd = model.yaw_rate(&accel.eta_dot);
    let add = accel.alpha_ddot;

    let traction = [(tau[0] - p.i_wa_kg_m2 * accel.eta_dot[0]) / r, (tau[1] - p.i_wa_kg_m2 * accel.eta_dot[1]) / r];
    let lateral = m0 * v * td + mbl * (tdd * s + 2.0 * ad * td * c);
    let normal_sum = m0 * p.g_m_s2 - mbl * (add * s + ad * ad * c);
    let roll_moment = model.k_i_kg_m2
        * (ad * td * (2.0 * state.alpha()).cos() + 0.5 * tdd * (2.0 * state.alpha()).sin())
        + model.i_p_kg_m2 * ad * td
        + 2.0 * p.i_wa_kg_m2 * v * td / r
        + mbl * r * (2.0 * ad * td * c + tdd * s)
        + (mbl * c + m0 * r) * v * td;
    let normal_diff = roll_moment / b;
    let normal = [(normal_sum + normal_diff) / 2.0, (normal_sum - normal_diff) / 2.0];

    let mu_required = if normal[0] <= 0.0 || normal[1] <= 0.0 {
        f64::INFINITY
    } else {
        let mut mu: f64 = 0.0;
        for i in 0..2 {
            let lateral_i = lateral * normal[i] / normal_sum;
            mu = mu.max(traction[i].hypot(lateral_i) / normal[i]);
        }
        mu
    };
    ContactForces { traction_n: traction, lateral_sum_n: lateral, normal_n: normal, mu_required }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::Actuation;
    use crate::params::RobotParams;

    /// At rest, upright, each wheel carries half the weight and needs no friction.
    #[test]
    fn static_weight_splits_evenly() {
        let model = Model::new(RobotParams::cyberpod());
        let s = RobotState::default();
        let tau = Vector2::zeros();
        let a = model.accel(Actuation::Body, &s, &tau);
        let f = contact_forces(&model, &s, &tau, &a);
        let half = model.m0_kg * model.params.g_m_s2 / 2.0;
        assert!((f.normal_n[0] - half).abs() < 1e-12 && (f.normal_n[1] - half).abs() < 1e-12);
        assert!(f.mu_required.abs() < 1e-12);
    }

    /// Straight-line motion: total traction equals the horizontal momentum rate
    /// of the whole robot, m0 v̇ + m_b l (α̈ cos α − α̇² sin α).
    #[test]
    fn traction_balances_horizontal_momentum() {
        let model = Model::new(RobotParams::nxtway_gs());
        let mut s = RobotState::default();
        s.q[5] = 0.3;
        s.alpha_dot = 1.2;
        s.eta = Vector2::new(4.0, 4.0);
        let tau = Vector2::new(0.05, 0.05);
        for form in [Actuation::Paper, Actuation::Body] {
            let a = model.accel(form, &s, &tau);
            let f = contact_forces(&model, &s, &tau, &a);
            let v_dot = model.forward_speed(&a.eta_dot);
            let (sa, ca) = s.alpha().sin_cos();
            let momentum_rate =
                model.m0_kg * v_dot + model.body_moment_kg_m() * (a.alpha_ddot * ca - s.alpha_dot.powi(2) * sa);
            let total = f.traction_n[0] + f.traction_n[1];
            assert!((total - momentum_rate).abs() < 1e-12, "{form:?}: {total} vs {momentum_rate}");
        }
    }
}
