//! Motion commands from another process into the outer loops: screening
//! (what the wire promises to reject) and the deadman. Pure and
//! allocation-free, in plant time, so a lockstep run with a commander is as
//! deterministic as one without.

use super::{Motion, Refusal};
use balbot_model::motion::MotionLimits;
use balbot_model::Goal;
use balbot_wire::{command_flags, motion_mode, ns_to_s, MotionCommand, FUTURE_TOLERANCE_NS};

/// Positions beyond this are no goal but a corrupted number [m].
pub const MAX_GOAL_DISTANCE_M: f64 = 10_000.0;

/// Why a command was not taken (the previous goal is kept).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Rejection {
    NonFinite,
    UnknownMode,
    UnknownFlags,
    /// Stamped more than `FUTURE_TOLERANCE_NS` ahead of our clock.
    FromTheFuture,
    /// An immediate command older than the deadman's timeout.
    Stale,
    /// Not newer than the last taken one (a duplicate or a replay).
    Repeated,
    /// Speed, yaw rate or position beyond the scenario's `[motion.limits]`.
    OutOfRange,
    /// Starts before a goal already waiting.
    OutOfOrder,
    QueueFull,
}

/// The command intake of one controller.
#[derive(Debug, Clone, PartialEq)]
pub struct Intake {
    timeout_s: f64,
    limits: MotionLimits,
    /// (seq, publish time) of the last command taken.
    last: Option<(u64, u64)>,
    /// Plant time of the last command taken; None: no commander drives.
    last_taken_s: Option<f64>,
    pub taken: u64,
    pub rejected: u64,
    pub deadman_stops: u64,
}

impl Intake {
    pub fn new(timeout_s: f64, limits: MotionLimits) -> Self {
        Self { timeout_s, limits, last: None, last_taken_s: None, taken: 0, rejected: 0, deadman_stops: 0 }
    }

    /// Screen `cmd`, received at CLOCK_MONOTONIC `now_ns` and plant time
    /// `t_s`, and queue its goal.
    pub fn take(&mut self, cmd: &MotionCommand, now_ns: u64, t_s: f64, motion: &mut Motion) -> Result<(), Rejection> {
        let verdict = self.screen(cmd, now_ns).and_then(|goal| {
            let start_s = if cmd.start_plant_time_ns == 0 { t_s } else { ns_to_s(cmd.start_plant_time_ns) };
            motion.schedule(goal, start_s).map_err(|r| match r {
                Refusal::OutOfOrder => Rejection::OutOfOrder,
                Refusal::QueueFull => Rejection::QueueFull,
            })
        });
        match verdict {
            Ok(()) => {
                self.last = Some((cmd.seq, cmd.publish_time_ns));
                self.last_taken_s = Some(t_s);
                self.taken += 1;
            }
            Err(_) => self.rejected += 1,
        }
        verdict
    }

    fn screen(&self, cmd: &MotionCommand, now_ns: u64) -> Result<Goal, Rejection> {
        values_ok(cmd)?;
        if cmd.publish_time_ns > now_ns.saturating_add(FUTURE_TOLERANCE_NS) {
            return Err(Rejection::FromTheFuture);
        }
        if cmd.start_plant_time_ns == 0 && ns_to_s(now_ns.saturating_sub(cmd.publish_time_ns)) > self.timeout_s {
            return Err(Rejection::Stale);
        }
        if self.last.is_some_and(|(seq, t)| cmd.seq <= seq && cmd.publish_time_ns <= t) {
            return Err(Rejection::Repeated);
        }
        goal_of(cmd, &self.limits)
    }

    /// The deadman, once per tick at plant time `t_s`: a commander that went
    /// silent for the timeout (after its last command was taken and after
    /// its last scheduled goal started) stops the robot, which then holds
    /// where it stopped. Goals still waiting are the commander's word for
    /// what comes next, so they keep it alive. True when it tripped now.
    pub fn watch(&mut self, t_s: f64, motion: &mut Motion) -> bool {
        let Some(last_s) = self.last_taken_s else { return false };
        if motion.waiting() > 0 || matches!(motion.goal(), Goal::Hold) {
            return false;
        }
        if t_s - last_s.max(motion.started_s()) <= self.timeout_s {
            return false;
        }
        motion.stop();
        self.last_taken_s = None;
        self.deadman_stops += 1;
        true
    }
}

/// The goal a command asks for, if its values are one: finite, flags and
/// mode this version defines, within `limits` (the part of the screening
/// that needs no clock; a bridge screens remote commands with it too).
pub fn goal_of(cmd: &MotionCommand, limits: &MotionLimits) -> Result<Goal, Rejection> {
    values_ok(cmd)?;
    match cmd.mode {
        motion_mode::HOLD => Ok(Goal::Hold),
        motion_mode::VELOCITY => {
            if cmd.v_m_s.abs() > limits.speed_m_s || cmd.omega_rad_s.abs() > limits.yaw_rate_rad_s {
                return Err(Rejection::OutOfRange);
            }
            Ok(Goal::Velocity { v_m_s: cmd.v_m_s, omega_rad_s: cmd.omega_rad_s })
        }
        motion_mode::POSE => {
            if cmd.x_m.abs().max(cmd.y_m.abs()) > MAX_GOAL_DISTANCE_M {
                return Err(Rejection::OutOfRange);
            }
            Ok(Goal::Pose { x_m: cmd.x_m, y_m: cmd.y_m, theta_rad: cmd.theta_rad })
        }
        _ => Err(Rejection::UnknownMode),
    }
}

/// Finite, and no flag this version does not define.
fn values_ok(cmd: &MotionCommand) -> Result<(), Rejection> {
    if !cmd.is_finite() {
        return Err(Rejection::NonFinite);
    }
    if cmd.flags & !command_flags::DEFINED != 0 {
        return Err(Rejection::UnknownFlags);
    }
    Ok(())
}
