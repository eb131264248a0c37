//! Gains of the control law.
//!
//! The paper's sufficient conditions (K_p > 1 + K3²/2, K_d > 1 + K2²/2 with
//! K2 = K_p + K_d − 1) cannot be met: K2 ≥ K_d makes the second one
//! (K_d − 1)² + 1 < 0. They are not checked. The closed loop is a cascade —
//! e_η decays as e^(−K_m t) and drives the Hurwitz system
//! ë_α + K_d ė_α + K_p e_α = K_m γ(α)ᵀ e_η through a bounded gain — so any
//! K_m, K_p, K_d > 0 is exponentially stable while the torque-free row keeps
//! authority. Positivity is the whole requirement.

use crate::config::{positive, ConfigError};
use serde::{Deserialize, Serialize};

/// K_m (diagonal, per wheel) [1/s], K_p [1/s²], K_d [1/s].
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Gains {
    #[serde(deserialize_with = "crate::config::exactly")]
    pub k_m: [f64; 2],
    pub k_p: f64,
    pub k_d: f64,
}

impl Gains {
    /// The paper's §5 gains: K_m = 50, K_p = 100, K_d = 50.
    pub const PAPER: Gains = Gains { k_m: [50.0, 50.0], k_p: 100.0, k_d: 50.0 };

    pub fn validate(&self, origin: &str, key: &str) -> Result<(), ConfigError> {
        positive(origin, &format!("{key}.k_m[0]"), self.k_m[0])?;
        positive(origin, &format!("{key}.k_m[1]"), self.k_m[1])?;
        positive(origin, &format!("{key}.k_p"), self.k_p)?;
        positive(origin, &format!("{key}.k_d"), self.k_d)
    }
}
