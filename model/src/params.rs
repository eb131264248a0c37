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
    /// What the drives can deliver and how fast; absent = ideal drives.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub drive: Option<DriveLimits>,
    /// What the encoders and the IMU measure; absent = perfect sensors.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub sensors: Option<SensorModel>,
    /// Ground friction coefficient μ; absent = not checked.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub friction_mu: Option<f64>,
}

/// The wheel drives. Each field is optional: absent = ideal in that respect.
/// Limits apply with `plant.saturate` or `plant.realistic`; the dynamics
/// (bandwidth, delay) only with `plant.realistic`.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DriveLimits {
    /// Peak torque per wheel [N·m].
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub max_torque_nm: Option<f64>,
    /// Maximum wheel speed relative to the body [rad/s].
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub max_wheel_speed_rad_s: Option<f64>,
    /// Current-loop bandwidth: the torque follows the setpoint as a
    /// first-order lag with this corner frequency [Hz].
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub bandwidth_hz: Option<f64>,
    /// Transport delay from command to drive, in whole control periods.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub delay_periods: Option<u32>,
}

/// Longest transport delay a drive model holds [periods].
pub const MAX_DELAY_PERIODS: u32 = 64;

/// Sensor imperfections (with `plant.realistic`). Absent fields are perfect.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SensorModel {
    /// Wheel encoder counts per revolution: φ is quantised, η is the
    /// difference of quantised angles over one period.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub encoder_cpr: Option<u32>,
    /// Wheel speed from the angle difference over this many periods
    /// (1..=64; a coarse encoder at a high rate needs a window) [periods].
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub speed_window_periods: Option<u32>,
    /// IMU pitch: white noise (std dev) and constant bias [rad].
    #[serde(default)]
    pub alpha_noise_rad: f64,
    #[serde(default)]
    pub alpha_bias_rad: f64,
    /// IMU pitch rate: white noise (std dev) and constant bias [rad/s].
    #[serde(default)]
    pub rate_noise_rad_s: f64,
    #[serde(default)]
    pub rate_bias_rad_s: f64,
    /// Seed of the noise, so runs reproduce.
    #[serde(default)]
    pub seed: u64,
    /// A raw IMU instead of a pitch estimate: the plant reports α, α̇ from
    /// its estimator (`balbot_plant::estimator`) fed with the gyro, the
    /// accelerometer and the encoders; the `alpha_*`/`rate_*` fields must then be 0.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub imu: Option<RawImu>,
}

/// A strapdown IMU on the body at the axle (pitch plane): a gyro measuring
/// α̇ and an accelerometer measuring the specific force along the body's
/// forward and up axes, f_x = ẍ cos α − g sin α, f_z = ẍ sin α + g cos α
/// (ẍ: the axle's forward acceleration; yaw's centripetal part is lateral).
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawImu {
    /// Gyro white noise (std dev per sample) and constant bias [rad/s].
    pub gyro_noise_rad_s: f64,
    pub gyro_bias_rad_s: f64,
    /// Accelerometer white noise (std dev per sample, each axis) and the
    /// forward axis's constant bias (what calibration leaves) [m/s²].
    pub accel_noise_m_s2: f64,
    pub accel_bias_m_s2: f64,
}

impl RawImu {
    fn validate(&self, origin: &str) -> Result<(), ConfigError> {
        for (key, v) in [
            ("sensors.imu.gyro_noise_rad_s", self.gyro_noise_rad_s),
            ("sensors.imu.accel_noise_m_s2", self.accel_noise_m_s2),
        ] {
            if !(v.is_finite() && v >= 0.0) {
                return Err(ConfigError::new(origin, key, format!("must be finite and >= 0, got {v}")));
            }
        }
        crate::config::finite(origin, "sensors.imu.gyro_bias_rad_s", self.gyro_bias_rad_s)?;
        crate::config::finite(origin, "sensors.imu.accel_bias_m_s2", self.accel_bias_m_s2)
    }
}

/// Names of the built-in robots, for listings and error messages.
pub const PRESET_NAMES: [&str; 6] =
    ["nxtway-gs", "cyberpod", "nxtway-gs-real", "cyberpod-real", "nxtway-gs-imu", "cyberpod-imu"];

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
            drive: Some(DriveLimits {
                max_torque_nm: Some(0.38),
                max_wheel_speed_rad_s: Some(17.0),
                ..DriveLimits::default()
            }),
            sensors: None,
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
            sensors: None,
            friction_mu: None,
        }
    }

    /// The NXTway-GS as built: NXT motors at 8 V (0.38 N·m stall, 17 rad/s
    /// no-load), a PWM-driven motor's ~30 Hz torque response, one period of
    /// bus delay, 360-count encoders (1°, speed over a 10 ms window), a gyro
    /// with 0.005 rad/s noise and
    /// a pitch estimate with 2 mrad noise and 5 mrad bias. Rubber on a floor: μ 0.8.
    pub fn nxtway_gs_real() -> Self {
        Self {
            drive: Some(DriveLimits {
                max_torque_nm: Some(0.38),
                max_wheel_speed_rad_s: Some(17.0),
                bandwidth_hz: Some(30.0),
                delay_periods: Some(1),
            }),
            sensors: Some(SensorModel {
                encoder_cpr: Some(360),
                speed_window_periods: Some(10),
                alpha_noise_rad: 0.002,
                alpha_bias_rad: 0.005,
                rate_noise_rad_s: 0.005,
                rate_bias_rad_s: 0.0,
                seed: 1,
                imu: None,
            }),
            friction_mu: Some(0.8),
            ..Self::nxtway_gs()
        }
    }

    /// The Cyberpod with assumed Segway-class drives (not published):
    /// 40 N·m per wheel, 30 rad/s (5.9 m/s), 200 Hz current loop, one
    /// period of delay, 4096-count encoders, a 1 mrad / 2 mrad/s IMU.
    /// Tyres on asphalt: μ 0.7.
    pub fn cyberpod_real() -> Self {
        Self {
            drive: Some(DriveLimits {
                max_torque_nm: Some(40.0),
                max_wheel_speed_rad_s: Some(30.0),
                bandwidth_hz: Some(200.0),
                delay_periods: Some(1),
            }),
            sensors: Some(SensorModel {
                encoder_cpr: Some(4096),
                speed_window_periods: Some(2),
                alpha_noise_rad: 0.001,
                alpha_bias_rad: 0.002,
                rate_noise_rad_s: 0.002,
                rate_bias_rad_s: 0.0,
                seed: 2,
                imu: None,
            }),
            friction_mu: Some(0.7),
            ..Self::cyberpod()
        }
    }

    /// The NXTway-GS as built, with its raw IMU instead of a pitch
    /// estimate: an NXT gyro (0.005 rad/s noise, 0.02 rad/s bias, as an
    /// uncalibrated HiTechnic gyro drifts) and an accelerometer (0.05 m/s²
    /// noise, 0.005 m/s² bias left after calibration).
    pub fn nxtway_gs_imu() -> Self {
        let mut p = Self::nxtway_gs_real();
        p.sensors = Some(SensorModel {
            alpha_noise_rad: 0.0,
            alpha_bias_rad: 0.0,
            rate_noise_rad_s: 0.0,
            imu: Some(RawImu {
                gyro_noise_rad_s: 0.005,
                gyro_bias_rad_s: 0.02,
                accel_noise_m_s2: 0.05,
                accel_bias_m_s2: 0.005,
            }),
            ..p.sensors.unwrap_or_default()
        });
        p
    }

    /// The Cyberpod as assumed, with a raw automotive-grade IMU (0.002 rad/s
    /// gyro noise, 0.01 rad/s bias; 0.02 m/s² accelerometer noise, 0.005 bias).
    pub fn cyberpod_imu() -> Self {
        let mut p = Self::cyberpod_real();
        p.sensors = Some(SensorModel {
            alpha_noise_rad: 0.0,
            alpha_bias_rad: 0.0,
            rate_noise_rad_s: 0.0,
            imu: Some(RawImu {
                gyro_noise_rad_s: 0.002,
                gyro_bias_rad_s: 0.01,
                accel_noise_m_s2: 0.02,
                accel_bias_m_s2: 0.005,
            }),
            ..p.sensors.unwrap_or_default()
        });
        p
    }

    /// A built-in robot by name.
    pub fn preset(name: &str) -> Option<Self> {
        match name {
            "nxtway-gs" => Some(Self::nxtway_gs()),
            "cyberpod" => Some(Self::cyberpod()),
            "nxtway-gs-real" => Some(Self::nxtway_gs_real()),
            "cyberpod-real" => Some(Self::cyberpod_real()),
            "nxtway-gs-imu" => Some(Self::nxtway_gs_imu()),
            "cyberpod-imu" => Some(Self::cyberpod_imu()),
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
            if let Some(f) = drive.bandwidth_hz {
                positive(origin, "drive.bandwidth_hz", f)?;
            }
            if let Some(d) = drive.delay_periods {
                if d > MAX_DELAY_PERIODS {
                    return Err(ConfigError::new(
                        origin,
                        "drive.delay_periods",
                        format!("at most {MAX_DELAY_PERIODS}, got {d}"),
                    ));
                }
            }
        }
        if let Some(s) = &self.sensors {
            if s.encoder_cpr == Some(0) {
                return Err(ConfigError::new(origin, "sensors.encoder_cpr", "must be > 0"));
            }
            if let Some(w) = s.speed_window_periods {
                if !(1..=MAX_DELAY_PERIODS).contains(&w) {
                    return Err(ConfigError::new(
                        origin,
                        "sensors.speed_window_periods",
                        format!("must be in 1..={MAX_DELAY_PERIODS}, got {w}"),
                    ));
                }
            }
            for (key, v) in
                [("sensors.alpha_noise_rad", s.alpha_noise_rad), ("sensors.rate_noise_rad_s", s.rate_noise_rad_s)]
            {
                if !(v.is_finite() && v >= 0.0) {
                    return Err(ConfigError::new(origin, key, format!("must be finite and >= 0, got {v}")));
                }
            }
            for (key, v) in
                [("sensors.alpha_bias_rad", s.alpha_bias_rad), ("sensors.rate_bias_rad_s", s.rate_bias_rad_s)]
            {
                crate::config::finite(origin, key, v)?;
            }
            if let Some(imu) = &s.imu {
                imu.validate(origin)?;
                let direct = [s.alpha_noise_rad, s.alpha_bias_rad, s.rate_noise_rad_s, s.rate_bias_rad_s];
                if direct.iter().any(|v| *v != 0.0) {
                    return Err(ConfigError::new(
                        origin,
                        "sensors.imu",
                        "a raw IMU replaces the direct pitch readings: set alpha_*/rate_* to 0",
                    ));
                }
                if s.encoder_cpr.is_none() {
                    return Err(ConfigError::new(
                        origin,
                        "sensors.imu",
                        "the estimator needs encoders (sensors.encoder_cpr)",
                    ));
                }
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
