//! The evaluation's matrix: controllers × references × robots × model
//! mismatch, each cell a scenario built from the built-ins, so every cell
//! runs exactly what `balbot sim` would run on that file.

use balbot_model::mismatch::{ControllerModelSpec, Scale};
use balbot_model::scenario::{RobotSource, ScenarioSpec};
use balbot_model::{ConfigError, ControlMode, ControllerKind, Scenario, Waveform};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// The initial tilts of the region-of-attraction sweep [rad].
pub const TILTS_RAD: [f64; 14] = [0.05, 0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8, 0.9, 1.0, 1.1, 1.2, 1.3];
pub const QUICK_TILTS_RAD: [f64; 5] = [0.05, 0.3, 0.6, 0.9, 1.3];
/// How long a tilt is given to recover [s].
const TILT_DURATION_S: f64 = 5.0;
/// The push case: the hold scenario cut to this, its push moved to `PUSH_AT_S`.
const PUSH_DURATION_S: f64 = 8.0;
const PUSH_AT_S: f64 = 2.0;
/// Random mismatch: each parameter's factor drawn uniformly within ±this.
pub const RANDOM_SPREAD: f64 = 0.2;
pub const RANDOM_DRAWS: u32 = 10;
pub const QUICK_RANDOM_DRAWS: u32 = 2;
/// The seed of draw 0; draw i uses `RANDOM_SEED + i`.
pub const RANDOM_SEED: u64 = 20;

/// A robot as the evaluation runs it.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Robot {
    NxtIdeal,
    NxtReal,
    CyberpodIdeal,
    CyberpodReal,
}

impl Robot {
    pub const ALL: [Robot; 4] = [Robot::NxtIdeal, Robot::NxtReal, Robot::CyberpodIdeal, Robot::CyberpodReal];

    pub fn name(self) -> &'static str {
        match self {
            Robot::NxtIdeal => "nxtway-gs ideal",
            Robot::NxtReal => "nxtway-gs real",
            Robot::CyberpodIdeal => "cyberpod ideal",
            Robot::CyberpodReal => "cyberpod real",
        }
    }

    /// Ideal: the published parameters, perfect drives and sensors (limits
    /// judged, not applied). Real: drive limits, lag and delay, encoders,
    /// and a raw IMU read through the plant's estimator.
    fn preset(self) -> &'static str {
        match self {
            Robot::NxtIdeal => "nxtway-gs",
            Robot::NxtReal => "nxtway-gs-imu",
            Robot::CyberpodIdeal => "cyberpod",
            Robot::CyberpodReal => "cyberpod-imu",
        }
    }

    fn realistic(self) -> bool {
        matches!(self, Robot::NxtReal | Robot::CyberpodReal)
    }

    fn is_cyberpod(self) -> bool {
        matches!(self, Robot::CyberpodIdeal | Robot::CyberpodReal)
    }
}

/// What the controller is asked to do.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Reference {
    /// The paper's Fig. 2: α_d = π/3 from upright.
    Lean,
    /// The paper's Fig. 3: α_d = 0.05 sin(t/10).
    Sine,
    /// Upright (α_d = 0) from an initial tilt [rad].
    Tilt(f64),
    /// Hold the spot through a push (the outer loops).
    Push,
    /// Speed steps (the outer loops).
    Velocity,
    /// A figure eight (the outer loops).
    FigureEight,
}

impl Reference {
    pub fn name(&self) -> String {
        match self {
            Reference::Lean => "lean pi/3".into(),
            Reference::Sine => "sine".into(),
            Reference::Tilt(a) => format!("tilt {a:.2}"),
            Reference::Push => "push".into(),
            Reference::Velocity => "velocity steps".into(),
            Reference::FigureEight => "figure eight".into(),
        }
    }

    /// The outer loops run it (its error is a position, not only a lean).
    pub fn is_motion(&self) -> bool {
        matches!(self, Reference::Push | Reference::Velocity | Reference::FigureEight)
    }

    /// The references of a matrix, tilts last.
    pub fn all(quick: bool) -> Vec<Reference> {
        let tilts: &[f64] = if quick { &QUICK_TILTS_RAD } else { &TILTS_RAD };
        let mut refs =
            vec![Reference::Lean, Reference::Sine, Reference::Push, Reference::Velocity, Reference::FigureEight];
        refs.extend(tilts.iter().map(|&a| Reference::Tilt(a)));
        refs
    }
}

/// How the controller's model differs from the plant's.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Mismatch {
    /// The body's mass, centre-of-mass height and pitch inertia — what a
    /// payload or a battery moves — all scaled by 1 + this (0: exact).
    Body(f64),
    /// Every parameter scaled by its own factor within ±[`RANDOM_SPREAD`],
    /// drawn from seed `RANDOM_SEED + n`.
    Random(u32),
}

impl Mismatch {
    pub fn name(&self) -> String {
        match self {
            Mismatch::Body(s) if *s == 0.0 => "exact".into(),
            Mismatch::Body(s) => format!("body {:+.0} %", s * 100.0),
            Mismatch::Random(n) => format!("random #{n}"),
        }
    }

    pub fn all(quick: bool) -> Vec<Mismatch> {
        let body: &[f64] = if quick { &[0.0, -0.2, 0.2] } else { &[0.0, -0.2, -0.1, 0.1, 0.2] };
        let draws = if quick { QUICK_RANDOM_DRAWS } else { RANDOM_DRAWS };
        body.iter().map(|&s| Mismatch::Body(s)).chain((0..draws).map(Mismatch::Random)).collect()
    }

    /// The factors on the controller's model.
    pub fn scale(&self) -> Scale {
        match *self {
            Mismatch::Body(s) => {
                let k = Some(1.0 + s);
                Scale { m_b_kg: k, l_m: k, i_by_kg_m2: k, ..Scale::default() }
            }
            Mismatch::Random(n) => {
                let mut rng = ChaCha8Rng::seed_from_u64(RANDOM_SEED + u64::from(n));
                let mut draw = || Some(1.0 + rng.gen_range(-RANDOM_SPREAD..=RANDOM_SPREAD));
                Scale {
                    m_b_kg: draw(),
                    m_w_kg: draw(),
                    l_m: draw(),
                    r_m: draw(),
                    b_m: draw(),
                    i_bx_kg_m2: draw(),
                    i_by_kg_m2: draw(),
                    i_bz_kg_m2: draw(),
                    i_wa_kg_m2: draw(),
                    i_wd_kg_m2: draw(),
                }
            }
        }
    }
}

/// One run of the matrix.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Cell {
    pub controller: ControllerKind,
    pub reference: Reference,
    pub robot: Robot,
    pub mismatch: Mismatch,
}

/// Every cell, in a fixed order (the report's).
pub fn cells(quick: bool) -> Vec<Cell> {
    let mut out = Vec::new();
    for robot in Robot::ALL {
        for reference in Reference::all(quick) {
            for mismatch in Mismatch::all(quick) {
                for controller in ControllerKind::ALL {
                    out.push(Cell { controller, reference, robot, mismatch });
                }
            }
        }
    }
    out
}

fn builtin(name: &str) -> Result<ScenarioSpec, ConfigError> {
    match Scenario::builtin(name) {
        Some(s) => Ok(s?.spec),
        None => Err(ConfigError::new(format!("built-in {name}"), "", "no such built-in scenario")),
    }
}

impl Cell {
    /// The cell's scenario: the built-in its reference comes from, on the
    /// cell's robot, sampled, with the cell's controller and its model.
    pub fn scenario(&self) -> Result<Scenario, ConfigError> {
        let cyber = self.robot.is_cyberpod();
        let mut spec = match self.reference {
            Reference::Lean => builtin("paper-fig2-body")?,
            Reference::Sine | Reference::Tilt(_) => builtin("paper-fig3-body")?,
            Reference::Push => builtin(if cyber { "cyberpod-hold-position-real" } else { "hold-position-real" })?,
            Reference::Velocity => builtin(if cyber { "cyberpod-velocity-steps" } else { "velocity-steps" })?,
            Reference::FigureEight => builtin(if cyber { "cyberpod-figure-eight" } else { "figure-eight" })?,
        };
        spec.name = format!("evaluate: {} / {} / {}", self.reference.name(), self.robot.name(), self.mismatch.name());
        spec.mode = ControlMode::Sampled;
        spec.robot = RobotSource::Preset(self.robot.preset().into());
        spec.plant.realistic = self.robot.realistic();
        spec.plant.saturate = self.robot.realistic();
        match self.reference {
            Reference::Tilt(a) => {
                spec.duration_s = TILT_DURATION_S;
                spec.initial.alpha_rad = a;
                if let Some(c) = spec.controller.as_mut() {
                    c.reference = Some(Waveform::Constant { value: 0.0 });
                }
            }
            Reference::Push => {
                spec.duration_s = PUSH_DURATION_S;
                if let Some(p) = spec.push.as_mut() {
                    p.at_s = PUSH_AT_S;
                }
            }
            _ => {}
        }
        if let Some(c) = spec.controller.as_mut() {
            c.kind = self.controller;
            // The LQR designs its own gains: the built-in's paper gains go.
            if c.kind == ControllerKind::Lqr {
                c.gains = None;
            }
            c.model = Some(ControllerModelSpec { robot: None, scale: self.mismatch.scale() });
        }
        let origin = spec.name.clone();
        Scenario::from_spec(spec, &origin, None)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_cell_builds_a_valid_scenario_with_its_controller_and_model() {
        let cells = cells(true);
        assert_eq!(cells.len(), 4 * 10 * 5 * 2);
        for cell in &cells {
            let s = cell.scenario().unwrap_or_else(|e| panic!("{cell:?}: {e}"));
            let c = s.spec.controller.as_ref().unwrap();
            assert_eq!(c.kind, cell.controller);
            assert_eq!(s.spec.mode, ControlMode::Sampled);
            match cell.mismatch {
                Mismatch::Body(0.0) => assert_eq!(s.controller_robot, s.robot),
                Mismatch::Body(k) => assert!((s.controller_robot.m_b_kg / s.robot.m_b_kg - (1.0 + k)).abs() < 1e-12),
                Mismatch::Random(_) => assert_ne!(s.controller_robot, s.robot),
            }
        }
    }

    #[test]
    fn random_draws_are_seeded_and_within_their_spread() {
        let a = Mismatch::Random(3).scale();
        assert_eq!(a, Mismatch::Random(3).scale());
        assert_ne!(a, Mismatch::Random(4).scale());
        for f in [a.m_b_kg, a.r_m, a.i_wd_kg_m2] {
            let f = f.unwrap();
            assert!((1.0 - RANDOM_SPREAD..=1.0 + RANDOM_SPREAD).contains(&f), "{f}");
        }
    }
}
