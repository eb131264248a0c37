//! The controller's model of the robot, which need not be the plant's:
//! a scenario's `[controller.model]` gives the controller its own robot (a
//! preset or a file) and/or factors on each parameter. A real robot's mass,
//! centre-of-mass height and inertias are known to perhaps ±10–20 %; how a
//! law degrades with that error decides whether it survives hardware.

use crate::config::{positive, ConfigError};
use crate::params::RobotParams;
use serde::{Deserialize, Serialize};

/// `[controller.model]`.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ControllerModelSpec {
    /// The controller's own robot instead of the plant's (`preset` or `file`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub robot: Option<crate::scenario::RobotSource>,
    /// Factors on the parameters (after `robot`), by the robot file's keys.
    #[serde(default)]
    pub scale: Scale,
}

/// A factor per parameter (absent: 1).
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Scale {
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub m_b_kg: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub m_w_kg: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub l_m: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub r_m: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub b_m: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub i_bx_kg_m2: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub i_by_kg_m2: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub i_bz_kg_m2: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub i_wa_kg_m2: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub i_wd_kg_m2: Option<f64>,
}

impl Scale {
    /// Every factor with its key and the parameter it scales.
    fn each(&self, p: &mut RobotParams, mut f: impl FnMut(&'static str, Option<f64>, &mut f64)) {
        f("m_b_kg", self.m_b_kg, &mut p.m_b_kg);
        f("m_w_kg", self.m_w_kg, &mut p.m_w_kg);
        f("l_m", self.l_m, &mut p.l_m);
        f("r_m", self.r_m, &mut p.r_m);
        f("b_m", self.b_m, &mut p.b_m);
        f("i_bx_kg_m2", self.i_bx_kg_m2, &mut p.i_bx_kg_m2);
        f("i_by_kg_m2", self.i_by_kg_m2, &mut p.i_by_kg_m2);
        f("i_bz_kg_m2", self.i_bz_kg_m2, &mut p.i_bz_kg_m2);
        f("i_wa_kg_m2", self.i_wa_kg_m2, &mut p.i_wa_kg_m2);
        f("i_wd_kg_m2", self.i_wd_kg_m2, &mut p.i_wd_kg_m2);
    }

    /// `base` with every factor applied; a factor must be finite and > 0.
    pub fn apply(&self, base: &RobotParams, origin: &str) -> Result<RobotParams, ConfigError> {
        let mut p = *base;
        let mut error = None;
        self.each(&mut p, |key, factor, value| {
            if let (Some(k), None) = (factor, &error) {
                match positive(origin, &format!("controller.model.scale.{key}"), k) {
                    Ok(()) => *value *= k,
                    Err(e) => error = Some(e),
                }
            }
        });
        match error {
            Some(e) => Err(e),
            None => Ok(p),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn factors_scale_their_parameter_and_nothing_else() {
        let base = RobotParams::nxtway_gs();
        let s = Scale { m_b_kg: Some(1.2), l_m: Some(0.9), ..Scale::default() };
        let p = s.apply(&base, "t").unwrap();
        assert_eq!(p.m_b_kg, base.m_b_kg * 1.2);
        assert_eq!(p.l_m, base.l_m * 0.9);
        assert_eq!(RobotParams { m_b_kg: base.m_b_kg, l_m: base.l_m, ..p }, base);
        assert_eq!(Scale::default().apply(&base, "t").unwrap(), base);
    }

    #[test]
    fn a_factor_that_is_not_positive_is_refused_by_key() {
        let s = Scale { i_by_kg_m2: Some(-1.0), ..Scale::default() };
        let e = s.apply(&RobotParams::nxtway_gs(), "s.toml").unwrap_err().to_string();
        assert!(e.contains("controller.model.scale.i_by_kg_m2"), "{e}");
    }
}
