//! The LQR baseline's weights as a scenario gives them (`[controller.lqr]`),
//! validated like every other table: each Q symmetric positive
//! semidefinite, each R positive, every entry finite. Absent, they follow
//! Bryson's rule for the controller's robot: each state weighted by one
//! over its acceptable excursion squared, each torque by one over a tenth
//! of the robot's torque scale squared.

use crate::config::ConfigError;
use crate::params::RobotParams;
use nalgebra::{DMatrix, SMatrix, SymmetricEigen};
use serde::{Deserialize, Serialize};

/// Bryson's excursions: wheel travel [m] and speed [m/s] (converted to the
/// mean wheel angle by r), lean [rad] and lean rate [rad/s], heading [rad]
/// and yaw rate [rad/s].
pub const BRYSON_TRAVEL_M: f64 = 0.2;
pub const BRYSON_SPEED_M_S: f64 = 0.2;
pub const BRYSON_LEAN_RAD: f64 = 0.1;
pub const BRYSON_LEAN_RATE_RAD_S: f64 = 1.0;
pub const BRYSON_HEADING_RAD: f64 = 0.3;
pub const BRYSON_YAW_RATE_RAD_S: f64 = 1.0;
/// The torque excursion as a share of the robot's torque scale. A small
/// correction's torque, not the peak: with the peak, the design puts a
/// pole near −2000/s on the NXTway-GS, far beyond its drives' 30 Hz
/// current loop, and the real robot chatters at its torque limit.
pub const BRYSON_TORQUE_SHARE: f64 = 0.1;

/// A weight matrix: its diagonal (`[q1, q2, ...]`) or the whole matrix by
/// rows (`[[...], [...], ...]`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(untagged)]
pub enum Weight {
    Diagonal(Vec<f64>),
    Full(Vec<Vec<f64>>),
}

impl Weight {
    fn diagonal<const N: usize>(d: [f64; N]) -> Self {
        Weight::Diagonal(d.to_vec())
    }

    /// The N×N matrix, or why it is not one.
    fn matrix<const N: usize>(&self) -> Result<SMatrix<f64, N, N>, String> {
        match self {
            Weight::Diagonal(d) if d.len() == N => Ok(SMatrix::from_fn(|i, j| if i == j { d[i] } else { 0.0 })),
            Weight::Full(rows) if rows.len() == N && rows.iter().all(|r| r.len() == N) => {
                Ok(SMatrix::from_fn(|i, j| rows[i][j]))
            }
            _ => Err(format!("{N} numbers (the diagonal) or {N} rows of {N} numbers")),
        }
    }

    /// The matrix, checked finite, symmetric and positive semidefinite.
    fn checked<const N: usize>(&self) -> Result<SMatrix<f64, N, N>, String> {
        let m = self.matrix::<N>()?;
        if !m.iter().all(|v| v.is_finite()) {
            return Err("every entry must be a finite number".into());
        }
        let scale = m.amax().max(f64::MIN_POSITIVE);
        if (m - m.transpose()).amax() > 1e-12 * scale {
            return Err("must be symmetric".into());
        }
        let lowest = SymmetricEigen::new(DMatrix::from_column_slice(N, N, m.as_slice())).eigenvalues.min();
        if lowest < -1e-12 * scale {
            return Err(format!("must be positive semidefinite (an eigenvalue is {lowest:e})"));
        }
        Ok(m)
    }
}

/// Q and R of both channels: forward (φ̄, α, φ̄̇, α̇) with τ1 = τ2 = u_f,
/// yaw (θ, θ̇) with τ1 = −τ2 = u_y [SI units of the state and torque, squared, inverted].
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LqrWeights {
    pub q_forward: Weight,
    pub r_forward: f64,
    pub q_yaw: Weight,
    pub r_yaw: f64,
}

impl LqrWeights {
    /// Bryson's rule for `robot`: the torque scale is its peak torque where
    /// known, else m_b g l (what holds a lean of about a radian).
    pub fn bryson(robot: &RobotParams) -> Self {
        let r = robot.r_m;
        let scale = robot.drive.and_then(|d| d.max_torque_nm).unwrap_or(robot.m_b_kg * robot.g_m_s2 * robot.l_m);
        let tau = BRYSON_TORQUE_SHARE * scale;
        let w = |x: f64| 1.0 / (x * x);
        LqrWeights {
            q_forward: Weight::diagonal([
                w(BRYSON_TRAVEL_M / r),
                w(BRYSON_LEAN_RAD),
                w(BRYSON_SPEED_M_S / r),
                w(BRYSON_LEAN_RATE_RAD_S),
            ]),
            r_forward: w(tau),
            q_yaw: Weight::diagonal([w(BRYSON_HEADING_RAD), w(BRYSON_YAW_RATE_RAD_S)]),
            r_yaw: w(tau),
        }
    }

    /// Check every matrix, naming `key.q_forward` and so on.
    pub fn validate(&self, origin: &str, key: &str) -> Result<(), ConfigError> {
        let at = |k: &str, reason: String| ConfigError::new(origin, format!("{key}.{k}"), reason);
        self.q_forward.checked::<4>().map_err(|e| at("q_forward", e))?;
        self.q_yaw.checked::<2>().map_err(|e| at("q_yaw", e))?;
        for (k, r) in [("r_forward", self.r_forward), ("r_yaw", self.r_yaw)] {
            if !(r.is_finite() && r > 0.0) {
                return Err(at(k, format!("must be a finite number > 0, not {r}")));
            }
        }
        Ok(())
    }

    /// Q of the forward channel (validated weights; zero otherwise).
    pub fn q_forward_matrix(&self) -> SMatrix<f64, 4, 4> {
        self.q_forward.checked().unwrap_or_else(|_| SMatrix::zeros())
    }

    /// Q of the yaw channel (validated weights; zero otherwise).
    pub fn q_yaw_matrix(&self) -> SMatrix<f64, 2, 2> {
        self.q_yaw.checked().unwrap_or_else(|_| SMatrix::zeros())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_diagonal_and_a_full_matrix_give_the_same_q() {
        let d = Weight::Diagonal(vec![1.0, 2.0]);
        let f = Weight::Full(vec![vec![1.0, 0.0], vec![0.0, 2.0]]);
        assert_eq!(d.checked::<2>().unwrap(), f.checked::<2>().unwrap());
    }

    #[test]
    fn weights_that_are_not_positive_semidefinite_are_refused_by_key() {
        let good = LqrWeights::bryson(&RobotParams::nxtway_gs());
        good.validate("f.toml", "controller.lqr").unwrap();
        let cases = [
            (LqrWeights { q_yaw: Weight::Diagonal(vec![1.0, -1.0]), ..good.clone() }, "q_yaw", "semidefinite"),
            (
                LqrWeights { q_yaw: Weight::Full(vec![vec![1.0, 2.0], vec![2.0, 1.0]]), ..good.clone() },
                "q_yaw",
                "semidefinite",
            ),
            (
                LqrWeights { q_yaw: Weight::Full(vec![vec![1.0, 0.5], vec![0.0, 1.0]]), ..good.clone() },
                "q_yaw",
                "symmetric",
            ),
            (LqrWeights { q_forward: Weight::Diagonal(vec![1.0; 3]), ..good.clone() }, "q_forward", "4 numbers"),
            (LqrWeights { q_forward: Weight::Diagonal(vec![f64::NAN; 4]), ..good.clone() }, "q_forward", "finite"),
            (LqrWeights { r_forward: 0.0, ..good.clone() }, "r_forward", "> 0"),
            (LqrWeights { r_yaw: f64::INFINITY, ..good.clone() }, "r_yaw", "> 0"),
        ];
        for (w, key, why) in cases {
            let e = w.validate("f.toml", "controller.lqr").unwrap_err();
            assert_eq!(e.key, format!("controller.lqr.{key}"), "{e}");
            assert!(e.reason.contains(why), "{e}");
        }
    }
}
