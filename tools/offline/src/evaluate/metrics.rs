//! What one run of the matrix did, from its trajectory: whether it
//! succeeded, and how well it tracked. Everything up to a fall (the rows
//! after it are a robot on the floor).

use balbot_files::TrajectoryRow;
use balbot_model::{RobotParams, DEFAULT_FALL_LIMIT_RAD};

/// The window at the end of a run over which the final error is averaged [s].
pub const SETTLED_S: f64 = 1.0;

/// A run's figures [SI units].
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Metrics {
    /// Did not fall, stayed within the drive limits and the friction.
    pub success: bool,
    pub fell: bool,
    /// Plant time of the fall [s].
    pub time_to_fall_s: Option<f64>,
    pub within_drive_limits: bool,
    pub within_friction: bool,
    pub rms_e_alpha_rad: f64,
    pub max_e_alpha_rad: f64,
    /// Mean |e_α| over the last [`SETTLED_S`] judged: what is left once the
    /// transient is over (a law that tracks to a bias shows it here) [rad].
    pub final_e_alpha_rad: f64,
    pub max_alpha_rad: f64,
    pub peak_tau_nm: f64,
    /// Motor speed relative to the body, max over both wheels [rad/s].
    pub peak_wheel_speed_rad_s: f64,
    /// ∫ Σ |τ_i (η_i − α̇)| dt: the drives' mechanical work, regeneration counted as spent [J].
    pub drive_energy_j: f64,
    /// Largest distance from the outer loops' reference point (motion cases) [m].
    pub max_position_error_m: Option<f64>,
    /// Rows judged (up to the fall).
    pub rows: usize,
}

/// The figures of `rows`, judged against the plant robot's limits and the
/// scenario's friction (`mu`). A limit the robot does not publish is not judged.
pub fn measure(rows: &[TrajectoryRow], robot: &RobotParams, mu: Option<f64>) -> Metrics {
    let fall = rows.iter().position(|r| r.alpha.abs() >= DEFAULT_FALL_LIMIT_RAD);
    let judged = &rows[..fall.unwrap_or(rows.len())];
    let mut m = Metrics {
        fell: fall.is_some(),
        time_to_fall_s: fall.map(|i| rows[i].t),
        rows: judged.len(),
        ..Metrics::default()
    };
    let (mut sum_sq, mut n_e) = (0.0, 0usize);
    let mut normal_min = f64::INFINITY;
    let mut mu_max: f64 = 0.0;
    for (i, r) in judged.iter().enumerate() {
        if let Some(e) = r.e_alpha {
            sum_sq += e * e;
            n_e += 1;
            m.max_e_alpha_rad = m.max_e_alpha_rad.max(e.abs());
        }
        m.max_alpha_rad = m.max_alpha_rad.max(r.alpha.abs());
        m.peak_tau_nm = m.peak_tau_nm.max(r.tau1.abs()).max(r.tau2.abs());
        let (w1, w2) = (r.eta1 - r.alpha_dot, r.eta2 - r.alpha_dot);
        m.peak_wheel_speed_rad_s = m.peak_wheel_speed_rad_s.max(w1.abs()).max(w2.abs());
        if let Some(next) = judged.get(i + 1) {
            m.drive_energy_j += ((r.tau1 * w1).abs() + (r.tau2 * w2).abs()) * (next.t - r.t);
        }
        if let (Some(x), Some(y)) = (r.x_ref, r.y_ref) {
            let e = (r.x - x).hypot(r.y - y);
            m.max_position_error_m = Some(m.max_position_error_m.unwrap_or(0.0).max(e));
        }
        normal_min = normal_min.min(r.normal1).min(r.normal2);
        mu_max = mu_max.max(r.mu_required);
    }
    m.rms_e_alpha_rad = if n_e > 0 { (sum_sq / n_e as f64).sqrt() } else { 0.0 };
    if let Some(last) = judged.last() {
        let tail: Vec<f64> = judged.iter().filter(|r| r.t >= last.t - SETTLED_S).filter_map(|r| r.e_alpha).collect();
        m.final_e_alpha_rad = tail.iter().map(|e| e.abs()).sum::<f64>() / tail.len().max(1) as f64;
    }
    let limits = robot.drive.unwrap_or_default();
    m.within_drive_limits = limits.max_torque_nm.is_none_or(|t| m.peak_tau_nm <= t * (1.0 + 1e-9))
        && limits.max_wheel_speed_rad_s.is_none_or(|w| m.peak_wheel_speed_rad_s <= w);
    m.within_friction = normal_min > 0.0 && mu.is_none_or(|mu| mu_max <= mu);
    m.success = !m.fell && m.within_drive_limits && m.within_friction;
    m
}

#[cfg(test)]
mod tests {
    use super::*;

    fn row(t: f64, alpha: f64, tau: f64, eta: f64) -> TrajectoryRow {
        TrajectoryRow {
            t,
            alpha,
            e_alpha: Some(alpha),
            tau1: tau,
            tau2: tau,
            eta1: eta,
            eta2: eta,
            normal1: 1.0,
            normal2: 1.0,
            ..TrajectoryRow::default()
        }
    }

    #[test]
    fn figures_add_up_and_a_fall_ends_the_judgement() {
        let robot = RobotParams::nxtway_gs();
        let rows = [row(0.0, 0.1, 0.1, 2.0), row(0.5, -0.2, 0.2, 1.0), row(1.0, 2.0, 9.0, 99.0)];
        let m = measure(&rows, &robot, None);
        assert!(m.fell && !m.success && m.time_to_fall_s == Some(1.0) && m.rows == 2);
        assert!((m.rms_e_alpha_rad - ((0.01 + 0.04) / 2.0_f64).sqrt()).abs() < 1e-15);
        assert!((m.final_e_alpha_rad - 0.15).abs() < 1e-15, "both judged rows are within the last second");
        assert_eq!((m.max_e_alpha_rad, m.max_alpha_rad, m.peak_tau_nm, m.peak_wheel_speed_rad_s), (0.2, 0.2, 0.2, 2.0));
        // Two wheels at 0.1 N·m × 2 rad/s for 0.5 s; the last row has no interval.
        assert!((m.drive_energy_j - 0.2).abs() < 1e-15, "{}", m.drive_energy_j);
        assert!(m.within_drive_limits && m.within_friction);
        let over = measure(&[row(0.0, 0.0, 0.5, 0.0)], &robot, None);
        assert!(!over.within_drive_limits && !over.success && !over.fell, "0.5 N·m is over the NXT's 0.38");
    }
}
