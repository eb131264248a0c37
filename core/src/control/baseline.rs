//! The LQR baseline as a sampled controller: the reference it regulates to
//! and the law of [`crate::control::lqr`] around it, stepped once per period like
//! the paper's law, with no allocation and no clock.
//!
//! Two sources of reference, as for the paper's law:
//!
//! - **α_d(t)** (a waveform): the forward channel tracks the lean with the
//!   linear model's feed-forward. With α_ref = α_d, α̇_ref = α̇_d, the α̈ row
//!   of ẋ = A x + B u gives the torque u_ff = (α̈_d − A₃·x_ref)/B₃ that
//!   holds the linear model on that lean, and the φ̄̈ row the wheels'
//!   acceleration φ̄̈_ref = A₂·x_ref + B₂ u_ff, integrated (forward Euler,
//!   as η_r is) into φ̄̇_ref, φ̄_ref. Then u_f = u_ff − K_f (x_f − x_ref):
//!   exact tracking for the linear model, the paper's claim under test for
//!   the real one. α_d ≡ 0 reduces it to holding the start position.
//! - **the outer loops** ([`crate::control::motion::Motion`]): their reference path
//!   and the robot's errors from it, as the NXTway-GS's design takes a
//!   speed and a turn: φ̄_ref = φ̄ + e_x/r, φ̄̇_ref = v_ref cos e_θ / r,
//!   θ_ref = θ + e_θ, θ̇_ref = ω_ref + k_y v_ref e_y (the cross-track
//!   correction of the paper law's Kanayama tracker), and the reference's
//!   shaped acceleration as feed-forward through the linear model: the
//!   lean α_ref and torque u_ff that give φ̄̈ = a_ff/r with α̈ = 0 (the
//!   linearised form of the paper law's lean map).

use crate::control::law::{LawOutput, LawStatus};
use crate::control::lqr::{LqrDesign, LqrLaw, LqrReference};
use crate::control::motion::Tracking;
use balbot_model::{Model, RobotState, WaveSample};
use nalgebra::{Vector2, Vector4};

/// State between periods. `step_*` are allocation-free and pure in
/// (self, state, t).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LqrController {
    law: LqrLaw,
    /// Rows φ̄̈ and α̈ of the forward channel's continuous model: (A₂, B₂), (A₃, B₃).
    row_phi: (Vector4<f64>, f64),
    row_alpha: (Vector4<f64>, f64),
    /// Wheel radius r and half track b of the controller's model [m].
    r_m: f64,
    b_m: f64,
    reference: LqrReference,
    /// φ̄̈_ref of the last period [rad/s²].
    phi_ddot_ref: f64,
    t_prev_s: f64,
    initialised: bool,
}

impl LqrController {
    /// The controller of `design`, made for `model` (the controller's own).
    pub fn new(design: &LqrDesign, model: &Model) -> Self {
        let (a, b) = (&design.forward.a, &design.forward.b);
        Self {
            law: LqrLaw::new(design, model),
            row_phi: (a.row(2).transpose(), b[2]),
            row_alpha: (a.row(3).transpose(), b[3]),
            r_m: model.params.r_m,
            b_m: model.params.b_m,
            reference: LqrReference::default(),
            phi_ddot_ref: 0.0,
            t_prev_s: 0.0,
            initialised: false,
        }
    }

    /// Forget the reference: the next state restarts it from the robot.
    pub fn reset(&mut self) {
        self.initialised = false;
    }

    pub fn is_initialised(&self) -> bool {
        self.initialised
    }

    pub fn reference(&self) -> &LqrReference {
        &self.reference
    }

    /// Time since the last period, starting the reference from `s` at the first.
    fn advance(&mut self, s: &RobotState, t_s: f64) -> f64 {
        if !self.initialised {
            self.reference = LqrReference { phi_rad: mean_wheel(s), theta_rad: s.q[2], ..LqrReference::default() };
            self.phi_ddot_ref = 0.0;
            self.t_prev_s = t_s;
            self.initialised = true;
            return 0.0;
        }
        let dt = (t_s - self.t_prev_s).max(0.0);
        self.t_prev_s = t_s;
        dt
    }

    /// A period tracking the lean α_d(t) (value and two derivatives).
    pub fn step_lean(&mut self, s: &RobotState, t_s: f64, alpha_d: &WaveSample) -> LawOutput {
        if !(s.is_finite() && t_s.is_finite()) {
            return LawOutput { status: LawStatus::NonFiniteInput, ..LawOutput::default() };
        }
        let dt = self.advance(s, t_s);
        let r = &mut self.reference;
        r.phi_rad += r.phi_dot_rad_s * dt;
        r.phi_dot_rad_s += self.phi_ddot_ref * dt;
        r.alpha_rad = alpha_d.value;
        r.alpha_dot_rad_s = alpha_d.d1;
        let x_ref = Vector4::new(r.phi_rad, r.alpha_rad, r.phi_dot_rad_s, r.alpha_dot_rad_s);
        r.u_ff_nm = (alpha_d.d2 - self.row_alpha.0.dot(&x_ref)) / self.row_alpha.1;
        self.phi_ddot_ref = self.row_phi.0.dot(&x_ref) + self.row_phi.1 * r.u_ff_nm;
        self.output(s, alpha_d.value)
    }

    /// A period following the outer loops' reference path.
    pub fn step_path(&mut self, s: &RobotState, t_s: f64, track: &Tracking, cross_track_gain: f64) -> LawOutput {
        if !(s.is_finite() && t_s.is_finite()) {
            return LawOutput { status: LawStatus::NonFiniteInput, ..LawOutput::default() };
        }
        self.advance(s, t_s);
        let p = &track.reference;
        let r_m = self.r_m;
        let phi_rad = mean_wheel(s) + track.e_x_m / r_m;
        let phi_dot_rad_s = p.v_m_s * track.e_theta_rad.cos() / r_m;
        let (alpha_rad, u_ff_nm) = self.lean_for(phi_rad, phi_dot_rad_s, p.accel_ff_m_s2 / r_m);
        self.reference = LqrReference {
            phi_rad,
            phi_dot_rad_s,
            alpha_rad,
            alpha_dot_rad_s: 0.0,
            theta_rad: s.q[2] + track.e_theta_rad,
            theta_dot_rad_s: p.omega_rad_s + cross_track_gain * p.v_m_s * track.e_y_m,
            u_ff_nm,
        };
        self.output(s, alpha_rad)
    }

    /// The steady lean and torque with which the linear model accelerates
    /// its wheels at `phi_ddot` (α̈ = 0): the rows of φ̄̈ and α̈ solved for
    /// (α, u) — the linearised lean map. (0, 0) where they are singular.
    fn lean_for(&self, phi_rad: f64, phi_dot_rad_s: f64, phi_ddot: f64) -> (f64, f64) {
        let ((a2, b2), (a3, b3)) = (self.row_phi, self.row_alpha);
        let rest = |a: &Vector4<f64>| a[0] * phi_rad + a[2] * phi_dot_rad_s;
        // [a2α b2; a3α b3] (α, u) = (φ̄̈ − rest₂, −rest₃).
        let det = a2[1] * b3 - b2 * a3[1];
        if det.abs() < f64::EPSILON * (a2[1] * b3).abs().max(1.0) {
            return (0.0, 0.0);
        }
        let (r2, r3) = (phi_ddot - rest(&a2), -rest(&a3));
        ((r2 * b3 - b2 * r3) / det, (a2[1] * r3 - a3[1] * r2) / det)
    }

    fn output(&self, s: &RobotState, alpha_d_rad: f64) -> LawOutput {
        let tau_nm = self.law.torque(s, &self.reference);
        let r = &self.reference;
        let split = r.theta_dot_rad_s * self.b_m / self.r_m;
        let eta_ref = Vector2::new(r.phi_dot_rad_s + split, r.phi_dot_rad_s - split);
        let finite = tau_nm.iter().all(|t| t.is_finite()) && r.u_ff_nm.is_finite();
        LawOutput {
            tau_nm: if finite { tau_nm } else { Vector2::zeros() },
            eta_r_dot: Vector2::zeros(),
            e_alpha_rad: s.q[5] - alpha_d_rad,
            e_eta_rad_s: s.eta - eta_ref,
            alpha_d_rad,
            status: if finite { LawStatus::Ok } else { LawStatus::NonFiniteOutput },
        }
    }
}

/// φ̄ = (φ1 + φ2)/2 [rad].
fn mean_wheel(s: &RobotState) -> f64 {
    0.5 * (s.q[3] + s.q[4])
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::control::lqr::design;
    use balbot_model::{Actuation, LqrWeights, RobotParams};

    fn controller() -> LqrController {
        let params = RobotParams::nxtway_gs();
        let model = Model::new(params);
        LqrController::new(&design(&model, Actuation::Body, 1e-3, &LqrWeights::bryson(&params)).unwrap(), &model)
    }

    /// The feed-forward holds the linear model exactly on the lean: its α̈
    /// row returns α̈_d, and the wheels' reference accelerates as the row
    /// of φ̄̈ says.
    #[test]
    fn the_feed_forward_satisfies_the_linear_model_on_the_reference() {
        let mut c = controller();
        let s = RobotState::default();
        let lean = WaveSample { value: 0.1, d1: 0.2, d2: -0.3 };
        c.step_lean(&s, 0.0, &lean);
        let r = *c.reference();
        let x_ref = Vector4::new(r.phi_rad, r.alpha_rad, r.phi_dot_rad_s, r.alpha_dot_rad_s);
        let alpha_ddot = c.row_alpha.0.dot(&x_ref) + c.row_alpha.1 * r.u_ff_nm;
        assert!((alpha_ddot - lean.d2).abs() < 1e-12, "{alpha_ddot}");
        // A forward lean is held by accelerating forward.
        assert!(c.phi_ddot_ref > 0.0, "{}", c.phi_ddot_ref);
        c.step_lean(&s, 0.01, &lean);
        assert!((c.reference().phi_dot_rad_s - 0.01 * c.phi_ddot_ref).abs() < 1e-9 * c.phi_ddot_ref.abs().max(1.0));
    }

    /// The path's feed-forward is a steady state of the linear model: it
    /// accelerates the wheels as asked and leaves α̈ at zero; a forward
    /// acceleration leans forward.
    #[test]
    fn the_lean_for_an_acceleration_holds_the_linear_model_steady() {
        let c = controller();
        let (alpha, u) = c.lean_for(0.3, 2.0, 5.0);
        let x = Vector4::new(0.3, alpha, 2.0, 0.0);
        assert!((c.row_phi.0.dot(&x) + c.row_phi.1 * u - 5.0).abs() < 1e-9);
        assert!((c.row_alpha.0.dot(&x) + c.row_alpha.1 * u).abs() < 1e-9);
        assert!(alpha > 0.0, "{alpha}");
    }

    #[test]
    fn on_its_reference_the_feedback_is_zero_and_a_bad_state_gets_no_torque() {
        let mut c = controller();
        let mut s = RobotState::default();
        let out = c.step_lean(&s, 0.0, &WaveSample::default());
        assert_eq!(out.tau_nm, Vector2::zeros());
        assert_eq!(out.status, LawStatus::Ok);
        s.alpha_dot = f64::NAN;
        let out = c.step_lean(&s, 0.001, &WaveSample::default());
        assert_eq!((out.status, out.tau_nm), (LawStatus::NonFiniteInput, Vector2::zeros()));
    }
}
