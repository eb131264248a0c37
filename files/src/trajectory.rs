//! One row per control period of what the robot did, and its CSV form
//! (`trajectory.csv`, SI units), shared by `balbot sim` and `balbot run`.

use balbot_core::plant::log::TickRecord;
use balbot_core::plant::trace::ControlTrace;
use balbot_model::{contact_forces, Actuation, Model, Push, RobotState};
use nalgebra::Vector2;
use serde::{Deserialize, Serialize};
use std::path::Path;

/// A trajectory row. Column names are the CSV header.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct TrajectoryRow {
    pub t: f64,
    pub x: f64,
    pub y: f64,
    pub theta: f64,
    pub phi1: f64,
    pub phi2: f64,
    pub alpha: f64,
    pub eta1: f64,
    pub eta2: f64,
    pub alpha_dot: f64,
    /// Torque applied over [t, t + period) [N·m].
    pub tau1: f64,
    pub tau2: f64,
    pub alpha_d: Option<f64>,
    pub e_alpha: Option<f64>,
    pub e_eta1: Option<f64>,
    pub e_eta2: Option<f64>,
    pub traction1: f64,
    pub traction2: f64,
    pub normal1: f64,
    pub normal2: f64,
    pub lateral_sum: f64,
    pub mu_required: f64,
    /// Forward speed r(η1 + η2)/2 [m/s] and yaw rate r(η1 − η2)/(2b) [rad/s].
    #[serde(default)]
    pub v: f64,
    #[serde(default)]
    pub omega: f64,
    /// The outer loops' reference (empty when they are off).
    #[serde(default)]
    pub x_ref: Option<f64>,
    #[serde(default)]
    pub y_ref: Option<f64>,
    #[serde(default)]
    pub theta_ref: Option<f64>,
    #[serde(default)]
    pub v_ref: Option<f64>,
    #[serde(default)]
    pub omega_ref: Option<f64>,
    /// Goals capped to the envelope so far.
    #[serde(default)]
    pub capped_commands: Option<u32>,
    /// α as the controller saw it (the sensors' or the estimator's) [rad].
    #[serde(default)]
    pub alpha_est: f64,
    /// Which plant session the row is from: 0, and 1, 2, ... after the
    /// launcher restarted a dead plant (its `t` then continues on the run's clock).
    #[serde(default)]
    pub session: u32,
}

impl TrajectoryRow {
    /// The row at time `t_s`, with the contact forces the applied torque
    /// and the push on the body (`push_n`, 0 without one) imply.
    pub fn new(
        model: &Model,
        form: Actuation,
        t_s: f64,
        state: &RobotState,
        tau_nm: &Vector2<f64>,
        push_n: f64,
        trace: Option<ControlTrace>,
    ) -> Self {
        let accel = model.accel_pushed(form, state, tau_nm, push_n);
        let c = contact_forces(model, state, tau_nm, &accel);
        let q = &state.q;
        let m = trace.and_then(|t| t.motion);
        Self {
            t: t_s,
            x: q[0],
            y: q[1],
            theta: q[2],
            phi1: q[3],
            phi2: q[4],
            alpha: q[5],
            eta1: state.eta[0],
            eta2: state.eta[1],
            alpha_dot: state.alpha_dot,
            tau1: tau_nm[0],
            tau2: tau_nm[1],
            alpha_d: trace.map(|t| t.alpha_d_rad),
            e_alpha: trace.map(|t| t.e_alpha_rad),
            e_eta1: trace.map(|t| t.e_eta_rad_s[0]),
            e_eta2: trace.map(|t| t.e_eta_rad_s[1]),
            traction1: c.traction_n[0],
            traction2: c.traction_n[1],
            normal1: c.normal_n[0],
            normal2: c.normal_n[1],
            lateral_sum: c.lateral_sum_n,
            mu_required: c.mu_required,
            v: model.forward_speed(&state.eta),
            omega: model.yaw_rate(&state.eta),
            x_ref: m.map(|m| m.x_ref_m),
            y_ref: m.map(|m| m.y_ref_m),
            theta_ref: m.map(|m| m.theta_ref_rad),
            v_ref: m.map(|m| m.v_ref_m_s),
            omega_ref: m.map(|m| m.omega_ref_rad_s),
            capped_commands: m.map(|m| m.capped_commands),
            alpha_est: q[5],
            session: 0,
        }
    }

    /// The row with α as the controller saw it (default: the truth).
    pub fn with_alpha_est(mut self, alpha_rad: f64) -> Self {
        self.alpha_est = alpha_rad;
        self
    }
}

/// A tick record's row, with the contact forces the applied torque implies
/// (what every driver writes: the process's writer thread and `balbot sim`
/// alike).
pub fn row(r: &TickRecord, model: &Model, form: Actuation, push: Option<Push>) -> TrajectoryRow {
    let push_n = push.map_or(0.0, |p| p.force_at(r.t_s));
    TrajectoryRow::new(model, form, r.t_s, &r.state, &r.tau_nm, push_n, r.trace).with_alpha_est(r.alpha_measured_rad)
}

pub fn write_csv(path: &Path, rows: &[TrajectoryRow]) -> Result<(), csv::Error> {
    let mut w = csv::Writer::from_path(path)?;
    for row in rows {
        w.serialize(row)?;
    }
    w.flush()?;
    Ok(())
}

pub fn read_csv(path: &Path) -> Result<Vec<TrajectoryRow>, csv::Error> {
    csv::Reader::from_path(path)?.deserialize().collect()
}

/// The rows of a `trajectory.csv` one at a time (constant memory), up to
/// the first that does not parse (a torn last line after a crash).
pub fn stream_csv(path: &Path) -> Result<impl Iterator<Item = TrajectoryRow>, csv::Error> {
    Ok(csv::Reader::from_path(path)?.into_deserialize().map_while(Result::ok))
}
