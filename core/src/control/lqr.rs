//! The LQR baseline's design: the robot's model linearised about upright
//! and at rest, discretised for the control period (zero-order hold, as
//! the plant applies a torque), and the discrete-time Riccati equation
//! solved for the state feedback — the NXTway-GS model-based design's
//! structure, two decoupled channels:
//!
//! - forward: x_f = (φ̄, α, φ̄̇, α̇), φ̄ = (φ1 + φ2)/2 the mean wheel
//!   angle, input u_f with τ1 = τ2 = u_f;
//! - yaw: x_y = (θ, θ̇), input u_y with τ1 = +u_y, τ2 = −u_y (wheel 1 is
//!   the right one, so u_y > 0 turns left, θ̇ > 0).
//!
//! Upright and at rest the two decouple exactly (the coupling terms of the
//! dynamics are products of α, α̇, θ̇). The Jacobians are central
//! differences of the full model's forward dynamics, so the design holds
//! for either actuation form and any parameters — the controller's own
//! model, which need not be the plant's. Design time only: nothing here
//! runs on the tick.

use balbot_model::{Actuation, LqrWeights, Model, RobotState};
use nalgebra::{Complex, Matrix2, Matrix4, SMatrix, SVector, Vector2, Vector4};

/// Step of the central differences: small against every state's scale,
/// large against f64's resolution of the dynamics (error ~ h² · f''').
const JACOBIAN_STEP: f64 = 1e-6;
/// The Riccati iteration stops when no entry of P moves by more than this
/// share of P's largest entry.
const RICCATI_TOLERANCE: f64 = 1e-13;
/// ... or gives up after this many steps (a slow loop at a fast rate
/// needs ~10⁵; none of balbot's robots comes near).
const RICCATI_MAX_STEPS: usize = 2_000_000;

#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum LqrError {
    #[error("{0}")]
    Weights(#[from] balbot_model::ConfigError),
    #[error("the control period must be > 0, not {0} s")]
    Period(f64),
    #[error("the Riccati equation of the {channel} channel did not converge in {steps} steps (not stabilisable?)")]
    NoConvergence { channel: &'static str, steps: usize },
}

/// One channel's design: continuous model, discrete model, gain and the
/// closed loop's poles.
#[derive(Debug, Clone, PartialEq)]
pub struct Channel<const N: usize> {
    /// ẋ = A x + B u.
    pub a: SMatrix<f64, N, N>,
    pub b: SVector<f64, N>,
    /// x⁺ = Φ x + Γ u over one period.
    pub phi: SMatrix<f64, N, N>,
    pub gamma: SVector<f64, N>,
    /// u = −K x.
    pub k: SVector<f64, N>,
    /// Eigenvalues of Φ − Γ K (inside the unit circle) and their
    /// continuous-time equivalents ln(z)/T [1/s].
    pub poles_z: [Complex<f64>; N],
    pub poles_s: [Complex<f64>; N],
}

/// Both channels, for one model, form and period.
#[derive(Debug, Clone, PartialEq)]
pub struct LqrDesign {
    pub period_s: f64,
    pub forward: Channel<4>,
    pub yaw: Channel<2>,
}

/// Design the baseline for `model` in actuation `form` at `period_s`.
pub fn design(model: &Model, form: Actuation, period_s: f64, w: &LqrWeights) -> Result<LqrDesign, LqrError> {
    w.validate("the LQR design", "lqr")?;
    if !(period_s.is_finite() && period_s > 0.0) {
        return Err(LqrError::Period(period_s));
    }
    let (a_f, b_f) = forward_model(model, form);
    let (a_y, b_y) = yaw_model(model, form);
    Ok(LqrDesign {
        period_s,
        forward: channel("forward", a_f, b_f, w.q_forward_matrix(), w.r_forward, period_s)?,
        yaw: channel("yaw", a_y, b_y, w.q_yaw_matrix(), w.r_yaw, period_s)?,
    })
}

/// The state at (φ̄, α, φ̄̇, α̇, θ̇), heading and position zero.
fn state(model: &Model, phi: f64, alpha: f64, phi_dot: f64, alpha_dot: f64, theta_dot: f64) -> RobotState {
    let split = theta_dot * model.params.b_m / model.params.r_m;
    let mut s = RobotState { eta: Vector2::new(phi_dot + split, phi_dot - split), alpha_dot, ..RobotState::default() };
    s.q[3] = phi;
    s.q[4] = phi;
    s.q[5] = alpha;
    s
}

/// (φ̄̈, α̈) of the full model.
fn forward_accel(model: &Model, form: Actuation, x: &Vector4<f64>, u: f64) -> Vector2<f64> {
    let a = model.accel(form, &state(model, x[0], x[1], x[2], x[3], 0.0), &Vector2::repeat(u));
    Vector2::new(0.5 * (a.eta_dot[0] + a.eta_dot[1]), a.alpha_ddot)
}

/// θ̈ of the full model.
fn yaw_accel(model: &Model, form: Actuation, x: &Vector2<f64>, u: f64) -> f64 {
    let a = model.accel(form, &state(model, 0.0, 0.0, 0.0, 0.0, x[1]), &Vector2::new(u, -u));
    model.yaw_rate(&a.eta_dot)
}

fn forward_model(model: &Model, form: Actuation) -> (Matrix4<f64>, Vector4<f64>) {
    let h = JACOBIAN_STEP;
    let mut a = Matrix4::zeros();
    a[(0, 2)] = 1.0;
    a[(1, 3)] = 1.0;
    for j in 0..4 {
        let dx = Vector4::ith(j, h);
        let d = (forward_accel(model, form, &dx, 0.0) - forward_accel(model, form, &-dx, 0.0)) / (2.0 * h);
        a[(2, j)] = d[0];
        a[(3, j)] = d[1];
    }
    let d = (forward_accel(model, form, &Vector4::zeros(), h) - forward_accel(model, form, &Vector4::zeros(), -h))
        / (2.0 * h);
    (a, Vector4::new(0.0, 0.0, d[0], d[1]))
}

fn yaw_model(model: &Model, form: Actuation) -> (Matrix2<f64>, Vector2<f64>) {
    let h = JACOBIAN_STEP;
    let z = Vector2::zeros();
    let theta_dot = Vector2::new(0.0, h);
    let a11 = (yaw_accel(model, form, &theta_dot, 0.0) - yaw_accel(model, form, &-theta_dot, 0.0)) / (2.0 * h);
    let b1 = (yaw_accel(model, form, &z, h) - yaw_accel(model, form, &z, -h)) / (2.0 * h);
    (Matrix2::new(0.0, 1.0, 0.0, a11), Vector2::new(0.0, b1))
}

/// Zero-order-hold discretisation: exp([[A, B], [0, 0]] T) = [[Φ, Γ], [0, 1]].
pub fn discretise<const N: usize>(
    a: &SMatrix<f64, N, N>,
    b: &SVector<f64, N>,
    period_s: f64,
) -> (SMatrix<f64, N, N>, SVector<f64, N>) {
    let mut m = nalgebra::DMatrix::<f64>::zeros(N + 1, N + 1);
    m.view_mut((0, 0), (N, N)).copy_from(a);
    m.view_mut((0, N), (N, 1)).copy_from(b);
    let e = (m * period_s).exp();
    (e.fixed_view::<N, N>(0, 0).into_owned(), e.fixed_view::<N, 1>(0, N).into_owned())
}

/// The discrete-time algebraic Riccati equation
/// P = Q + ΦᵀPΦ − ΦᵀPΓ (R + ΓᵀPΓ)⁻¹ ΓᵀPΦ, by its recursion from P = Q
/// (which converges for a stabilisable, detectable pair), and the gain
/// K = (R + ΓᵀPΓ)⁻¹ ΓᵀPΦ.
pub fn solve_dare<const N: usize>(
    phi: &SMatrix<f64, N, N>,
    gamma: &SVector<f64, N>,
    q: &SMatrix<f64, N, N>,
    r: f64,
) -> Option<(SMatrix<f64, N, N>, SVector<f64, N>)> {
    let mut p = *q;
    for _ in 0..RICCATI_MAX_STEPS {
        let pg = p * gamma;
        let s = r + gamma.dot(&pg);
        let k = phi.transpose() * pg / s;
        let next = q + phi.transpose() * p * phi - k * pg.transpose() * phi;
        let next = (next + next.transpose()) * 0.5;
        let scale = next.amax().max(f64::MIN_POSITIVE);
        let moved = (next - p).amax();
        p = next;
        if !p.iter().all(|v| v.is_finite()) {
            return None;
        }
        if moved <= RICCATI_TOLERANCE * scale {
            let pg = p * gamma;
            let k = (phi.transpose() * pg) / (r + gamma.dot(&pg));
            return Some((p, k));
        }
    }
    None
}

fn channel<const N: usize>(
    name: &'static str,
    a: SMatrix<f64, N, N>,
    b: SVector<f64, N>,
    q: SMatrix<f64, N, N>,
    r: f64,
    period_s: f64,
) -> Result<Channel<N>, LqrError> {
    let (phi, gamma) = discretise(&a, &b, period_s);
    let (_, k) =
        solve_dare(&phi, &gamma, &q, r).ok_or(LqrError::NoConvergence { channel: name, steps: RICCATI_MAX_STEPS })?;
    let closed = phi - gamma * k.transpose();
    let z = nalgebra::DMatrix::from_column_slice(N, N, closed.as_slice()).complex_eigenvalues();
    let poles_z: [Complex<f64>; N] = std::array::from_fn(|i| z[i]);
    let poles_s = poles_z.map(|z| z.ln() / period_s);
    Ok(Channel { a, b, phi, gamma, k, poles_z, poles_s })
}

/// Where the baseline holds the robot: a mean wheel angle and speed, a
/// lean and its rate, a heading and a yaw rate, and the forward torque the
/// linear model needs on that path (all zero: stand still upright).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct LqrReference {
    pub phi_rad: f64,
    pub phi_dot_rad_s: f64,
    pub alpha_rad: f64,
    pub alpha_dot_rad_s: f64,
    pub theta_rad: f64,
    pub theta_dot_rad_s: f64,
    /// Feed-forward u_f [N·m].
    pub u_ff_nm: f64,
}

/// The baseline's control law: u_f = u_ff − K_f (x_f − x_f,ref),
/// u_y = −K_y (x_y − x_y,ref), τ1 = u_f + u_y, τ2 = u_f − u_y. Pure and
/// total: a non-finite state or reference gets zero torque.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LqrLaw {
    k_forward: Vector4<f64>,
    k_yaw: Vector2<f64>,
    /// r / (2b) of the controller's model: θ̇ = r (η1 − η2) / (2b) [m/m].
    yaw_per_wheel_speed: f64,
}

impl LqrLaw {
    /// The law of `design`, made for `model` (the controller's).
    pub fn new(design: &LqrDesign, model: &Model) -> Self {
        let yaw_per_wheel_speed = model.params.r_m / (2.0 * model.params.b_m);
        Self { k_forward: design.forward.k, k_yaw: design.yaw.k, yaw_per_wheel_speed }
    }

    /// Wheel torques (τ1, τ2) for `s` against `reference` [N·m].
    pub fn torque(&self, s: &RobotState, reference: &LqrReference) -> Vector2<f64> {
        let phi = 0.5 * (s.q[3] + s.q[4]);
        let phi_dot = 0.5 * (s.eta[0] + s.eta[1]);
        let theta_dot = self.yaw_per_wheel_speed * (s.eta[0] - s.eta[1]);
        let x_f = Vector4::new(
            phi - reference.phi_rad,
            s.q[5] - reference.alpha_rad,
            phi_dot - reference.phi_dot_rad_s,
            s.alpha_dot - reference.alpha_dot_rad_s,
        );
        let x_y = Vector2::new(s.q[2] - reference.theta_rad, theta_dot - reference.theta_dot_rad_s);
        let (u_f, u_y) = (reference.u_ff_nm - self.k_forward.dot(&x_f), -self.k_yaw.dot(&x_y));
        let tau = Vector2::new(u_f + u_y, u_f - u_y);
        if tau.iter().all(|t| t.is_finite()) {
            tau
        } else {
            Vector2::zeros()
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use balbot_model::RobotParams;

    fn weights() -> LqrWeights {
        LqrWeights::bryson(&RobotParams::nxtway_gs())
    }

    /// A scalar system: the Riccati equation is a quadratic,
    /// p² b² − p (a² − 1) r − ... solved in closed form.
    #[test]
    fn the_riccati_solution_of_a_scalar_system_is_the_quadratics_root() {
        let (a, b, q, r) = (1.05_f64, 0.1_f64, 2.0_f64, 0.5_f64);
        // p = q + a²p − a²b²p²/(r + b²p)  ⇔  b² p² + (r(1 − a²) − q b²) p − q r = 0.
        let (qa, qb, qc) = (b * b, r * (1.0 - a * a) - q * b * b, -q * r);
        let p_exact = (-qb + (qb * qb - 4.0 * qa * qc).sqrt()) / (2.0 * qa);
        let (p, k) =
            solve_dare(&SMatrix::<f64, 1, 1>::new(a), &SVector::<f64, 1>::new(b), &SMatrix::<f64, 1, 1>::new(q), r)
                .unwrap();
        assert!((p[0] - p_exact).abs() < 1e-9 * p_exact, "{} vs {p_exact}", p[0]);
        assert!((k[0] - a * b * p_exact / (r + b * b * p_exact)).abs() < 1e-9);
        assert!((a - b * k[0]).abs() < 1.0, "the closed loop is stable");
    }

    #[test]
    fn a_double_integrator_discretises_to_its_closed_form() {
        let a = Matrix2::new(0.0, 1.0, 0.0, 0.0);
        let b = Vector2::new(0.0, 1.0);
        let t = 0.01;
        let (phi, gamma) = discretise(&a, &b, t);
        assert!((phi - Matrix2::new(1.0, t, 0.0, 1.0)).amax() < 1e-15);
        assert!((gamma - Vector2::new(t * t / 2.0, t)).amax() < 1e-15);
    }

    /// The linearisation predicts the full model's accelerations near
    /// upright to second order.
    #[test]
    fn the_linear_model_matches_the_full_one_near_upright() {
        let model = Model::new(RobotParams::nxtway_gs());
        for form in [Actuation::Paper, Actuation::Body] {
            let (a, b) = forward_model(&model, form);
            for eps in [1e-3, 1e-4] {
                let x = Vector4::new(0.3, 1.0, -0.5, 0.7) * eps;
                let u = 0.2 * eps;
                let full = forward_accel(&model, form, &x, u);
                let lin = a * x + b * u;
                let err = (Vector2::new(lin[2], lin[3]) - full).amax();
                assert!(err < 50.0 * eps * eps, "{form:?} eps {eps}: {err:e}");
            }
            // Upright, a pendulum: tilting accelerates the tilt; the wheel
            // angle itself does nothing.
            assert!(a[(3, 1)] > 0.0 && a[(2, 0)] == 0.0 && a[(3, 0)] == 0.0, "{a}");
        }
    }

    #[test]
    fn both_published_robots_get_a_stable_closed_loop_in_either_form() {
        for params in [RobotParams::nxtway_gs(), RobotParams::cyberpod()] {
            let model = Model::new(params);
            for form in [Actuation::Paper, Actuation::Body] {
                let d = design(&model, form, 1e-3, &weights()).unwrap();
                let poles: Vec<String> =
                    d.forward.poles_s.iter().map(|p| format!("{:.3}{:+.3}i", p.re, p.im)).collect();
                println!(
                    "{form:?}: K_forward {:.4?}, poles {poles:?} 1/s; K_yaw {:.4?}",
                    d.forward.k.as_slice(),
                    d.yaw.k.as_slice()
                );
                let open = d.forward.a.complex_eigenvalues();
                assert!(open.iter().any(|l| l.re > 0.1), "upright is unstable open loop: {open}");
                for z in d.forward.poles_z.iter().chain(&d.yaw.poles_z) {
                    assert!(z.norm() < 1.0, "{form:?}: closed-loop pole {z} outside the unit circle");
                }
                // u = −K x: a forward lean is caught by driving forward.
                assert!(d.forward.k[1] < 0.0, "{form:?}: K = {}", d.forward.k);
            }
        }
    }

    #[test]
    fn the_law_is_total_and_pushes_a_forward_lean_forward() {
        let model = Model::new(RobotParams::nxtway_gs());
        let law = LqrLaw::new(&design(&model, Actuation::Body, 1e-3, &weights()).unwrap(), &model);
        let mut s = RobotState::default();
        s.q[5] = 0.05;
        let tau = law.torque(&s, &LqrReference::default());
        assert!(tau[0] > 0.0 && tau[0] == tau[1], "{tau}");
        assert_eq!(law.torque(&s, &LqrReference { alpha_rad: 0.05, ..Default::default() }), Vector2::zeros());
        s.alpha_dot = f64::NAN;
        assert_eq!(law.torque(&s, &LqrReference::default()), Vector2::zeros());
    }

    #[test]
    fn bad_weights_are_refused_by_name() {
        let model = Model::new(RobotParams::nxtway_gs());
        let mut w = weights();
        w.r_forward = 0.0;
        assert!(
            matches!(design(&model, Actuation::Body, 1e-3, &w), Err(LqrError::Weights(e)) if e.key == "lqr.r_forward")
        );
        assert!(matches!(design(&model, Actuation::Body, 0.0, &weights()), Err(LqrError::Period(_))));
    }
}
