//! The control law of Mazur & Kędzierski (paper §4, model document §4) as a
//! pure function: (state, η_r, α_d sample) → torque and η̇_r.
//!
//! 1. Kinematic level: solve the torque-free row
//!    −M22⁻¹(M21·(s, s) + F2) = α̈_d − K_d ė_α − K_p e_α for s (η̇_1r = η̇_2r = s).
//! 2. Dynamic level: u = η̇_r − K_m e_η.
//! 3. Torque: the τ for which the plant's full dynamics give η̇ = u, solved
//!    together with the α̈ it implies: [B* | −M*_{:,α}] (τ, α̈) = M*_{:,η} u + F*.

use balbot_model::{Actuation, Gains, Model, RobotState, WaveSample};
use nalgebra::{Matrix3, Vector2, Vector3};

/// Below this share of its upright value the row's authority M21·1 counts as
/// lost: s would need ~1000× the upright torque per rad/s² of demand.
pub const MIN_AUTHORITY_RATIO: f64 = 1e-3;

/// Why the law gave zero torque instead of its result.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum LawStatus {
    #[default]
    Ok,
    /// The torque-free row has (almost) no authority over α: cos α ≈ 0 in the
    /// paper form, m_b l r cos α ≈ −(2 I_wa + m0 r²) in the body form.
    Singular,
    /// A state, η_r or reference value was NaN or infinite.
    NonFiniteInput,
    /// The computation overflowed (astronomically large demand).
    NonFiniteOutput,
}

impl LawStatus {
    pub fn is_ok(self) -> bool {
        self == LawStatus::Ok
    }
}

/// One evaluation of the law.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct LawOutput {
    /// Wheel torques τ [N·m]; zero unless `status` is Ok.
    pub tau_nm: Vector2<f64>,
    /// η̇_r [rad/s²]; zero unless `status` is Ok.
    pub eta_r_dot: Vector2<f64>,
    /// α − α_d [rad].
    pub e_alpha_rad: f64,
    /// η − η_r [rad/s].
    pub e_eta_rad_s: Vector2<f64>,
    /// α_d [rad] the law tracked.
    pub alpha_d_rad: f64,
    pub status: LawStatus,
}

/// The law, configured for one robot.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Law {
    model: Model,
    /// The plant's actuation form: the torque solve must invert these dynamics.
    plant_form: Actuation,
    /// The form whose torque-free row drives the kinematic level.
    row_form: Actuation,
    gains: Gains,
    /// |M21·1| of the row at α = 0, the scale for the singularity test.
    upright_authority: f64,
}

impl Law {
    pub fn new(model: Model, plant_form: Actuation, row_form: Actuation, gains: Gains) -> Self {
        let upright = model.torque_free_row(row_form, 0.0, &Vector3::zeros());
        Self { model, plant_form, row_form, gains, upright_authority: (upright.m21[0] + upright.m21[1]).abs() }
    }

    pub fn model(&self) -> &Model {
        &self.model
    }

    pub fn gains(&self) -> &Gains {
        &self.gains
    }

    pub fn row_form(&self) -> Actuation {
        self.row_form
    }

    pub fn plant_form(&self) -> Actuation {
        self.plant_form
    }

    /// Evaluate the paper's law (η̇_1r = η̇_2r). Never panics, never returns
    /// a non-finite torque.
    pub fn evaluate(&self, state: &RobotState, eta_r: &Vector2<f64>, reference: &WaveSample) -> LawOutput {
        self.evaluate_steered(state, eta_r, reference, 0.0)
    }

    /// The law with a yaw component in its kinematic level:
    /// η̇_r = s·(1, 1) + d·(1, −1), d [rad/s²] from a heading loop. Both
    /// torque-free rows weigh the wheels alike (M21 ∝ (1, 1)), so d leaves s
    /// — and the tilt dynamics — exactly as the paper has them; with d = 0
    /// this is the paper's law.
    pub fn evaluate_steered(
        &self,
        state: &RobotState,
        eta_r: &Vector2<f64>,
        reference: &WaveSample,
        d: f64,
    ) -> LawOutput {
        let mut out = LawOutput::default();
        let inputs_finite = state.is_finite()
            && d.is_finite()
            && eta_r.iter().all(|v| v.is_finite())
            && reference.value.is_finite()
            && reference.d1.is_finite()
            && reference.d2.is_finite();
        if !inputs_finite {
            out.status = LawStatus::NonFiniteInput;
            return out;
        }
        let alpha = state.alpha();
        out.alpha_d_rad = reference.value;
        out.e_alpha_rad = alpha - reference.value;
        out.e_eta_rad_s = state.eta - eta_r;

        let nu = state.nu();
        let m = self.model.mass_matrix(alpha);
        let f = self.model.bias(alpha, &nu);

        // Kinematic level.
        let row = self.model.torque_free_row_from(self.row_form, &m, &f);
        let authority = row.m21[0] + row.m21[1];
        // M21 depends on α alone, which is finite here, so the comparison is total.
        if authority.abs() <= MIN_AUTHORITY_RATIO * self.upright_authority {
            out.status = LawStatus::Singular;
            return out;
        }
        let g = &self.gains;
        let e_alpha_dot = state.alpha_dot - reference.d1;
        let alpha_ddot_wanted = reference.d2 - g.k_d * e_alpha_dot - g.k_p * out.e_alpha_rad;
        let s = (-row.m22 * alpha_ddot_wanted - row.f2) / authority;
        let eta_r_dot = Vector2::new(s + d, s - d);

        // Dynamic level.
        let u = eta_r_dot - Vector2::new(g.k_m[0] * out.e_eta_rad_s[0], g.k_m[1] * out.e_eta_rad_s[1]);

        // Torque: unknowns (τ1, τ2, α̈).
        let b = self.plant_form.input_matrix();
        let a = Matrix3::new(
            b[(0, 0)],
            b[(0, 1)],
            -m[(0, 2)],
            b[(1, 0)],
            b[(1, 1)],
            -m[(1, 2)],
            b[(2, 0)],
            b[(2, 1)],
            -m[(2, 2)],
        );
        let rhs = m.fixed_columns::<2>(0) * u + f;
        let Some(x) = a.lu().solve(&rhs) else {
            out.status = LawStatus::Singular;
            return out;
        };
        let tau = Vector2::new(x[0], x[1]);
        if !(tau.iter().all(|v| v.is_finite()) && s.is_finite()) {
            out.status = LawStatus::NonFiniteOutput;
            return out;
        }
        out.tau_nm = tau;
        out.eta_r_dot = eta_r_dot;
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use balbot_model::RobotParams;

    fn law(plant: Actuation, row: Actuation) -> Law {
        Law::new(Model::new(RobotParams::nxtway_gs()), plant, row, Gains::PAPER)
    }

    fn tilted(alpha: f64) -> RobotState {
        let mut s = RobotState::default();
        s.q[5] = alpha;
        s.eta = Vector2::new(3.0, 2.5);
        s.alpha_dot = 0.4;
        s
    }

    /// The torque makes the plant's own forward dynamics give η̇ = u, and with
    /// e_η = 0 the torque-free row gives the α̈ the kinematic level asked for.
    #[test]
    fn torque_realises_u_and_the_wanted_tilt_acceleration() {
        for form in [Actuation::Paper, Actuation::Body] {
            let law = law(form, form);
            let s = tilted(0.3);
            let r = WaveSample { value: 0.1, d1: 0.02, d2: -0.01 };
            let out = law.evaluate(&s, &s.eta, &r);
            assert!(out.status.is_ok());
            let acc = law.model().accel(form, &s, &out.tau_nm);
            assert!((acc.eta_dot - out.eta_r_dot).norm() < 1e-9 * out.eta_r_dot.norm(), "{form:?}");
            let wanted = r.d2 - 50.0 * (s.alpha_dot - r.d1) - 100.0 * (0.3 - r.value);
            assert!((acc.alpha_ddot - wanted).abs() < 1e-9 * wanted.abs(), "{form:?}: {} vs {wanted}", acc.alpha_ddot);
        }
    }

    /// In the paper form the generic torque solve equals the paper's (8):
    /// τ = M̄ u + F̄ with M̄ = M11 − M12 M22⁻¹ M21, F̄ = F1 − M12 M22⁻¹ F2.
    #[test]
    fn paper_form_torque_equals_equation_8() {
        let law = law(Actuation::Paper, Actuation::Paper);
        let s = tilted(-0.7);
        let eta_r = Vector2::new(2.0, 3.0);
        let r = WaveSample { value: 0.2, d1: 0.0, d2: 0.0 };
        let out = law.evaluate(&s, &eta_r, &r);
        let m = law.model().mass_matrix(s.alpha());
        let f = law.model().bias(s.alpha(), &s.nu());
        let m11 = m.fixed_view::<2, 2>(0, 0);
        let m12 = m.fixed_view::<2, 1>(0, 2);
        let m21 = m.fixed_view::<1, 2>(2, 0);
        let m_bar = m11 - m12 * m21 / m[(2, 2)];
        let f_bar = Vector2::new(f[0], f[1]) - m12 * (f[2] / m[(2, 2)]);
        let u = out.eta_r_dot - 50.0 * (s.eta - eta_r);
        let tau8 = m_bar * u + f_bar;
        assert!((out.tau_nm - tau8).norm() < 1e-12 * tau8.norm(), "{} vs {tau8}", out.tau_nm);
    }

    /// A yaw component turns the robot without touching the tilt: the
    /// common part of η̇ and the α̈ the plant gets are those of the paper's
    /// law, the differential part is d.
    #[test]
    fn the_yaw_component_leaves_the_tilt_dynamics_alone() {
        for form in [Actuation::Paper, Actuation::Body] {
            let law = law(form, form);
            let s = tilted(0.2);
            let r = WaveSample { value: 0.05, d1: 0.0, d2: 0.0 };
            let plain = law.evaluate(&s, &s.eta, &r);
            let steered = law.evaluate_steered(&s, &s.eta, &r, 3.0);
            let (a0, a1) = (law.model().accel(form, &s, &plain.tau_nm), law.model().accel(form, &s, &steered.tau_nm));
            assert!((a1.alpha_ddot - a0.alpha_ddot).abs() < 1e-9 * a0.alpha_ddot.abs().max(1.0), "{form:?}");
            let common = |a: &balbot_model::Accel| (a.eta_dot[0] + a.eta_dot[1]) / 2.0;
            assert!((common(&a1) - common(&a0)).abs() < 1e-9 * common(&a0).abs().max(1.0));
            assert!(((a1.eta_dot[0] - a1.eta_dot[1]) / 2.0 - 3.0).abs() < 1e-9, "{form:?}: {:?}", a1.eta_dot);
        }
    }

    #[test]
    fn singular_row_gives_flag_and_zero_torque() {
        // Paper form: cos α = 0 at α = π/2.
        let out = law(Actuation::Paper, Actuation::Paper).evaluate(
            &tilted(std::f64::consts::FRAC_PI_2),
            &Vector2::zeros(),
            &WaveSample::default(),
        );
        assert_eq!(out.status, LawStatus::Singular);
        assert_eq!(out.tau_nm, Vector2::zeros());
        // Body form: m_b l r cos α = −(2 I_wa + m0 r²).
        let p = RobotParams::nxtway_gs();
        let m0 = p.m_b_kg + 2.0 * p.m_w_kg;
        let alpha = (-(2.0 * p.i_wa_kg_m2 + m0 * p.r_m * p.r_m) / (p.m_b_kg * p.l_m * p.r_m)).acos();
        let out =
            law(Actuation::Body, Actuation::Body).evaluate(&tilted(alpha), &Vector2::zeros(), &WaveSample::default());
        assert_eq!(out.status, LawStatus::Singular, "alpha = {alpha}");
        assert_eq!(out.tau_nm, Vector2::zeros());
    }

    #[test]
    fn non_finite_inputs_give_flag_and_zero_torque() {
        let law = law(Actuation::Body, Actuation::Body);
        let good = tilted(0.1);
        let r = WaveSample::default();
        let mut cases = Vec::new();
        for i in 0..6 {
            for bad in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
                let mut s = good;
                s.q[i] = bad;
                cases.push((s, Vector2::zeros(), r));
            }
        }
        let mut s = good;
        s.eta[1] = f64::NAN;
        cases.push((s, Vector2::zeros(), r));
        s = good;
        s.alpha_dot = f64::INFINITY;
        cases.push((s, Vector2::zeros(), r));
        cases.push((good, Vector2::new(f64::NAN, 0.0), r));
        cases.push((good, Vector2::zeros(), WaveSample { value: 0.0, d1: 0.0, d2: f64::NAN }));
        for (s, eta_r, r) in cases {
            let out = law.evaluate(&s, &eta_r, &r);
            assert_eq!(out.status, LawStatus::NonFiniteInput);
            assert_eq!(out.tau_nm, Vector2::zeros());
            assert!(out.eta_r_dot.iter().all(|v| v.is_finite()));
        }
    }

    /// Finite but absurd inputs (overflowing demand) never yield NaN torque.
    #[test]
    fn overflow_gives_flag_not_nan() {
        let law = law(Actuation::Body, Actuation::Body);
        let mut s = tilted(0.1);
        s.alpha_dot = 1e306;
        let out = law.evaluate(&s, &Vector2::zeros(), &WaveSample::default());
        assert!(out.tau_nm.iter().all(|v| v.is_finite()));
        assert_ne!(out.status, LawStatus::Ok);
    }
}
