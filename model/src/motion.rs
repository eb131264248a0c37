//! A scenario's `[motion]` table: what the robot should do beyond balancing
//! — hold its place, drive at a speed, turn, reach a pose, follow a path —
//! the outer loops' gains and the limits its references keep to. The same
//! timed `commands` list is what `balbot drive --script` sends.

use crate::config::{finite, positive, ConfigError};
use serde::{Deserialize, Serialize};

/// A motion goal.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "kebab-case", deny_unknown_fields)]
pub enum Goal {
    /// Stop (ramping down) and hold the place where it stopped.
    Hold,
    /// Drive at v [m/s] turning at ω [rad/s].
    Velocity { v_m_s: f64, omega_rad_s: f64 },
    /// Reach a pose: turn to face it, drive there, turn to θ.
    Pose { x_m: f64, y_m: f64, theta_rad: f64 },
    /// A figure eight from where the robot starts: two lobes of `lobe_m`
    /// each, at `speed_m_s` along the path.
    FigureEight { lobe_m: f64, speed_m_s: f64 },
}

/// One entry of a command list: a goal from plant time `at_s` on.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TimedCommand {
    pub at_s: f64,
    /// Velocity entry: v [m/s] (ω defaults to 0).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub v_m_s: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub omega_rad_s: Option<f64>,
    /// Pose entry: x, y [m] and θ [rad], all three.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub x_m: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub y_m: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub theta_rad: Option<f64>,
    /// Hold entry: stop and hold here.
    #[serde(default)]
    pub hold: bool,
}

impl TimedCommand {
    /// The goal this entry sets; an error names what is wrong with it.
    pub fn goal(&self) -> Result<Goal, String> {
        let velocity = self.v_m_s.is_some() || self.omega_rad_s.is_some();
        let pose = self.x_m.is_some() || self.y_m.is_some() || self.theta_rad.is_some();
        match (velocity, pose, self.hold) {
            (true, false, false) => {
                Ok(Goal::Velocity { v_m_s: self.v_m_s.unwrap_or(0.0), omega_rad_s: self.omega_rad_s.unwrap_or(0.0) })
            }
            (false, true, false) => match (self.x_m, self.y_m, self.theta_rad) {
                (Some(x_m), Some(y_m), Some(theta_rad)) => Ok(Goal::Pose { x_m, y_m, theta_rad }),
                _ => Err("a pose entry needs all of x_m, y_m and theta_rad".into()),
            },
            (false, false, true) => Ok(Goal::Hold),
            _ => Err("an entry is one of: v_m_s/omega_rad_s, x_m/y_m/theta_rad, or hold = true".into()),
        }
    }
}

/// Gains of the outer loops.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MotionGains {
    /// Along-track position error → speed [1/s].
    pub position: f64,
    /// Speed error → acceleration [1/s].
    pub velocity: f64,
    /// Integral of the along-track position error → acceleration [1/s³]
    /// (takes out a constant lean bias: an IMU's, a CoM's offset).
    #[serde(default)]
    pub integral: f64,
    /// Heading error → yaw rate [1/s].
    pub heading: f64,
    /// Cross-track error → yaw rate, per m/s of speed [1/m²·s... rad/(m·m)].
    pub cross_track: f64,
    /// Yaw-rate error → differential wheel acceleration [1/s].
    pub yaw_rate: f64,
    /// Corner of the third-order filter that makes α_d, α̇_d, α̈_d smooth
    /// [rad/s]; keep it below the inner loop's slow pole.
    pub lean_filter_rad_s: f64,
}

/// What the references keep to.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MotionLimits {
    pub speed_m_s: f64,
    pub accel_m_s2: f64,
    pub jerk_m_s3: f64,
    pub yaw_rate_rad_s: f64,
    pub yaw_accel_rad_s2: f64,
    /// Largest lean the outer loop asks of the inner one [rad].
    pub lean_rad: f64,
}

/// What no balancing robot drives at: the limits a commander checks
/// against when it is not told the robot's scenario.
pub const SANITY_LIMITS: MotionLimits = MotionLimits {
    speed_m_s: 10.0,
    accel_m_s2: 10.0,
    jerk_m_s3: 100.0,
    yaw_rate_rad_s: 10.0,
    yaw_accel_rad_s2: 100.0,
    lean_rad: 0.5,
};

/// The `[motion]` table.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MotionSpec {
    /// The goal from the start.
    #[serde(default = "hold")]
    pub goal: Goal,
    /// Goals from plant times on (a drive script's `commands`).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub commands: Vec<TimedCommand>,
    pub gains: MotionGains,
    pub limits: MotionLimits,
}

fn hold() -> Goal {
    Goal::Hold
}

/// A drive script file: `commands = [...]`, validated against `limits`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DriveScript {
    pub commands: Vec<TimedCommand>,
}

/// The latest plant time a command may start at [s]: a year. Beyond it
/// is a typo (or 1e300), and a script would wait for it for ever.
pub const MAX_COMMAND_TIME_S: f64 = 365.0 * 86_400.0;

/// Check a command list: in time order, each entry one kind, finite, within `limits`.
pub fn validate_commands(
    origin: &str,
    key: &str,
    commands: &[TimedCommand],
    limits: &MotionLimits,
) -> Result<(), ConfigError> {
    let mut last = f64::NEG_INFINITY;
    for (i, c) in commands.iter().enumerate() {
        let k = |f: &str| format!("{key}[{i}].{f}");
        finite(origin, &k("at_s"), c.at_s)?;
        if !(0.0..=MAX_COMMAND_TIME_S).contains(&c.at_s) {
            return Err(ConfigError::new(
                origin,
                k("at_s"),
                format!("must be in [0, {MAX_COMMAND_TIME_S:e}] s (a year), got {}", c.at_s),
            ));
        }
        if c.at_s < last {
            return Err(ConfigError::new(
                origin,
                k("at_s"),
                format!("commands must be in time order: {} comes after {last}", c.at_s),
            ));
        }
        last = c.at_s;
        let goal = c.goal().map_err(|e| ConfigError::new(origin, format!("{key}[{i}]"), e))?;
        validate_goal(origin, &format!("{key}[{i}]"), &goal, limits)?;
    }
    Ok(())
}

fn validate_goal(origin: &str, key: &str, goal: &Goal, limits: &MotionLimits) -> Result<(), ConfigError> {
    let k = |f: &str| format!("{key}.{f}");
    match *goal {
        Goal::Hold => Ok(()),
        Goal::Velocity { v_m_s, omega_rad_s } => {
            finite(origin, &k("v_m_s"), v_m_s)?;
            finite(origin, &k("omega_rad_s"), omega_rad_s)?;
            if v_m_s.abs() > limits.speed_m_s {
                return Err(ConfigError::new(
                    origin,
                    k("v_m_s"),
                    format!("{v_m_s} m/s is beyond the speed limit {} m/s (motion.limits.speed_m_s)", limits.speed_m_s),
                ));
            }
            if omega_rad_s.abs() > limits.yaw_rate_rad_s {
                return Err(ConfigError::new(
                    origin,
                    k("omega_rad_s"),
                    format!(
                        "{omega_rad_s} rad/s is beyond the yaw-rate limit {} rad/s (motion.limits.yaw_rate_rad_s)",
                        limits.yaw_rate_rad_s
                    ),
                ));
            }
            Ok(())
        }
        Goal::Pose { x_m, y_m, theta_rad } => {
            finite(origin, &k("x_m"), x_m)?;
            finite(origin, &k("y_m"), y_m)?;
            finite(origin, &k("theta_rad"), theta_rad)
        }
        Goal::FigureEight { lobe_m, speed_m_s } => {
            positive(origin, &k("lobe_m"), lobe_m)?;
            positive(origin, &k("speed_m_s"), speed_m_s)?;
            if speed_m_s > limits.speed_m_s {
                return Err(ConfigError::new(
                    origin,
                    k("speed_m_s"),
                    format!("{speed_m_s} m/s is beyond the speed limit {} m/s", limits.speed_m_s),
                ));
            }
            Ok(())
        }
    }
}

impl MotionSpec {
    pub fn validate(&self, origin: &str) -> Result<(), ConfigError> {
        let g = &self.gains;
        for (key, v) in [
            ("motion.gains.position", g.position),
            ("motion.gains.velocity", g.velocity),
            ("motion.gains.heading", g.heading),
            ("motion.gains.cross_track", g.cross_track),
            ("motion.gains.yaw_rate", g.yaw_rate),
            ("motion.gains.lean_filter_rad_s", g.lean_filter_rad_s),
        ] {
            positive(origin, key, v)?;
        }
        finite(origin, "motion.gains.integral", g.integral)?;
        if g.integral < 0.0 {
            return Err(ConfigError::new(origin, "motion.gains.integral", format!("must be >= 0, got {}", g.integral)));
        }
        let l = &self.limits;
        for (key, v) in [
            ("motion.limits.speed_m_s", l.speed_m_s),
            ("motion.limits.accel_m_s2", l.accel_m_s2),
            ("motion.limits.jerk_m_s3", l.jerk_m_s3),
            ("motion.limits.yaw_rate_rad_s", l.yaw_rate_rad_s),
            ("motion.limits.yaw_accel_rad_s2", l.yaw_accel_rad_s2),
            ("motion.limits.lean_rad", l.lean_rad),
        ] {
            positive(origin, key, v)?;
        }
        if l.lean_rad >= 1.0 {
            return Err(ConfigError::new(
                origin,
                "motion.limits.lean_rad",
                format!("must be below 1 rad, got {}", l.lean_rad),
            ));
        }
        validate_goal(origin, "motion.goal", &self.goal, l)?;
        validate_commands(origin, "motion.commands", &self.commands, l)
    }
}

/// An angle in [−π, π) [rad].
pub fn wrap_angle(angle_rad: f64) -> f64 {
    use std::f64::consts::{PI, TAU};
    (angle_rad + PI).rem_euclid(TAU) - PI
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_command_entry_is_one_kind() {
        let v = TimedCommand {
            at_s: 0.0,
            v_m_s: Some(0.2),
            omega_rad_s: None,
            x_m: None,
            y_m: None,
            theta_rad: None,
            hold: false,
        };
        assert_eq!(v.goal().unwrap(), Goal::Velocity { v_m_s: 0.2, omega_rad_s: 0.0 });
        let both = TimedCommand { x_m: Some(1.0), ..v };
        assert!(both.goal().is_err());
        let half_pose = TimedCommand { v_m_s: None, x_m: Some(1.0), ..v };
        assert!(half_pose.goal().unwrap_err().contains("all of"));
    }
}
