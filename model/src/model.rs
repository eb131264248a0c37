//! The reduced nonholonomic dynamics (model document §2–§3):
//! M*(α) ν̇ + F*(α, ν) = B* τ with ν = (η1, η2, α̇).

use crate::params::RobotParams;
use crate::state::{q_index, Accel, RobotState, STATE_DIM};
use nalgebra::{Matrix3, Matrix3x2, SVector, Vector2, Vector3};
use serde::{Deserialize, Serialize};

/// Where the wheel motors' reaction torque goes.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Actuation {
    /// The paper's form: torques react on the ground, none on the body.
    Paper,
    /// Motor stators in the body: −(τ1 + τ2) acts on the pitch (every real robot).
    Body,
}

impl Actuation {
    pub fn name(self) -> &'static str {
        match self {
            Actuation::Paper => "paper",
            Actuation::Body => "body",
        }
    }

    /// B* (rows η1, η2, α).
    pub fn input_matrix(self) -> Matrix3x2<f64> {
        match self {
            Actuation::Paper => Matrix3x2::new(1.0, 0.0, 0.0, 1.0, 0.0, 0.0),
            Actuation::Body => Matrix3x2::new(1.0, 0.0, 0.0, 1.0, -1.0, -1.0),
        }
    }

    /// Weights k with kᵀB* = 0: the combination of rows that carries no torque
    /// (the α row in the paper form; the sum of all rows, the angular momentum
    /// about the contact line, in the body form).
    pub fn torque_free_weights(self) -> Vector3<f64> {
        match self {
            Actuation::Paper => Vector3::new(0.0, 0.0, 1.0),
            Actuation::Body => Vector3::new(1.0, 1.0, 1.0),
        }
    }
}

/// The torque-free row M21·η̇ + M22·α̈ + F2 = 0 (model document §3).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TorqueFreeRow {
    /// Coefficients of (η̇1, η̇2) [kg m²].
    pub m21: Vector2<f64>,
    /// Coefficient of α̈ [kg m²].
    pub m22: f64,
    /// Velocity and gravity terms [N·m].
    pub f2: f64,
}

/// The robot model: parameters plus the constants derived from them.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Model {
    pub params: RobotParams,
    /// m0 = m_b + 2 m_w [kg].
    pub m0_kg: f64,
    /// I_p = I_by + m_b l², pitch inertia about the axle [kg m²].
    pub i_p_kg_m2: f64,
    /// K_I = I_bx − I_bz + m_b l² [kg m²].
    pub k_i_kg_m2: f64,
    /// m_b l [kg m].
    mbl: f64,
}

impl Model {
    pub fn new(params: RobotParams) -> Self {
        let p = &params;
        let mbl = p.m_b_kg * p.l_m;
        Self {
            m0_kg: p.m_b_kg + 2.0 * p.m_w_kg,
            i_p_kg_m2: p.i_by_kg_m2 + mbl * p.l_m,
            k_i_kg_m2: p.i_bx_kg_m2 - p.i_bz_kg_m2 + mbl * p.l_m,
            mbl,
            params,
        }
    }

    /// Forward speed v = r(η1+η2)/2 [m/s].
    pub fn forward_speed(&self, eta: &Vector2<f64>) -> f64 {
        self.params.r_m * (eta[0] + eta[1]) / 2.0
    }

    /// Yaw rate θ̇ = r(η1−η2)/(2b) [rad/s].
    pub fn yaw_rate(&self, eta: &Vector2<f64>) -> f64 {
        self.params.r_m * (eta[0] - eta[1]) / (2.0 * self.params.b_m)
    }

    /// J(α), the yaw inertia of the whole robot without wheel spin [kg m²].
    pub fn yaw_inertia(&self, alpha: f64) -> f64 {
        let p = &self.params;
        let (s, c) = alpha.sin_cos();
        p.i_bx_kg_m2 * s * s
            + p.i_bz_kg_m2 * c * c
            + self.mbl * p.l_m * s * s
            + 2.0 * p.m_w_kg * p.b_m * p.b_m
            + 2.0 * p.i_wd_kg_m2
    }

    /// M*(α), the reduced (kinetic-energy) inertia matrix.
    pub fn mass_matrix(&self, alpha: f64) -> Matrix3<f64> {
        let p = &self.params;
        let r = p.r_m;
        let common = r * r / 4.0 * self.m0_kg;
        let yaw = r * r / (4.0 * p.b_m * p.b_m) * self.yaw_inertia(alpha);
        let diag = common + p.i_wa_kg_m2 + yaw;
        let off = common - yaw;
        let m12 = self.mbl * r * alpha.cos() / 2.0;
        Matrix3::new(diag, off, m12, off, diag, m12, m12, m12, self.i_p_kg_m2)
    }

    /// F*(α, ν): Coriolis, centrifugal and gravity terms.
    pub fn bias(&self, alpha: f64, nu: &Vector3<f64>) -> Vector3<f64> {
        let p = &self.params;
        let r = p.r_m;
        let eta = Vector2::new(nu[0], nu[1]);
        let alpha_dot = nu[2];
        let v = self.forward_speed(&eta);
        let theta_dot = self.yaw_rate(&eta);
        let (s, c) = alpha.sin_cos();
        let common = -(r / 2.0) * self.mbl * s * (alpha_dot * alpha_dot + theta_dot * theta_dot);
        let diff = (r / (2.0 * p.b_m)) * s * (2.0 * self.k_i_kg_m2 * c * alpha_dot + self.mbl * v) * theta_dot;
        let f2 = -self.mbl * p.g_m_s2 * s - self.k_i_kg_m2 * s * c * theta_dot * theta_dot;
        Vector3::new(common + diff, common - diff, f2)
    }

    /// The torque-free row of `form`, evaluated from M* and F* with the
    /// form's weights, so it cannot drift from the dynamics it summarises.
    pub fn torque_free_row(&self, form: Actuation, alpha: f64, nu: &Vector3<f64>) -> TorqueFreeRow {
        self.torque_free_row_from(form, &self.mass_matrix(alpha), &self.bias(alpha, nu))
    }

    /// As [`Self::torque_free_row`], reusing an M* and F* already evaluated.
    pub fn torque_free_row_from(&self, form: Actuation, m: &Matrix3<f64>, f: &Vector3<f64>) -> TorqueFreeRow {
        let k = form.torque_free_weights();
        let row = k.transpose() * m;
        TorqueFreeRow { m21: Vector2::new(row[0], row[1]), m22: row[2], f2: k.dot(f) }
    }

    /// Forward dynamics: ν̇ = M*⁻¹ (B* τ − F*). NaN if M* is not positive
    /// definite (only for a non-finite state).
    pub fn accel(&self, form: Actuation, state: &RobotState, tau: &Vector2<f64>) -> Accel {
        self.accel_pushed(form, state, tau, 0.0)
    }

    /// The generalised force of a horizontal force `force_n` along the
    /// heading, acting at the body's centre of mass: its power is the force
    /// times the CoM's forward speed v + l cos α α̇ (the lateral part of the
    /// CoM's velocity is normal to it), so Q = F (r/2, r/2, l cos α).
    pub fn push_force(&self, alpha: f64, force_n: f64) -> Vector3<f64> {
        let r = self.params.r_m;
        force_n * Vector3::new(r / 2.0, r / 2.0, self.params.l_m * alpha.cos())
    }

    /// Forward dynamics with a push: ν̇ = M*⁻¹ (B* τ + Q − F*).
    pub fn accel_pushed(&self, form: Actuation, state: &RobotState, tau: &Vector2<f64>, force_n: f64) -> Accel {
        let alpha = state.alpha();
        let nu = state.nu();
        let m = self.mass_matrix(alpha);
        let mut rhs = form.input_matrix() * tau - self.bias(alpha, &nu);
        if force_n != 0.0 {
            rhs += self.push_force(alpha, force_n);
        }
        let nu_dot = match m.cholesky() {
            Some(chol) => chol.solve(&rhs),
            None => Vector3::repeat(f64::NAN),
        };
        Accel { eta_dot: Vector2::new(nu_dot[0], nu_dot[1]), alpha_ddot: nu_dot[2] }
    }

    /// d/dt of the full state: kinematics q̇ = G(q)η plus the dynamics.
    pub fn state_derivative(&self, form: Actuation, state: &RobotState, tau: &Vector2<f64>) -> SVector<f64, STATE_DIM> {
        self.state_derivative_pushed(form, state, tau, 0.0)
    }

    /// As [`Self::state_derivative`], with a push of `force_n` at the CoM.
    pub fn state_derivative_pushed(
        &self,
        form: Actuation,
        state: &RobotState,
        tau: &Vector2<f64>,
        force_n: f64,
    ) -> SVector<f64, STATE_DIM> {
        let a = self.accel_pushed(form, state, tau, force_n);
        let v = self.forward_speed(&state.eta);
        let theta = state.q[q_index::THETA];
        let (s, c) = theta.sin_cos();
        SVector::<f64, STATE_DIM>::from([
            v * c,
            v * s,
            self.yaw_rate(&state.eta),
            state.eta[0],
            state.eta[1],
            state.alpha_dot,
            a.eta_dot[0],
            a.eta_dot[1],
            a.alpha_ddot,
        ])
    }

    /// Kinetic energy ½ νᵀ M* ν [J].
    pub fn kinetic_energy(&self, state: &RobotState) -> f64 {
        let nu = state.nu();
        0.5 * nu.dot(&(self.mass_matrix(state.alpha()) * nu))
    }

    /// Potential energy of the body, m_b g l cos α, zero at the axle [J].
    pub fn potential_energy(&self, state: &RobotState) -> f64 {
        self.mbl * self.params.g_m_s2 * state.alpha().cos()
    }

    /// Total mechanical energy [J].
    pub fn energy(&self, state: &RobotState) -> f64 {
        self.kinetic_energy(state) + self.potential_energy(state)
    }

    /// Power delivered by the drives, νᵀ B* τ [W] (relative motor speed × torque
    /// in the body form).
    pub fn input_power(&self, form: Actuation, state: &RobotState, tau: &Vector2<f64>) -> f64 {
        state.nu().dot(&(form.input_matrix() * tau))
    }

    /// m_b l [kg m], the body's first moment about the axle.
    pub fn body_moment_kg_m(&self) -> f64 {
        self.mbl
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::Vector6;
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    fn random_state(rng: &mut ChaCha8Rng) -> RobotState {
        RobotState {
            q: Vector6::from_fn(|_, _| rng.gen_range(-3.0..3.0)),
            eta: Vector2::new(rng.gen_range(-20.0..20.0), rng.gen_range(-20.0..20.0)),
            alpha_dot: rng.gen_range(-10.0..10.0),
        }
    }

    fn models() -> [Model; 2] {
        [Model::new(RobotParams::nxtway_gs()), Model::new(RobotParams::cyberpod())]
    }

    /// dE/dt computed from the accelerations equals the drive power νᵀB*τ.
    #[test]
    fn power_balance_at_random_states() {
        let mut rng = ChaCha8Rng::seed_from_u64(7);
        for model in models() {
            for form in [Actuation::Paper, Actuation::Body] {
                for _ in 0..1000 {
                    let s = random_state(&mut rng);
                    let tau = Vector2::new(rng.gen_range(-5.0..5.0), rng.gen_range(-5.0..5.0));
                    let a = model.accel(form, &s, &tau);
                    let nu = s.nu();
                    let nu_dot = Vector3::new(a.eta_dot[0], a.eta_dot[1], a.alpha_ddot);
                    // dE/dt = νᵀ M ν̇ + ½ νᵀ (dM*/dα) ν α̇ + dV/dα α̇, dM*/dα in closed form:
                    // only J(α) (through K_I) and the cos α coupling depend on α.
                    let p = &model.params;
                    let (sa, ca) = s.alpha().sin_cos();
                    let dyaw = p.r_m * p.r_m / (4.0 * p.b_m * p.b_m) * 2.0 * sa * ca * model.k_i_kg_m2;
                    let dm12 = -model.body_moment_kg_m() * p.r_m * sa / 2.0;
                    let dm = Matrix3::new(dyaw, -dyaw, dm12, -dyaw, dyaw, dm12, dm12, dm12, 0.0);
                    let dv = -model.body_moment_kg_m() * model.params.g_m_s2 * s.alpha().sin();
                    let de_dt = nu.dot(&(model.mass_matrix(s.alpha()) * nu_dot))
                        + 0.5 * nu.dot(&(dm * nu)) * s.alpha_dot
                        + dv * s.alpha_dot;
                    let power = model.input_power(form, &s, &tau);
                    let scale = (nu.dot(&(model.mass_matrix(s.alpha()) * nu_dot)).abs())
                        .max(power.abs())
                        .max((dv * s.alpha_dot).abs())
                        .max(1e-12);
                    let rel = (de_dt - power).abs() / scale;
                    assert!(rel < 1e-9, "{form:?}: dE/dt {de_dt} vs power {power} (rel {rel:e})");
                }
            }
        }
    }

    /// With a push, dE/dt = νᵀB*τ + the push's power F (v + l cos α α̇):
    /// the generalised force is the push, nothing else.
    #[test]
    fn power_balance_with_a_push() {
        let mut rng = ChaCha8Rng::seed_from_u64(17);
        for model in models() {
            for form in [Actuation::Paper, Actuation::Body] {
                for _ in 0..300 {
                    let s = random_state(&mut rng);
                    let tau = Vector2::new(rng.gen_range(-5.0..5.0), rng.gen_range(-5.0..5.0));
                    let force: f64 = rng.gen_range(-50.0..50.0);
                    let a = model.accel_pushed(form, &s, &tau, force);
                    let free = model.accel(form, &s, &tau);
                    let nu = s.nu();
                    let m = model.mass_matrix(s.alpha());
                    let delta = Vector3::new(
                        a.eta_dot[0] - free.eta_dot[0],
                        a.eta_dot[1] - free.eta_dot[1],
                        a.alpha_ddot - free.alpha_ddot,
                    );
                    // The extra kinetic power ν·M Δν̇ is the push's power on the CoM.
                    let com_speed = model.forward_speed(&s.eta) + model.params.l_m * s.alpha().cos() * s.alpha_dot;
                    let want = force * com_speed;
                    let got = nu.dot(&(m * delta));
                    assert!((got - want).abs() <= 1e-9 * want.abs().max(1e-9), "{form:?}: {got} vs {want}");
                }
            }
        }
    }

    #[test]
    fn paper_form_coupling_matches_closed_form() {
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        for model in models() {
            let p = model.params;
            for _ in 0..100 {
                let alpha: f64 = rng.gen_range(-3.0..3.0);
                let m = model.mass_matrix(alpha);
                let lhs = Vector2::new(m[(2, 0)], m[(2, 1)]) / m[(2, 2)];
                let rhs = Vector2::repeat(alpha.cos() / model.i_p_kg_m2 * p.m_b_kg * p.l_m * p.r_m / 2.0);
                assert!((lhs - rhs).norm() <= 1e-15 * rhs.norm().max(1.0), "{lhs} vs {rhs}");
            }
        }
    }

    /// The body form's row from the weights equals the document's closed form.
    #[test]
    fn body_row_matches_closed_form() {
        let mut rng = ChaCha8Rng::seed_from_u64(5);
        for model in models() {
            let p = model.params;
            for _ in 0..100 {
                let s = random_state(&mut rng);
                let row = model.torque_free_row(Actuation::Body, s.alpha(), &s.nu());
                let (sa, ca) = s.alpha().sin_cos();
                let m21 = p.i_wa_kg_m2 + model.m0_kg * p.r_m * p.r_m / 2.0 + p.m_b_kg * p.l_m * p.r_m * ca / 2.0;
                let m22 = model.i_p_kg_m2 + p.m_b_kg * p.l_m * p.r_m * ca;
                let td = model.yaw_rate(&s.eta);
                let f2 = -sa
                    * (p.m_b_kg * p.g_m_s2 * p.l_m
                        + p.m_b_kg * p.l_m * p.r_m * (s.alpha_dot.powi(2) + td * td)
                        + model.k_i_kg_m2 * ca * td * td);
                assert!((row.m21 - Vector2::repeat(m21)).norm() < 1e-14 * m21.abs().max(1.0));
                assert!((row.m22 - m22).abs() < 1e-14 * m22.abs().max(1.0));
                assert!((row.f2 - f2).abs() < 1e-12 * f2.abs().max(1.0), "{} vs {f2}", row.f2);
            }
        }
    }

    /// The torque-free row holds for any torque, in its own form.
    #[test]
    fn torque_free_row_is_free_of_torque() {
        let mut rng = ChaCha8Rng::seed_from_u64(11);
        for model in models() {
            for form in [Actuation::Paper, Actuation::Body] {
                for _ in 0..100 {
                    let s = random_state(&mut rng);
                    let tau = Vector2::new(rng.gen_range(-5.0..5.0), rng.gen_range(-5.0..5.0));
                    let a = model.accel(form, &s, &tau);
                    let row = model.torque_free_row(form, s.alpha(), &s.nu());
                    let residual = row.m21.dot(&a.eta_dot) + row.m22 * a.alpha_ddot + row.f2;
                    let scale = (row.m21.dot(&a.eta_dot)).abs().max(row.f2.abs()).max(1e-9);
                    assert!(residual.abs() < 1e-10 * scale, "{form:?}: residual {residual}");
                }
            }
        }
    }
}
