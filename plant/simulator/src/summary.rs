//! The tracking summary of a run: how well the law tracked and whether the
//! motion was physically possible for the robot's drives and the ground.

use crate::motion_summary::MotionTally;
use balbot_files::TrajectoryRow;
use balbot_model::Scenario;
use serde::Serialize;
use std::fmt;

/// "Back from a push" is within 5 cm on the NXTway-GS (r = 4 cm), scaled
/// with the wheel radius on other robots [m].
fn push_return_m(scenario: &Scenario) -> f64 {
    crate::motion_summary::PUSH_RETURN_M * motion_scale(scenario)
}

/// How much bigger the robot is than the NXTway-GS, by wheel radius (at
/// least 1): the scale of the motion bounds on the Cyberpod (4.9).
pub fn motion_scale(scenario: &Scenario) -> f64 {
    (scenario.robot.r_m / balbot_model::RobotParams::nxtway_gs().r_m).max(1.0)
}

/// The fall limit the summary judges by: the wire's FALLEN threshold [rad].
pub const FALL_LIMIT_RAD: f64 = std::f64::consts::FRAC_PI_2;

#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Summary {
    pub scenario: String,
    pub rows: usize,
    pub duration_s: f64,
    pub final_alpha_rad: f64,
    /// |α − α_d| at the end and at worst [rad] (closed loop only).
    pub final_abs_e_alpha_rad: Option<f64>,
    pub max_abs_e_alpha_rad: Option<f64>,
    /// max_i |η_i − η_ir| at the end and at worst [rad/s].
    pub final_abs_e_eta_rad_s: Option<f64>,
    pub max_abs_e_eta_rad_s: Option<f64>,
    pub peak_abs_tau_nm: f64,
    /// max_i |η_i − α̇|, motor speed relative to the body [rad/s].
    pub peak_wheel_speed_rad_s: f64,
    pub peak_forward_speed_m_s: f64,
    pub peak_mu_required: f64,
    pub min_normal_force_n: f64,
    /// None: the robot has no such limit.
    pub within_torque_limit: Option<bool>,
    pub within_speed_limit: Option<bool>,
    pub within_friction: Option<bool>,
    pub wheel_lift_off: bool,
    /// |α| beyond the fall limit (π/2, the wire's FALLEN) at any time, and when.
    pub fell: bool,
    pub time_to_fall_s: Option<f64>,
    /// The outer loops' keys (None when they are off): largest distance from
    /// the reference after the first 2 s, outside the 5 s after a push; the
    /// largest within those; |θ_ref − θ| at the end; |v − v_ref| once the
    /// speed reference was steady 2 s (low-passed, 50 ms); goals capped to the envelope [m, m, rad, m/s].
    pub max_position_error_m: Option<f64>,
    pub max_push_excursion_m: Option<f64>,
    /// From the push's end until back within 5 cm for good (scaled with
    /// the wheel radius on robots bigger than the NXTway-GS) [s].
    pub push_recovery_s: Option<f64>,
    pub final_heading_error_rad: Option<f64>,
    pub max_speed_error_m_s: Option<f64>,
    pub capped_commands: Option<u32>,
}

impl Summary {
    pub fn of(scenario: &Scenario, rows: &[TrajectoryRow]) -> Self {
        Self::of_rows(scenario, rows.iter().copied())
    }

    /// The summary of a stream of rows, in one pass and constant memory (a
    /// run of days does not fit in memory; its summary does).
    pub fn of_rows(scenario: &Scenario, rows: impl IntoIterator<Item = TrajectoryRow>) -> Self {
        let r = scenario.robot.r_m;
        let e_eta = |x: &TrajectoryRow| x.e_eta1.unwrap_or(0.0).abs().max(x.e_eta2.unwrap_or(0.0).abs());
        let e_alpha = |x: &TrajectoryRow| x.e_alpha.unwrap_or(0.0).abs();
        let (mut count, mut closed, mut last) = (0usize, false, TrajectoryRow::default());
        let (mut max_e_alpha, mut max_e_eta, mut peak_tau, mut peak_speed, mut peak_v, mut peak_mu) =
            (0.0f64, 0.0f64, 0.0f64, 0.0f64, 0.0f64, 0.0f64);
        let mut min_normal = f64::INFINITY;
        let mut motion = MotionTally::new(scenario.spec.push, FALL_LIMIT_RAD, push_return_m(scenario));
        for x in rows {
            motion.add(&x);
            if count == 0 {
                closed = x.e_alpha.is_some();
            }
            count += 1;
            max_e_alpha = max_e_alpha.max(e_alpha(&x));
            max_e_eta = max_e_eta.max(e_eta(&x));
            peak_tau = peak_tau.max(x.tau1.abs().max(x.tau2.abs()));
            peak_speed = peak_speed.max((x.eta1 - x.alpha_dot).abs().max((x.eta2 - x.alpha_dot).abs()));
            peak_v = peak_v.max((r * (x.eta1 + x.eta2) / 2.0).abs());
            peak_mu = peak_mu.max(x.mu_required);
            min_normal = min_normal.min(x.normal1.min(x.normal2));
            last = x;
        }
        let drive = scenario.robot.drive.unwrap_or_default();
        Self {
            scenario: scenario.name().to_string(),
            rows: count,
            duration_s: last.t,
            final_alpha_rad: last.alpha,
            final_abs_e_alpha_rad: closed.then(|| e_alpha(&last)),
            max_abs_e_alpha_rad: closed.then_some(max_e_alpha),
            final_abs_e_eta_rad_s: closed.then(|| e_eta(&last)),
            max_abs_e_eta_rad_s: closed.then_some(max_e_eta),
            peak_abs_tau_nm: peak_tau,
            peak_wheel_speed_rad_s: peak_speed,
            peak_forward_speed_m_s: peak_v,
            peak_mu_required: peak_mu,
            min_normal_force_n: min_normal,
            within_torque_limit: drive.max_torque_nm.map(|m| peak_tau <= m * (1.0 + 1e-12)),
            within_speed_limit: drive.max_wheel_speed_rad_s.map(|m| peak_speed <= m),
            within_friction: scenario.friction_mu().map(|mu| peak_mu <= mu),
            wheel_lift_off: min_normal <= 0.0,
            fell: motion.fell(),
            time_to_fall_s: motion.time_to_fall_s,
            max_position_error_m: motion.max_position_error_m,
            max_push_excursion_m: motion.max_push_excursion_m,
            push_recovery_s: motion.push_recovery_s,
            final_heading_error_rad: motion.final_heading_error_rad,
            max_speed_error_m_s: motion.max_speed_error_m_s,
            capped_commands: motion.capped_commands,
        }
    }

    /// All checks that apply passed.
    pub fn feasible(&self) -> bool {
        !self.wheel_lift_off
            && self.within_torque_limit != Some(false)
            && self.within_speed_limit != Some(false)
            && self.within_friction != Some(false)
    }
}

fn opt(v: Option<f64>, unit: &str) -> String {
    v.map_or("-".to_string(), |v| format!("{v:.6e} {unit}"))
}

fn check(v: Option<bool>) -> &'static str {
    match v {
        Some(true) => "yes",
        Some(false) => "NO",
        None => "n/a (no limit given)",
    }
}

impl fmt::Display for Summary {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        writeln!(f, "tracking summary: {} ({} rows, {:.3} s)", self.scenario, self.rows, self.duration_s)?;
        writeln!(f, "  final alpha            {:.6e} rad", self.final_alpha_rad)?;
        writeln!(f, "  final |e_alpha|        {}", opt(self.final_abs_e_alpha_rad, "rad"))?;
        writeln!(f, "  max   |e_alpha|        {}", opt(self.max_abs_e_alpha_rad, "rad"))?;
        writeln!(f, "  final |e_eta|          {}", opt(self.final_abs_e_eta_rad_s, "rad/s"))?;
        writeln!(f, "  max   |e_eta|          {}", opt(self.max_abs_e_eta_rad_s, "rad/s"))?;
        writeln!(f, "  peak |tau|             {:.6e} N m", self.peak_abs_tau_nm)?;
        writeln!(f, "  peak wheel speed       {:.6e} rad/s (relative to body)", self.peak_wheel_speed_rad_s)?;
        writeln!(f, "  peak forward speed     {:.6e} m/s", self.peak_forward_speed_m_s)?;
        writeln!(f, "  peak mu required       {:.6e}", self.peak_mu_required)?;
        writeln!(f, "  min normal force       {:.6e} N", self.min_normal_force_n)?;
        writeln!(f, "  within torque limit    {}", check(self.within_torque_limit))?;
        writeln!(f, "  within speed limit     {}", check(self.within_speed_limit))?;
        writeln!(f, "  within friction        {}", check(self.within_friction))?;
        writeln!(f, "  wheel lift-off         {}", if self.wheel_lift_off { "YES" } else { "no" })?;
        match self.time_to_fall_s {
            Some(t) => write!(f, "  fell                   YES, at {t:.3} s")?,
            None => write!(f, "  fell                   no")?,
        }
        if let Some(capped) = self.capped_commands {
            writeln!(f)?;
            writeln!(f, "  max position error     {}", opt(self.max_position_error_m, "m"))?;
            writeln!(f, "  max push excursion     {}", opt(self.max_push_excursion_m, "m"))?;
            writeln!(f, "  push recovery          {}", opt(self.push_recovery_s, "s"))?;
            writeln!(f, "  final heading error    {}", opt(self.final_heading_error_rad, "rad"))?;
            writeln!(f, "  max speed error        {}", opt(self.max_speed_error_m_s, "m/s"))?;
            write!(f, "  capped commands        {capped}")?;
        }
        Ok(())
    }
}
