//! How well the outer loops held, drove and turned: the summary keys of a
//! run with a `[motion]` table, tallied in one pass over the rows.

use balbot_files::TrajectoryRow;
use balbot_model::{motion::wrap_angle, Push};

/// Rows before this are the start-up transient, not a position error [s].
pub const POSITION_GRACE_S: f64 = 2.0;
/// A push and this long after it are the push's excursion, not a
/// position error [s].
pub const PUSH_SETTLE_S: f64 = 5.0;
/// Back from a push: within this of the reference for good [m].
pub const PUSH_RETURN_M: f64 = 0.05;
/// A speed reference steady this long has settled: its error counts [s].
pub const SPEED_SETTLE_S: f64 = 2.0;
/// The speed reference has changed when it moves by more than this [m/s].
const SPEED_STEADY_M_S: f64 = 1e-9;
/// The speed error is judged low-passed with this time constant: the
/// millisecond wheel chatter of a quantised encoder (±0.02 m/s on the
/// NXTway-GS) is the inner loop's noise, not a speed the robot drives [s].
pub const SPEED_FILTER_S: f64 = 0.05;

/// Running tallies of the motion keys.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct MotionTally {
    push: Option<Push>,
    fall_limit_rad: f64,
    /// Time of the first row beyond the fall limit [s].
    pub time_to_fall_s: Option<f64>,
    pub max_position_error_m: Option<f64>,
    pub max_push_excursion_m: Option<f64>,
    /// From the push's end to the last time it was beyond `return_m` of the reference [s].
    pub push_recovery_s: Option<f64>,
    return_m: f64,
    pub final_heading_error_rad: Option<f64>,
    pub max_speed_error_m_s: Option<f64>,
    pub capped_commands: Option<u32>,
    last_v_ref: Option<f64>,
    steady_since_s: f64,
    /// Low-passed v − v_ref, and the time of its last row.
    speed_error: Option<(f64, f64)>,
}

fn max_into(slot: &mut Option<f64>, v: f64) {
    *slot = Some(slot.map_or(v, |m| m.max(v)));
}

impl MotionTally {
    /// Tallies for a run with `push`; back from the push means within `return_m`.
    pub fn new(push: Option<Push>, fall_limit_rad: f64, return_m: f64) -> Self {
        Self { push, fall_limit_rad, return_m, ..Self::default() }
    }

    pub fn add(&mut self, x: &TrajectoryRow) {
        if self.time_to_fall_s.is_none() && x.alpha.abs() > self.fall_limit_rad {
            self.time_to_fall_s = Some(x.t);
        }
        let (Some(x_ref), Some(y_ref), Some(theta_ref), Some(v_ref)) = (x.x_ref, x.y_ref, x.theta_ref, x.v_ref) else {
            return;
        };
        let distance = (x.x - x_ref).hypot(x.y - y_ref);
        if let Some(p) = self.push.filter(|p| p.covers(x.t, PUSH_SETTLE_S)) {
            max_into(&mut self.max_push_excursion_m, distance);
            let since_end = (x.t - p.at_s - p.duration_s).max(0.0);
            if distance > self.return_m || self.push_recovery_s.is_none() {
                self.push_recovery_s = Some(if distance > self.return_m { since_end } else { 0.0 });
            }
        } else if x.t >= POSITION_GRACE_S {
            max_into(&mut self.max_position_error_m, distance);
        }
        if self.last_v_ref.is_none_or(|last| (v_ref - last).abs() > SPEED_STEADY_M_S) {
            self.steady_since_s = x.t;
        }
        self.last_v_ref = Some(v_ref);
        let error = x.v - v_ref;
        let filtered = match self.speed_error {
            Some((e, t)) => e + (error - e) * ((x.t - t) / SPEED_FILTER_S).min(1.0),
            None => error,
        };
        self.speed_error = Some((filtered, x.t));
        let pushed = self.push.is_some_and(|p| p.covers(x.t, PUSH_SETTLE_S));
        if x.t - self.steady_since_s >= SPEED_SETTLE_S && !pushed {
            max_into(&mut self.max_speed_error_m_s, filtered.abs());
        }
        self.final_heading_error_rad = Some(wrap_angle(theta_ref - x.theta).abs());
        self.capped_commands = x.capped_commands;
    }

    pub fn fell(&self) -> bool {
        self.time_to_fall_s.is_some()
    }
}
