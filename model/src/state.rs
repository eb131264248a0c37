//! The robot's full state: q = (x, y, θ, φ1, φ2, α), η = (φ̇1, φ̇2), α̇.

use nalgebra::{SVector, Vector2, Vector3, Vector6};

/// Number of scalars in a [`RobotState`] (6 + 2 + 1).
pub const STATE_DIM: usize = 9;

/// Index of each generalised coordinate in `q`.
pub mod q_index {
    pub const X: usize = 0;
    pub const Y: usize = 1;
    pub const THETA: usize = 2;
    pub const PHI1: usize = 3;
    pub const PHI2: usize = 4;
    pub const ALPHA: usize = 5;
}

/// Full state of the nonholonomic model.
///
/// Positions in m, angles in rad (φ_i absolute, α = 0 upright, > 0 leaning
/// forward), η_i = φ̇_i and α̇ in rad/s. Wheel 1 is the right wheel.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct RobotState {
    pub q: Vector6<f64>,
    pub eta: Vector2<f64>,
    pub alpha_dot: f64,
}

impl RobotState {
    /// From the arrays a wire sample carries: q, η, α̇.
    pub fn from_arrays(q: &[f64; 6], eta: &[f64; 2], alpha_dot: f64) -> Self {
        Self { q: Vector6::from(*q), eta: Vector2::from(*eta), alpha_dot }
    }

    pub fn alpha(&self) -> f64 {
        self.q[q_index::ALPHA]
    }

    pub fn theta(&self) -> f64 {
        self.q[q_index::THETA]
    }

    /// ν = (η1, η2, α̇), the velocities the reduced dynamics act on.
    pub fn nu(&self) -> Vector3<f64> {
        Vector3::new(self.eta[0], self.eta[1], self.alpha_dot)
    }

    pub fn is_finite(&self) -> bool {
        self.q.iter().all(|v| v.is_finite()) && self.eta.iter().all(|v| v.is_finite()) && self.alpha_dot.is_finite()
    }

    /// Flatten for the integrator: (q, η, α̇).
    pub fn to_vector(&self) -> SVector<f64, STATE_DIM> {
        let mut v = SVector::<f64, STATE_DIM>::zeros();
        v.fixed_rows_mut::<6>(0).copy_from(&self.q);
        v[6] = self.eta[0];
        v[7] = self.eta[1];
        v[8] = self.alpha_dot;
        v
    }

    pub fn from_vector(v: &SVector<f64, STATE_DIM>) -> Self {
        Self { q: v.fixed_rows::<6>(0).into_owned(), eta: Vector2::new(v[6], v[7]), alpha_dot: v[8] }
    }
}

/// Accelerations from the forward dynamics.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Accel {
    /// η̇ [rad/s²].
    pub eta_dot: Vector2<f64>,
    /// α̈ [rad/s²].
    pub alpha_ddot: f64,
}
