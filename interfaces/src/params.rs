//! Robot parameters (model document §1 and §6) and the published presets.

use crate::config::{parse_toml, positive, read_toml, ConfigError};
use serde::{Deserialize, Serialize};
use std::path::Path;

/// Standard gravity used by both published parameter sets [m/s²].
pub const STANDARD_GRAVITY_M_S2: f64 = 9.81;

fn default_gravity() -> f64 {
    STANDARD_GRAVITY_M_S2
}

/// Physical parameters of a two-wheeled balancing robot, in SI units.
///
/// Field names carry the symbol of the model document and the unit.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RobotParams {
    /// Body mass m_b [kg].
    pub m_b_kg: f64,
    /// Mass of ONE wheel m_w [kg].
    pub m_w_kg: f64,
    /// Axle → body centre of mass l [m].
    pub l_m: f64,
    /// Wheel radius r [m].
    pub r_m: f64,
    /// HALF track b (axle centre → wheel) [m].
    pub b_m: f64,
    /// Gravity g [m/s²].
    #[serde(default = "default_gravity")]
    pub g_m_s2: f64,
    /// Body roll inertia about its CoM I_bx [kg m²].
    pub i_bx_kg_m2: f64,
    /// Body pitch inertia about its CoM I_by [kg m²].
    pub i_by_kg_m2: f64,
    /// Body yaw inertia (upright) about its CoM I_bz [kg m²].
    pub i_bz_kg_m2: f64,
    /// Wheel spin inertia I_wa [kg m²].
    pub i_wa_kg_m2: f64,
    /// Wheel diametral inertia I_wd [kg m²].
    pub i_wd_kg_m2: f64,
    /// What the drives can deliver; absent = ideal drives.
    #[serde(default)]
    pub drive: Option<DriveLimits>,
    /// Ground friction coefficient μ; absent = not checked.
    #[serde(default)]
    pub friction_mu: Option<f64>,
}

/// Limits of the wheel drives. Each is optional: absent = unlimited.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DriveLimits {
    /// Peak torque per wheel [N·m].
    #[serde(default)]
    pub max_torque_nm: Option<f64>,
    /// Maximum wheel speed relative to the body [rad/s].
    #[serde(default)]
    pub max_wheel_speed_rad_s: Option<f64>,
}

/// Names of the built-in robots, for listings and error messages.
pub const PRESET_NAMES: [&str; 2] = ["nxtway-gs", "cyberpod"];

impl RobotParams {
    /// LEGO NXTway-GS (Yamamoto 2008), NXT motors at 8 V.
    pub fn nxtway_gs() -> Self {
        Self {
            m_b_kg: 0.6,
            m_w_kg: 0.03,
            l_m: 0.072,
            r_m: 0.04,
            b_m: 0.07,
            g_m_s2: STANDARD_GRAVITY_M_S2,
            i_bx_kg_m2: 2.0168e-3,
            i_by_kg_m2: 1.0368e-3,
            i_bz_kg_m2: 1.06e-3,
            i_wa_kg_m2: 2.4e-5,
            i_wd_kg_m2: 1.2e-5,
            drive: Some(DriveLimits { max_torque_nm: Some(0.38), max_wheel_speed_rad_s: Some(17.0) }),
            friction_mu: None,
        }
    }

    /// Segway-class "Cyberpod" (Caltech segway_sim identified model).
    /// Its drive limits are not published.
    pub fn cyberpod() -> Self {
        Self {
            m_b_kg: 44.798,
            m_w_kg: 2.485,
            l_m: 0.166845864363019,
            r_m: 0.195,
            b_m: 0.25,
            g_m_s2: STANDARD_GRAVITY_M_S2,
            i_bx_kg_m2: 3.604960049044268,
            i_by_kg_m2: 3.836289730154863,
            i_bz_kg_m2: 1.069672194414735,
            i_wa_kg_m2: 0.055936595310797,
            i_wd_kg_m2: 0.0279682976553985,
            drive: None,
            friction_mu: None,
        }
    }

    /// A built-in robot by name.
    pub fn preset(name: &str) -> Option<Self> {
        match name {
            "nxtway-gs" => Some(Self::nxtway_gs()),
            "cyberpod" => Some(Self::cyberpod()),
            _ => None,
        }
    }

    /// Parse and validate a robot description.
    pub fn from_toml_str(text: &str, origin: &str) -> Result<Self, ConfigError> {
        let params: Self = parse_toml(text, origin)?;
        params.validate(origin)?;
        Ok(params)
    }

    /// Read, parse and validate a robot file.
    pub fn from_file(path: &Path) -> Result<Self, ConfigError> {
        let params: Self = read_toml(path)?;
        params.validate(&path.display().to_string())?;
        Ok(params)
    }

    /// Every quantity must be finite and strictly positive: a zero inertia
    /// makes M* singular, a zero radius divides by zero.
    pub fn validate(&self, origin: &str) -> Result<(), ConfigError> {
        let fields = [
            ("m_b_kg", self.m_b_kg),
            ("m_w_kg", self.m_w_kg),
            ("l_m", self.l_m),
            ("r_m", self.r_m),
            ("b_m", self.b_m),
            ("g_m_s2", self.g_m_s2),
            ("i_bx_kg_m2", self.i_bx_kg_m2),
            ("i_by_kg_m2", self.i_by_kg_m2),
            ("i_bz_kg_m2", self.i_bz_kg_m2),
            ("i_wa_kg_m2", self.i_wa_kg_m2),
            ("i_wd_kg_m2", self.i_wd_kg_m2),
        ];
        for (key, value) in fields {
            positive(origin, key, value)?;
        }
        if let Some(drive) = &self.drive {
            if let Some(t) = drive.max_torque_nm {
                positive(origin, "drive.max_torque_nm", t)?;
            }
            if let Some(w) = drive.max_wheel_speed_rad_s {
                positive(origin, "drive.max_wheel_speed_rad_s", w)?;
            }
        }
        if let Some(mu) = self.friction_mu {
            positive(origin, "friction_mu", mu)?;
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn presets_validate() {
        for name in PRESET_NAMES {
            RobotParams::preset(name).unwrap().validate(name).unwrap();
        }
    }

    #[test]
    fn round_trips_through_toml() {
        let p = RobotParams::cyberpod();
        let text = toml::to_string(&p).unwrap();
        assert_eq!(RobotParams::from_toml_str(&text, "x").unwrap(), p);
    }

    #[test]
    fn negative_mass_is_named() {
        let mut p = RobotParams::nxtway_gs();
        p.m_b_kg = -0.6;
        let text = toml::to_string(&p).unwrap();
        let err = RobotParams::from_toml_str(&text, "robot.toml").unwrap_err();
        assert_eq!(err.key, "m_b_kg");
        assert!(err.to_string().contains("robot.toml"), "{err}");
        assert!(err.reason.contains("> 0"), "{err}");
    }

    #[test]
    fn unknown_and_missing_keys_are_named() {
        let text = toml::to_string(&RobotParams::nxtway_gs()).unwrap();
        let err = RobotParams::from_toml_str(&format!("{text}\nmass_typo = 1.0\n"), "r.toml").unwrap_err();
        assert!(err.reason.contains("mass_typo"), "{err}");
        let without_l: String = text.lines().filter(|l| !l.starts_with("l_m")).collect::<Vec<_>>().join("\n");
        let err = RobotParams::from_toml_str(&without_l, "r.toml").unwrap_err();
        assert!(err.reason.contains("l_m"), "{err}");
    }

    #[test]
    fn non_finite_is_rejected() {
        let mut p = RobotParams::nxtway_gs();
        p.i_wa_kg_m2 = f64::NAN;
        assert_eq!(p.validate("x").unwrap_err().key, "i_wa_kg_m2");
        let err = RobotParams::from_toml_str("m_b_kg = nan", "x").unwrap_err();
        assert!(!err.reason.is_empty());
    }
}
