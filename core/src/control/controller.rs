//! The sampled controller: the scenario's law once per control period —
//! the paper's, with η_r held as controller state and advanced by forward
//! Euler over the measured interval (consistent with the plant's
//! zero-order hold of the torque), or the LQR baseline with its reference.

use crate::control::baseline::LqrController;
use crate::control::law::{Law, LawOutput, LawStatus};
use crate::control::lqr::{design, LqrError};
use crate::control::motion::{Motion, MotionOutput};
use balbot_model::{ControllerKind, Model, RobotState, Scenario, WaveSample, Waveform};
use nalgebra::Vector2;

/// Where α_d comes from.
#[derive(Debug, Clone, PartialEq)]
pub enum Source {
    /// A function of time: the paper's set-up.
    Waveform(Waveform),
    /// The outer loops, from a motion goal (they also steer).
    Motion(Box<Motion>),
}

/// The law that turns a state into torque.
#[derive(Debug, Clone, PartialEq)]
pub enum Kind {
    Paper(Law),
    Lqr(LqrController),
}

/// Controller state between samples. `step` is allocation-free and pure in
/// (self, state, t): no clock, no I/O.
#[derive(Debug, Clone, PartialEq)]
pub struct Controller {
    kind: Kind,
    source: Source,
    eta_r: Vector2<f64>,
    eta_r_dot: Vector2<f64>,
    t_prev_s: f64,
    initialised: bool,
    /// The outer loops' part of the last step.
    motion_out: Option<MotionOutput>,
}

impl Controller {
    pub fn new(law: Law, reference: Waveform) -> Self {
        Self::with_source(Kind::Paper(law), Source::Waveform(reference))
    }

    pub fn with_source(kind: Kind, source: Source) -> Self {
        Self {
            kind,
            source,
            eta_r: Vector2::zeros(),
            eta_r_dot: Vector2::zeros(),
            t_prev_s: 0.0,
            initialised: false,
            motion_out: None,
        }
    }

    /// The scenario's controller, or None for an open-loop scenario; an
    /// LQR design that does not converge is an error.
    pub fn for_scenario(scenario: &Scenario) -> Result<Option<Self>, LqrError> {
        let Some(spec) = scenario.spec.controller.as_ref() else { return Ok(None) };
        // The controller's model: the plant's robot unless `[controller.model]` says otherwise.
        let model = Model::new(scenario.controller_robot);
        let kind = match spec.kind {
            ControllerKind::Paper => {
                Kind::Paper(Law::new(model, scenario.actuation(), scenario.row_form(), spec.paper_gains()))
            }
            ControllerKind::Lqr => {
                let weights = spec.lqr_weights(&scenario.controller_robot);
                let design = design(&model, scenario.actuation(), scenario.spec.control_period_s, &weights)?;
                Kind::Lqr(LqrController::new(&design, &model))
            }
        };
        let source = match (spec.reference, Motion::for_scenario(scenario)) {
            (_, Some(motion)) => Source::Motion(Box::new(motion)),
            (Some(waveform), None) => Source::Waveform(waveform),
            // Validation gives every closed-loop scenario one of the two.
            (None, None) => Source::Waveform(Waveform::Constant { value: 0.0 }),
        };
        Ok(Some(Self::with_source(kind, source)))
    }

    pub fn source(&self) -> &Source {
        &self.source
    }

    /// The outer loops, when α_d comes from them.
    pub fn motion(&self) -> Option<&Motion> {
        match &self.source {
            Source::Motion(m) => Some(m),
            Source::Waveform(_) => None,
        }
    }

    /// The outer loops, when α_d comes from them.
    pub fn motion_mut(&mut self) -> Option<&mut Motion> {
        match &mut self.source {
            Source::Motion(m) => Some(m),
            Source::Waveform(_) => None,
        }
    }

    /// The outer loops' references and outputs of the last step.
    pub fn motion_output(&self) -> Option<MotionOutput> {
        self.motion_out
    }

    pub fn kind(&self) -> &Kind {
        &self.kind
    }

    /// η_r (the LQR's reference) is set: a valid state was seen since the last reset.
    pub fn is_initialised(&self) -> bool {
        match &self.kind {
            Kind::Paper(_) => self.initialised,
            Kind::Lqr(c) => c.is_initialised(),
        }
    }

    /// η_r [rad/s] after the last step.
    pub fn eta_r(&self) -> Vector2<f64> {
        self.eta_r
    }

    /// Forget η_r and the outer loops' state: the next valid state
    /// re-initialises both (after a plant restart or a gap in the samples).
    pub fn reset(&mut self) {
        self.reset_law();
        if let Some(m) = self.motion_mut() {
            m.reset();
        }
    }

    /// The operator's stop: the outer loops stop where their reference gets
    /// to (shaped by their limits) and hold; a pendulum reference becomes
    /// upright (α_d = 0), which the law reaches by its own dynamics.
    pub fn stop(&mut self) {
        match &mut self.source {
            Source::Motion(m) => m.stop(),
            Source::Waveform(w) => *w = Waveform::Constant { value: 0.0 },
        }
    }

    /// Forget η_r only: the next valid state re-initialises it, while the
    /// outer loops keep their goal, reference and learnt bias (a brief
    /// safe mode, after which the robot should hold the same place).
    pub fn reset_law(&mut self) {
        self.initialised = false;
        self.eta_r_dot = Vector2::zeros();
        if let Kind::Lqr(c) = &mut self.kind {
            c.reset();
        }
    }

    /// One control period: the state measured at plant time `t_s`.
    pub fn step(&mut self, state: &RobotState, t_s: f64) -> LawOutput {
        if let Kind::Lqr(c) = &mut self.kind {
            return match &mut self.source {
                Source::Waveform(w) => c.step_lean(state, t_s, &w.sample(t_s)),
                Source::Motion(m) => {
                    if !(state.is_finite() && t_s.is_finite()) {
                        return LawOutput { status: LawStatus::NonFiniteInput, ..LawOutput::default() };
                    }
                    let track = m.track(state, t_s);
                    self.motion_out = Some(MotionOutput {
                        alpha_d: WaveSample::default(),
                        yaw: 0.0,
                        reference: track.reference,
                        capped_commands: m.capped_commands(),
                    });
                    c.step_path(state, t_s, &track, m.gains().cross_track)
                }
            };
        }
        if !(state.is_finite() && t_s.is_finite()) {
            return LawOutput { status: LawStatus::NonFiniteInput, ..LawOutput::default() };
        }
        if !self.initialised {
            // η_r(0) = η(0): a symmetric mismatch would decay as e^(−K_m t),
            // an asymmetric one would leave a permanent turn.
            self.eta_r = state.eta;
            self.eta_r_dot = Vector2::zeros();
            self.t_prev_s = t_s;
            self.initialised = true;
        } else if t_s > self.t_prev_s {
            self.eta_r += self.eta_r_dot * (t_s - self.t_prev_s);
            self.t_prev_s = t_s;
        }
        let (reference, yaw) = match &mut self.source {
            Source::Waveform(w) => (w.sample(t_s), 0.0),
            Source::Motion(m) => {
                let out = m.step(state, t_s, (self.eta_r[0] - self.eta_r[1]) / 2.0);
                self.motion_out = Some(out);
                (out.alpha_d, out.yaw)
            }
        };
        let Kind::Paper(law) = &self.kind else { return LawOutput::default() };
        let out = law.evaluate_steered(state, &self.eta_r, &reference, yaw);
        self.eta_r_dot = out.eta_r_dot;
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use balbot_model::{Actuation, Gains, Model, RobotParams, Scenario};

    fn controller() -> Controller {
        let law = Law::new(Model::new(RobotParams::nxtway_gs()), Actuation::Body, Actuation::Body, Gains::PAPER);
        Controller::new(law, Waveform::Constant { value: 0.1 })
    }

    #[test]
    fn eta_r_starts_at_eta_and_integrates_its_derivative() {
        let mut c = controller();
        let s = RobotState { eta: Vector2::new(1.0, -1.0), ..Default::default() };
        let out0 = c.step(&s, 2.0);
        assert_eq!(c.eta_r(), s.eta);
        assert_eq!(out0.e_eta_rad_s, Vector2::zeros());
        c.step(&s, 2.001);
        assert!((c.eta_r() - (s.eta + out0.eta_r_dot * (2.001 - 2.0))).norm() < 1e-15);
    }

    /// A safe-mode blip restarts η_r but not the outer loops: the hold point
    /// stays where it was, though the robot drifted meanwhile.
    #[test]
    fn a_law_reset_keeps_the_outer_loops_goal() {
        let scenario = Scenario::builtin("hold-position-real").unwrap().unwrap();
        let mut c = Controller::for_scenario(&scenario).unwrap().unwrap();
        let mut s = RobotState::default();
        for k in 0..100 {
            c.step(&s, k as f64 * 1e-3);
        }
        let before = c.motion_output().unwrap().reference;
        s.q[0] = 0.05; // drifted 5 cm during the blip
        c.reset_law();
        c.step(&s, 0.1);
        assert!(c.is_initialised() && c.eta_r() == s.eta);
        let after = c.motion_output().unwrap().reference;
        assert!((after.x_m - before.x_m).abs() < 1e-6, "the hold point stays: {before:?} → {after:?}");
        c.reset();
        c.step(&s, 0.101);
        assert!((c.motion_output().unwrap().reference.x_m - 0.05).abs() < 1e-9, "a full reset starts from the robot");
    }

    #[test]
    fn non_finite_time_or_state_is_rejected_without_corrupting_eta_r() {
        let mut c = controller();
        let s = RobotState::default();
        c.step(&s, 0.0);
        let before = c.eta_r();
        assert_eq!(c.step(&s, f64::NAN).status, LawStatus::NonFiniteInput);
        let mut bad = s;
        bad.eta[0] = f64::NAN;
        let out = c.step(&bad, 0.001);
        assert_eq!(out.status, LawStatus::NonFiniteInput);
        assert_eq!(out.tau_nm, Vector2::zeros());
        assert_eq!(c.eta_r(), before);
    }
}
