//! Scenarios: a robot, an initial state, a controller (or open-loop torques),
//! timing — one TOML file each, built-ins in `model/scenarios/`.

use crate::builtin;
use crate::config::{finite, parse_toml, positive, ConfigError};
use crate::gains::Gains;
use crate::lqr_weights::LqrWeights;
use crate::model::Actuation;
use crate::motion::MotionSpec;
use crate::params::{RobotParams, PRESET_NAMES};
use crate::state::RobotState;
use crate::waveform::Waveform;
use nalgebra::{Vector2, Vector6};
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

/// How the law and the plant meet in time.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum ControlMode {
    /// Law once per control period, torque held (zero-order hold): how the two
    /// processes and any real drive run.
    #[default]
    Sampled,
    /// Law at every integrator stage, η_r integrated with the state (the paper's
    /// Simulink set-up). Offline simulator only.
    Continuous,
}

/// When the plant applies the torque answering state k.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum ApplyMode {
    /// Within tick k, if the answer comes before the deadline (a share of the
    /// period): no delay, half a period for the controller.
    #[default]
    SameTick,
    /// At tick k + 1, as a drive on a cyclic fieldbus applies the command at
    /// the next sync (EtherCAT CSP/CST, CANopen SYNC): the controller gets the
    /// whole period, the loop one period of delay.
    NextTick,
}

impl ApplyMode {
    pub fn name(self) -> &'static str {
        match self {
            ApplyMode::SameTick => "same-tick",
            ApplyMode::NextTick => "next-tick",
        }
    }
}

impl std::str::FromStr for ApplyMode {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        match s {
            "same-tick" => Ok(ApplyMode::SameTick),
            "next-tick" => Ok(ApplyMode::NextTick),
            other => Err(format!("unknown apply mode `{other}` (same-tick, next-tick)")),
        }
    }
}

/// Which torque-free row the controller's kinematic level uses.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum RowChoice {
    /// The row of the plant's own actuation form (exact tracking).
    #[default]
    Matched,
    /// Always the paper's α row (biased on a body-form robot).
    Paper,
    /// Always the body form's angular-momentum row.
    Body,
}

/// Where the robot's parameters come from: a built-in robot or a file,
/// one of the two by its type. Written `{ preset = "nxtway-gs" }` or
/// `{ file = "robot.toml" }`; both or neither is refused at the key.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(try_from = "RobotSourceTable", into = "RobotSourceTable")]
pub enum RobotSource {
    /// A built-in robot name.
    Preset(String),
    /// A robot TOML file, relative to the scenario file.
    File(PathBuf),
}

/// The table as written, before it is one of the two.
#[derive(Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct RobotSourceTable {
    #[serde(default, skip_serializing_if = "Option::is_none")]
    preset: Option<String>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    file: Option<PathBuf>,
}

impl TryFrom<RobotSourceTable> for RobotSource {
    type Error = &'static str;

    fn try_from(t: RobotSourceTable) -> Result<Self, Self::Error> {
        match (t.preset, t.file) {
            (Some(name), None) => Ok(Self::Preset(name)),
            (None, Some(file)) => Ok(Self::File(file)),
            _ => Err("give exactly one of `preset` or `file`"),
        }
    }
}

impl From<RobotSource> for RobotSourceTable {
    fn from(s: RobotSource) -> Self {
        match s {
            RobotSource::Preset(name) => Self { preset: Some(name), file: None },
            RobotSource::File(file) => Self { preset: None, file: Some(file) },
        }
    }
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PlantSpec {
    pub actuation: Actuation,
    /// Clip torques at the robot's drive limits (off: ideal drives, as the paper).
    #[serde(default)]
    pub saturate: bool,
    /// The robot's whole drive and sensor model: limits, torque bandwidth,
    /// delay, encoder quantisation, IMU noise and bias (sampled mode only).
    #[serde(default)]
    pub realistic: bool,
    /// Ground friction coefficient; overrides the robot's.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub friction_mu: Option<f64>,
    /// When the torque answering a state is applied.
    #[serde(default)]
    pub apply: ApplyMode,
}

/// Initial state; every field defaults to zero (upright, at rest, at the origin).
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct InitialState {
    pub x_m: f64,
    pub y_m: f64,
    pub theta_rad: f64,
    pub phi1_rad: f64,
    pub phi2_rad: f64,
    pub alpha_rad: f64,
    pub eta1_rad_s: f64,
    pub eta2_rad_s: f64,
    pub alpha_dot_rad_s: f64,
}

impl InitialState {
    pub fn to_state(&self) -> RobotState {
        RobotState {
            q: Vector6::new(self.x_m, self.y_m, self.theta_rad, self.phi1_rad, self.phi2_rad, self.alpha_rad),
            eta: Vector2::new(self.eta1_rad_s, self.eta2_rad_s),
            alpha_dot: self.alpha_dot_rad_s,
        }
    }
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ControllerSpec {
    /// Which law runs: the paper's (the default) or the LQR baseline.
    #[serde(default)]
    pub kind: ControllerKind,
    /// The paper law's K_m, K_p, K_d (required with `kind = "paper"`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub gains: Option<Gains>,
    /// The LQR baseline's weights; absent, Bryson's rule for the
    /// controller's robot ([`LqrWeights::bryson`]).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub lqr: Option<LqrWeights>,
    #[serde(default)]
    pub row: RowChoice,
    /// α_d(t) [rad]; absent when a `[motion]` table sets α_d instead.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub reference: Option<Waveform>,
    /// The controller's model of the robot, when it is not the plant's.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub model: Option<crate::mismatch::ControllerModelSpec>,
}

/// The law a scenario's controller runs.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum ControllerKind {
    /// Mazur & Kędzierski's law (docs/model.md).
    #[default]
    Paper,
    /// LQR on the model linearised about upright, with the linear model's
    /// feed-forward of α_d(t) (docs/evaluate.md).
    Lqr,
}

impl ControllerKind {
    pub const ALL: [ControllerKind; 2] = [ControllerKind::Paper, ControllerKind::Lqr];

    pub fn name(self) -> &'static str {
        match self {
            ControllerKind::Paper => "paper",
            ControllerKind::Lqr => "lqr",
        }
    }
}

impl ControllerSpec {
    /// The paper law's gains (validated present with `kind = "paper"`;
    /// the paper's §5 gains otherwise).
    pub fn paper_gains(&self) -> Gains {
        self.gains.unwrap_or(Gains::PAPER)
    }

    /// The LQR weights in force for a controller that believes `robot`.
    pub fn lqr_weights(&self, robot: &crate::RobotParams) -> LqrWeights {
        self.lqr.clone().unwrap_or_else(|| LqrWeights::bryson(robot))
    }
}

/// A push: a horizontal force along the robot's heading at the body's centre
/// of mass, for an interval (forward positive).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Push {
    /// When it starts [s].
    pub at_s: f64,
    /// How long it lasts [s].
    pub duration_s: f64,
    /// Its force [N].
    pub force_n: f64,
}

impl Push {
    /// The force at plant time `t_s` [N].
    pub fn force_at(&self, t_s: f64) -> f64 {
        if t_s >= self.at_s && t_s < self.at_s + self.duration_s {
            self.force_n
        } else {
            0.0
        }
    }

    /// `t_s` falls in the push or the `settle_s` after it.
    pub fn covers(&self, t_s: f64, settle_s: f64) -> bool {
        t_s >= self.at_s && t_s < self.at_s + self.duration_s + settle_s
    }

    fn validate(&self, origin: &str) -> Result<(), ConfigError> {
        finite(origin, "push.at_s", self.at_s)?;
        positive(origin, "push.duration_s", self.duration_s)?;
        finite(origin, "push.force_n", self.force_n)
    }
}

/// Controller off: wheel torques as functions of time [N·m].
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct OpenLoopSpec {
    pub tau1: Waveform,
    pub tau2: Waveform,
}

impl OpenLoopSpec {
    /// Wheel torques at time `t_s` [N·m].
    pub fn torque_nm(&self, t_s: f64) -> Vector2<f64> {
        Vector2::new(self.tau1.sample(t_s).value, self.tau2.sample(t_s).value)
    }
}

/// A scenario file as written.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ScenarioSpec {
    pub name: String,
    #[serde(default)]
    pub description: String,
    /// Run length [s]; 0 runs until stopped (SIGINT/SIGTERM), two processes only.
    pub duration_s: f64,
    pub control_period_s: f64,
    /// Integrator steps per control period.
    #[serde(default = "default_substeps")]
    pub substeps: u32,
    #[serde(default)]
    pub mode: ControlMode,
    pub robot: RobotSource,
    pub plant: PlantSpec,
    #[serde(default)]
    pub initial: InitialState,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub controller: Option<ControllerSpec>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub open_loop: Option<OpenLoopSpec>,
    /// A push on the body during the run.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub push: Option<Push>,
    /// Outer loops: position, speed and heading around the paper's law.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub motion: Option<MotionSpec>,
}

/// RK4 sub-steps per control period unless a scenario says otherwise.
pub const DEFAULT_SUBSTEPS: u32 = 4;
const MAX_SUBSTEPS: u32 = 10_000;

fn default_substeps() -> u32 {
    DEFAULT_SUBSTEPS
}

/// A validated scenario with its robot resolved.
#[derive(Debug, Clone, PartialEq)]
pub struct Scenario {
    pub spec: ScenarioSpec,
    /// The plant's robot.
    pub robot: RobotParams,
    /// The robot as the controller models it: the plant's, unless
    /// `[controller.model]` says otherwise.
    pub controller_robot: RobotParams,
    /// File path or `built-in <name>`, for messages.
    pub origin: String,
}

impl Scenario {
    /// Parse and validate; robot files resolve relative to `base_dir`.
    pub fn from_toml_str(text: &str, origin: &str, base_dir: Option<&Path>) -> Result<Self, ConfigError> {
        let spec: ScenarioSpec = parse_toml(text, origin)?;
        Self::from_spec(spec, origin, base_dir)
    }

    pub fn from_spec(spec: ScenarioSpec, origin: &str, base_dir: Option<&Path>) -> Result<Self, ConfigError> {
        let robot = resolve_robot(&spec.robot, origin, base_dir)?;
        let controller_robot = match spec.controller.as_ref().and_then(|c| c.model.as_ref()) {
            None => robot,
            Some(m) => {
                let base = match &m.robot {
                    Some(source) => resolve_robot(source, origin, base_dir)
                        .map_err(|e| ConfigError { key: format!("controller.model.{}", e.key), ..e })?,
                    None => robot,
                };
                let own = m.scale.apply(&base, origin)?;
                own.validate(origin).map_err(|e| ConfigError { key: format!("controller.model.{}", e.key), ..e })?;
                own
            }
        };
        let scenario = Self { spec, robot, controller_robot, origin: origin.to_string() };
        scenario.validate()?;
        Ok(scenario)
    }

    pub fn from_file(path: &Path) -> Result<Self, ConfigError> {
        let origin = path.display().to_string();
        let text = crate::config::read_config_text(path)?;
        Self::from_toml_str(&text, &origin, path.parent())
    }

    pub fn builtin(name: &str) -> Option<Result<Self, ConfigError>> {
        builtin::scenario_text(name).map(|text| Self::from_toml_str(text, &format!("built-in {name}"), None))
    }

    /// A built-in name, or else a path to a file.
    pub fn load(name_or_path: &str) -> Result<Self, ConfigError> {
        if let Some(scenario) = Self::builtin(name_or_path) {
            return scenario;
        }
        let path = Path::new(name_or_path);
        if !path.exists() {
            return Err(ConfigError::new(
                name_or_path,
                "",
                format!("no such file, and not a built-in scenario (built-ins: {})", builtin::names().join(", ")),
            ));
        }
        Self::from_file(path)
    }

    fn validate(&self) -> Result<(), ConfigError> {
        let o = self.origin.as_str();
        let s = &self.spec;
        if !(s.duration_s.is_finite() && s.duration_s >= 0.0) {
            return Err(ConfigError::new(
                o,
                "duration_s",
                format!("must be a finite number of seconds >= 0 (0: until stopped), got {}", s.duration_s),
            ));
        }
        positive(o, "control_period_s", s.control_period_s)?;
        if s.duration_s > 0.0 && s.control_period_s > s.duration_s {
            return Err(ConfigError::new(o, "control_period_s", "must not exceed duration_s"));
        }
        if s.control_period_s < 1e-6 {
            return Err(ConfigError::new(
                o,
                "control_period_s",
                format!("must be at least 1 us, got {}", s.control_period_s),
            ));
        }
        if s.duration_s / s.control_period_s > 1e9 {
            return Err(ConfigError::new(o, "duration_s", "more than 1e9 control periods"));
        }
        if s.substeps == 0 || s.substeps > MAX_SUBSTEPS {
            return Err(ConfigError::new(o, "substeps", format!("must be in 1..={MAX_SUBSTEPS}, got {}", s.substeps)));
        }
        if s.plant.apply == ApplyMode::NextTick && s.mode == ControlMode::Continuous {
            return Err(ConfigError::new(o, "plant.apply", "a one-period delay needs mode = \"sampled\""));
        }
        if s.plant.realistic && s.mode == ControlMode::Continuous {
            return Err(ConfigError::new(o, "plant.realistic", "drive and sensor models need mode = \"sampled\""));
        }
        if let Some(mu) = s.plant.friction_mu {
            positive(o, "plant.friction_mu", mu)?;
        }
        if let Some(p) = &s.push {
            p.validate(o)?;
            if s.mode == ControlMode::Continuous {
                return Err(ConfigError::new(
                    o,
                    "push",
                    "a push needs mode = \"sampled\" (continuous mode does not model it)",
                ));
            }
        }
        let i = &s.initial;
        for (key, value) in [
            ("initial.x_m", i.x_m),
            ("initial.y_m", i.y_m),
            ("initial.theta_rad", i.theta_rad),
            ("initial.phi1_rad", i.phi1_rad),
            ("initial.phi2_rad", i.phi2_rad),
            ("initial.alpha_rad", i.alpha_rad),
            ("initial.eta1_rad_s", i.eta1_rad_s),
            ("initial.eta2_rad_s", i.eta2_rad_s),
            ("initial.alpha_dot_rad_s", i.alpha_dot_rad_s),
        ] {
            finite(o, key, value)?;
        }
        match (&s.controller, &s.open_loop) {
            (Some(c), None) => {
                match (c.kind, &c.gains, &c.lqr) {
                    (ControllerKind::Paper, Some(g), None) => g.validate(o, "controller.gains")?,
                    (ControllerKind::Paper, None, _) => {
                        return Err(ConfigError::new(
                            o,
                            "controller.gains",
                            "missing: the paper law needs { k_m = [.., ..], k_p = .., k_d = .. }",
                        ))
                    }
                    (ControllerKind::Paper, Some(_), Some(_)) => {
                        return Err(ConfigError::new(
                            o,
                            "controller.lqr",
                            "LQR weights with the paper law (kind = \"paper\"): drop them, or kind = \"lqr\"",
                        ))
                    }
                    (ControllerKind::Lqr, Some(_), _) => {
                        return Err(ConfigError::new(
                            o,
                            "controller.gains",
                            "the LQR baseline designs its own gains (kind = \"lqr\"): drop controller.gains",
                        ))
                    }
                    (ControllerKind::Lqr, None, Some(w)) => w.validate(o, "controller.lqr")?,
                    (ControllerKind::Lqr, None, None) => {}
                }
                if c.kind == ControllerKind::Lqr && s.mode == ControlMode::Continuous {
                    return Err(ConfigError::new(
                        o,
                        "controller.kind",
                        "the LQR baseline runs sampled: mode = \"sampled\"",
                    ));
                }
                match (&c.reference, &s.motion) {
                    (Some(r), None) => r.validate(o, "controller.reference")?,
                    (None, Some(m)) => {
                        if s.mode == ControlMode::Continuous {
                            return Err(ConfigError::new(
                                o,
                                "motion",
                                "the outer loops run sampled: mode = \"sampled\"",
                            ));
                        }
                        m.validate(o)?
                    }
                    (Some(_), Some(_)) => {
                        return Err(ConfigError::new(
                            o,
                            "controller.reference",
                            "a [motion] table sets alpha_d itself: drop controller.reference",
                        ))
                    }
                    (None, None) => {
                        return Err(ConfigError::new(
                            o,
                            "controller.reference",
                            "missing: give controller.reference (alpha_d(t)) or a [motion] table",
                        ))
                    }
                }
            }
            (None, Some(ol)) => {
                if s.motion.is_some() {
                    return Err(ConfigError::new(
                        o,
                        "motion",
                        "the outer loops need a [controller]: an [open_loop] scenario has none",
                    ));
                }
                ol.tau1.validate(o, "open_loop.tau1")?;
                ol.tau2.validate(o, "open_loop.tau2")?;
                if s.mode == ControlMode::Continuous {
                    // Harmless, but continuous mode means "law at every stage".
                    return Err(ConfigError::new(o, "mode", "open-loop scenarios run sampled"));
                }
            }
            (Some(_), Some(_)) => {
                return Err(ConfigError::new(
                    o,
                    "open_loop",
                    "a scenario has either [controller] or [open_loop], not both",
                ))
            }
            (None, None) => return Err(ConfigError::new(o, "controller", "missing: give [controller] or [open_loop]")),
        }
        Ok(())
    }

    pub fn name(&self) -> &str {
        &self.spec.name
    }

    pub fn actuation(&self) -> Actuation {
        self.spec.plant.actuation
    }

    pub fn initial_state(&self) -> RobotState {
        self.spec.initial.to_state()
    }

    /// The row the controller uses, resolved against the plant's form.
    pub fn row_form(&self) -> Actuation {
        match self.spec.controller.as_ref().map(|c| c.row).unwrap_or_default() {
            RowChoice::Matched => self.actuation(),
            RowChoice::Paper => Actuation::Paper,
            RowChoice::Body => Actuation::Body,
        }
    }

    /// Friction coefficient in force: the scenario's, else the robot's.
    pub fn friction_mu(&self) -> Option<f64> {
        self.spec.plant.friction_mu.or(self.robot.friction_mu)
    }

    /// The control period in whole nanoseconds, as the wire carries it.
    pub fn period_ns(&self) -> u64 {
        (self.spec.control_period_s * 1e9).round() as u64
    }

    /// Number of control periods in the run; None runs until stopped.
    pub fn ticks(&self) -> Option<u64> {
        (self.spec.duration_s > 0.0).then(|| (self.spec.duration_s / self.spec.control_period_s).round() as u64)
    }

    /// The run has no end of its own (`duration_s = 0`).
    pub fn is_unbounded(&self) -> bool {
        self.spec.duration_s == 0.0
    }

    pub fn apply(&self) -> ApplyMode {
        self.spec.plant.apply
    }

    /// The drives' peak torque when the scenario models their limits
    /// (`plant.saturate` or `plant.realistic`): commands beyond it are
    /// clamped, in every driver alike [N·m]. None: the ideal drive.
    pub fn command_limit_nm(&self) -> Option<f64> {
        let limited = self.spec.plant.saturate || self.spec.plant.realistic;
        self.robot.drive.and_then(|d| d.max_torque_nm).filter(|_| limited)
    }

    /// The same scenario with another duration (validated again).
    pub fn with_duration(mut self, duration_s: f64) -> Result<Self, ConfigError> {
        self.spec.duration_s = duration_s;
        self.validate().map_err(|e| ConfigError { origin: "--duration".into(), ..e })?;
        Ok(self)
    }

    /// The same scenario with its torque applied `apply` (`balbot sim
    /// --apply`; validated again: offline, a one-period delay needs sampled
    /// mode). Two processes run sampled whatever the mode, and set it as is.
    pub fn with_apply(mut self, apply: ApplyMode) -> Result<Self, ConfigError> {
        self.spec.plant.apply = apply;
        self.validate().map_err(|e| ConfigError { origin: "--apply".into(), ..e })?;
        Ok(self)
    }

    /// The same scenario at another control period (validated again).
    pub fn with_period(mut self, control_period_s: f64) -> Result<Self, ConfigError> {
        self.spec.control_period_s = control_period_s;
        self.validate().map_err(|e| ConfigError { origin: "--rate".into(), ..e })?;
        Ok(self)
    }

    /// The command-line overrides every binary takes: a tick rate [Hz] and a
    /// run length [s], each validated again.
    pub fn with_overrides(self, rate_hz: Option<f64>, duration_s: Option<f64>) -> Result<Self, ConfigError> {
        let mut s = self;
        if let Some(rate) = rate_hz {
            if !(rate.is_finite() && rate > 0.0) {
                return Err(ConfigError::new("--rate", "", format!("must be a positive number of Hz, got {rate}")));
            }
            s = s.with_period(1.0 / rate)?;
        }
        match duration_s {
            Some(d) => s.with_duration(d),
            None => Ok(s),
        }
    }
}

fn resolve_robot(source: &RobotSource, origin: &str, base_dir: Option<&Path>) -> Result<RobotParams, ConfigError> {
    match source {
        RobotSource::Preset(name) => RobotParams::preset(name).ok_or_else(|| {
            ConfigError::new(
                origin,
                "robot.preset",
                format!("unknown robot `{name}` (presets: {})", PRESET_NAMES.join(", ")),
            )
        }),
        RobotSource::File(file) => {
            let path = match base_dir {
                Some(dir) if file.is_relative() => dir.join(file),
                _ => file.clone(),
            };
            RobotParams::from_file(&path)
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const MINIMAL: &str = r#"
name = "t"
duration_s = 1.0
control_period_s = 0.001
robot = { preset = "nxtway-gs" }
plant = { actuation = "body" }
[controller]
gains = { k_m = [50.0, 50.0], k_p = 100.0, k_d = 50.0 }
reference = { kind = "constant", value = 0.0 }
"#;

    #[test]
    fn minimal_parses_with_defaults() {
        let s = Scenario::from_toml_str(MINIMAL, "t.toml", None).unwrap();
        assert_eq!(s.spec.substeps, DEFAULT_SUBSTEPS);
        assert_eq!(s.spec.mode, ControlMode::Sampled);
        assert_eq!(s.row_form(), Actuation::Body);
        assert_eq!(s.ticks(), Some(1000));
        assert_eq!(s.apply(), ApplyMode::SameTick);
    }

    const LQR_WEIGHTS: &str = "[controller.lqr]\nq_forward = [0.04, 100.0, 0.04, 1.0]\nr_forward = 692.52\nq_yaw = [11.111, 1.0]\nr_yaw = 692.52\n";
    const OPEN_LOOP_WITH_MOTION: &str = "[open_loop]\ntau1 = { kind = \"constant\", value = 0.0 }\ntau2 = { kind = \"constant\", value = 0.0 }\n[motion]\ngains = { position = 0.8, velocity = 1.5, integral = 0.4, heading = 3.0, cross_track = 5.0, yaw_rate = 10.0, lean_filter_rad_s = 10.0 }\nlimits = { speed_m_s = 0.4, accel_m_s2 = 0.5, jerk_m_s3 = 2.0, yaw_rate_rad_s = 2.0, yaw_accel_rad_s2 = 3.0, lean_rad = 0.15 }\ncommands = []\n";

    #[test]
    fn an_apply_override_is_validated_again() {
        let s = Scenario::from_toml_str(
            &MINIMAL.replace("name = \"t\"", "name = \"t\"\nmode = \"continuous\""),
            "t.toml",
            None,
        )
        .unwrap();
        let err = s.with_apply(ApplyMode::NextTick).unwrap_err();
        assert_eq!((err.origin.as_str(), err.key.as_str()), ("--apply", "plant.apply"), "{err}");
    }

    #[test]
    fn errors_name_the_key() {
        let cases = [
            (MINIMAL.replace("k_p = 100.0", "k_p = -1.0"), "controller.gains.k_p"),
            (MINIMAL.replace("duration_s = 1.0", "duration_s = -1.0"), "duration_s"),
            (MINIMAL.replace("duration_s = 1.0", "duration_s = nan"), "duration_s"),
            (MINIMAL.replace("\"body\" }", "\"body\", apply = \"later\" }"), "plant.apply"),
            (MINIMAL.replace("\"nxtway-gs\"", "\"nope\""), "robot.preset"),
            (MINIMAL.replace("[controller]", "[open_loop]\ntau1 = { kind = \"constant\", value = 0.0 }\ntau2 = { kind = \"constant\", value = 0.0 }\n[controller]"), "open_loop"),
            // Either/or states a scenario cannot be in.
            (MINIMAL.replace("{ preset = \"nxtway-gs\" }", "{ preset = \"nxtway-gs\", file = \"r.toml\" }"), "robot"),
            (MINIMAL.replace("{ preset = \"nxtway-gs\" }", "{}"), "robot"),
            (MINIMAL.replace("[controller]", "[controller]\nkind = \"lqr\""), "controller.gains"),
            (format!("{MINIMAL}{LQR_WEIGHTS}"), "controller.lqr"),
            (MINIMAL.replace("[controller]\ngains = { k_m = [50.0, 50.0], k_p = 100.0, k_d = 50.0 }\nreference = { kind = \"constant\", value = 0.0 }", OPEN_LOOP_WITH_MOTION), "motion"),
        ];
        for (text, key) in cases {
            let err = Scenario::from_toml_str(&text, "s.toml", None).unwrap_err();
            assert_eq!(err.key, key, "{err}");
            assert!(err.to_string().starts_with("s.toml: "), "{err}");
        }
    }

    #[test]
    fn unknown_key_in_nested_table_is_located() {
        let text = MINIMAL.replace("k_d = 50.0", "k_d = 50.0, k_i = 1.0");
        let err = Scenario::from_toml_str(&text, "s.toml", None).unwrap_err();
        assert!(err.key.contains("controller.gains"), "{err}");
        assert!(err.reason.contains("k_i"), "{err}");
    }

    #[test]
    fn malformed_toml_gives_a_line() {
        let err = Scenario::from_toml_str("name = \"x\"\nduration_s = = 1\n", "bad.toml", None).unwrap_err();
        assert!(err.reason.contains("line 2"), "{err}");
    }

    #[test]
    fn zero_duration_runs_until_stopped() {
        let s = Scenario::from_toml_str(&MINIMAL.replace("duration_s = 1.0", "duration_s = 0.0"), "t", None).unwrap();
        assert!(s.is_unbounded());
        assert_eq!(s.ticks(), None);
        let s = Scenario::from_toml_str(MINIMAL, "t", None).unwrap();
        assert_eq!(s.with_duration(0.0).unwrap().ticks(), None);
    }

    #[test]
    fn every_builtin_loads() {
        for name in builtin::names() {
            let s = Scenario::builtin(name).unwrap().unwrap_or_else(|e| panic!("{e}"));
            assert_eq!(s.name(), name);
        }
    }
}
