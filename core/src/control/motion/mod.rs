//! Outer loops around the paper's law (docs/motion.md): from a motion goal
//! to the inner loop's inputs — α_d(t) with its two derivatives, and the yaw
//! part d of the kinematic level (η̇_r = s·(1, 1) + d·(1, −1)).
//!
//! goal → [`Reference`] (a unicycle shaped within the [`Envelope`]) →
//! tracking (Kanayama: speed and yaw rate from the errors in the robot's
//! frame) → speed loop (acceleration) → [`LeanMap`] (the lean that gives it)
//! → [`Smoother`] (α_d smooth to its second derivative) → the law.

pub mod filter;
pub mod intake;
pub mod lean;
pub mod reference;
pub mod shaper;

use balbot_model::motion::{MotionGains, MotionLimits, TimedCommand};
use balbot_model::{Goal, Model, RobotState, Scenario, WaveSample};
pub use filter::Smoother;
pub use intake::{Intake, Rejection};
pub use lean::{envelope, Envelope, LeanMap};
pub use reference::{wrap, RefPoint, Reference};
use std::collections::VecDeque;

/// Goals waiting for their plant time: room for a scenario's list and a
/// commander's look-ahead, allocated once.
pub const MIN_QUEUE_CAPACITY: usize = 64;

/// The along-track error within which the integral learns [m].
pub const INTEGRAL_BAND_M: f64 = 0.02;

/// A goal starts at the first tick within this of its start time: plant
/// times and start times reach us through different float conversions
/// (a scenario's seconds, a command's nanoseconds) [s].
pub const START_TOLERANCE_S: f64 = 1e-6;

/// Why a goal was not taken.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Refusal {
    /// Its start is before that of a goal already waiting.
    OutOfOrder,
    /// The queue is full.
    QueueFull,
}

/// What the outer loops give the law, and what they tracked.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct MotionOutput {
    /// α_d, α̇_d, α̈_d.
    pub alpha_d: WaveSample,
    /// Yaw part of η̇_r [rad/s²].
    pub yaw: f64,
    pub reference: RefPoint,
    /// Goals capped to the envelope so far.
    pub capped_commands: u32,
}

/// The reference of a period and the robot's errors from it, in the
/// robot's frame (x ahead, y to the left).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Tracking {
    pub reference: RefPoint,
    /// Along-track error [m]: the reference is ahead when positive.
    pub e_x_m: f64,
    /// Cross-track error [m].
    pub e_y_m: f64,
    /// Heading error, wrapped to (−π, π] [rad].
    pub e_theta_rad: f64,
    /// Time since the last period [s].
    pub dt_s: f64,
}

/// A goal from plant time `start_s` on.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Pending {
    start_s: f64,
    goal: Goal,
}

/// The outer loops' state. `step` is allocation-free.
#[derive(Debug, Clone, PartialEq)]
pub struct Motion {
    gains: MotionGains,
    limits: MotionLimits,
    envelope: Envelope,
    map: LeanMap,
    r_m: f64,
    b_m: f64,
    reference: Reference,
    filter: Smoother,
    /// ∫ along-track error dt [m·s].
    integral_m_s: f64,
    queue: VecDeque<Pending>,
    /// The goal as asked, and as taken (within the envelope).
    requested: Goal,
    goal: Goal,
    capped: u32,
    /// Plant time the goal in force started.
    started_s: f64,
    initialised: bool,
    t_prev_s: f64,
}

impl Motion {
    /// The scenario's outer loops, or None when it has no `[motion]` table.
    pub fn for_scenario(scenario: &Scenario) -> Option<Self> {
        let spec = scenario.spec.motion.as_ref()?;
        let model = Model::new(scenario.controller_robot);
        let map = LeanMap::new(model, scenario.row_form());
        let envelope = envelope(spec, &scenario.controller_robot, scenario.friction_mu(), &map);
        let mut motion = Self {
            gains: spec.gains,
            limits: spec.limits,
            envelope,
            map,
            r_m: scenario.controller_robot.r_m,
            b_m: scenario.controller_robot.b_m,
            reference: Reference::new(envelope, spec.gains.lean_filter_rad_s, map.nmp_time_s()),
            filter: Smoother::new(spec.gains.lean_filter_rad_s),
            integral_m_s: 0.0,
            queue: VecDeque::with_capacity(MIN_QUEUE_CAPACITY.max(spec.commands.len() + 1)),
            requested: spec.goal,
            goal: spec.goal,
            capped: 0,
            started_s: 0.0,
            initialised: false,
            t_prev_s: 0.0,
        };
        motion.goal = motion.capped(spec.goal);
        motion.load(&spec.commands);
        Some(motion)
    }

    /// Queue a scenario's command list (validated: in time order, each one goal).
    fn load(&mut self, commands: &[TimedCommand]) {
        for c in commands {
            if let Ok(goal) = c.goal() {
                // In order and within capacity by construction.
                let _ = self.schedule(goal, c.at_s);
            }
        }
    }

    /// The scenario's limits (what a command may ask).
    pub fn limits(&self) -> &MotionLimits {
        &self.limits
    }

    /// Goals waiting for their start.
    pub fn waiting(&self) -> usize {
        self.queue.len()
    }

    /// Plant time the goal in force started [s].
    pub fn started_s(&self) -> f64 {
        self.started_s
    }

    pub fn envelope(&self) -> &Envelope {
        &self.envelope
    }

    pub fn lean_map(&self) -> &LeanMap {
        &self.map
    }

    /// The goal in force.
    pub fn goal(&self) -> Goal {
        self.goal
    }

    /// Goals capped to the envelope so far.
    pub fn capped_commands(&self) -> u32 {
        self.capped
    }

    /// Take `goal` from plant time `start_s` on (now, if that has passed).
    /// Never allocates: the queue's room is reserved up front.
    pub fn schedule(&mut self, goal: Goal, start_s: f64) -> Result<(), Refusal> {
        if self.queue.back().is_some_and(|p| p.start_s > start_s) {
            return Err(Refusal::OutOfOrder);
        }
        if self.queue.len() == self.queue.capacity() {
            return Err(Refusal::QueueFull);
        }
        self.queue.push_back(Pending { start_s, goal });
        Ok(())
    }

    /// Drop waiting goals and stop where the reference gets to: the
    /// deadman's goal.
    pub fn stop(&mut self) {
        self.queue.clear();
        self.activate(Goal::Hold, self.t_prev_s);
    }

    /// Forget the loops' state: the next step starts them from the robot's
    /// pose and lean (after a gap or a restart).
    pub fn reset(&mut self) {
        self.initialised = false;
    }

    /// A goal within the envelope; speeds beyond it are capped and counted.
    fn capped(&mut self, goal: Goal) -> Goal {
        let e = self.envelope;
        let clamp = |v: f64, max: f64| v.clamp(-max, max);
        let out = match goal {
            Goal::Velocity { v_m_s, omega_rad_s } => {
                Goal::Velocity { v_m_s: clamp(v_m_s, e.speed_m_s), omega_rad_s: clamp(omega_rad_s, e.yaw_rate_rad_s) }
            }
            Goal::FigureEight { lobe_m, speed_m_s } => {
                Goal::FigureEight { lobe_m, speed_m_s: speed_m_s.min(e.speed_m_s) }
            }
            other => other,
        };
        if out != goal {
            self.capped = self.capped.saturating_add(1);
        }
        out
    }

    fn activate(&mut self, goal: Goal, t_s: f64) {
        self.started_s = t_s;
        // A repeated goal (a commander's keep-alive) goes on as it was.
        if goal != self.requested {
            self.requested = goal;
            self.goal = self.capped(goal);
            self.reference.set_goal(self.goal);
        }
    }

    /// The reference at plant time `t_s` and the robot's errors from it in
    /// its own frame: the part of a period every controller shares (the
    /// paper law's outer loops below, and the LQR baseline).
    pub fn track(&mut self, state: &RobotState, t_s: f64) -> Tracking {
        if !self.initialised {
            let q = &state.q;
            self.reference.reset(q[0], q[1], q[2]);
            self.filter.reset(state.alpha().clamp(-self.envelope.lean_rad, self.envelope.lean_rad));
            self.integral_m_s = 0.0;
            self.t_prev_s = t_s;
            self.initialised = true;
            self.reference.set_goal(self.goal);
        }
        let dt_s = (t_s - self.t_prev_s).max(0.0);
        self.t_prev_s = t_s;
        while self.queue.front().is_some_and(|p| p.start_s <= t_s + START_TOLERANCE_S) {
            if let Some(next) = self.queue.pop_front() {
                self.activate(next.goal, t_s);
            }
        }
        self.reference.step(dt_s);
        let r = self.reference.point();
        let (x, y, theta) = (state.q[0], state.q[1], state.q[2]);
        let (s, c) = theta.sin_cos();
        let (dx, dy) = (r.x_m - x, r.y_m - y);
        Tracking {
            reference: r,
            e_x_m: c * dx + s * dy,
            e_y_m: -s * dx + c * dy,
            e_theta_rad: wrap(r.theta_rad - theta),
            dt_s,
        }
    }

    pub fn gains(&self) -> &MotionGains {
        &self.gains
    }

    /// One control period at plant time `t_s`: `state` as measured, and
    /// `delta_r` = (η_1r − η_2r)/2, the law's differential reference [rad/s].
    pub fn step(&mut self, state: &RobotState, t_s: f64, delta_r: f64) -> MotionOutput {
        let Tracking { reference: r, e_x_m: e_x, e_y_m: e_y, e_theta_rad: e_theta, dt_s: dt } = self.track(state, t_s);
        let g = self.gains;

        // Kanayama: speed and yaw rate that bring the errors to zero.
        let v_c = r.v_m_s * e_theta.cos() + g.position * e_x;
        let omega_c = (r.omega_rad_s + g.heading * e_theta.sin() + g.cross_track * r.v_m_s * e_y)
            .clamp(-self.envelope.yaw_rate_rad_s, self.envelope.yaw_rate_rad_s);

        // Speed loop: the acceleration, then the lean that gives it.
        let v = self.r_m * (state.eta[0] + state.eta[1]) / 2.0;
        let accel = r.accel_ff_m_s2 + g.velocity * (v_c - v) + g.integral * self.integral_m_s;
        let lean = self.map.lean(accel);
        let cap = self.envelope.lean_rad;
        let alpha_cmd = lean.clamp(-cap, cap);
        // Anti-windup: the integral is there to learn a small steady bias
        // (an IMU's, a slope's), so it integrates only near the reference
        // (not through a push's excursion), only while the lean is not at
        // its cap, and never past what half the acceleration limit takes out.
        if lean.abs() < cap && g.integral > 0.0 && e_x.abs() < INTEGRAL_BAND_M {
            let bound = 0.5 * self.envelope.accel_m_s2 / g.integral;
            self.integral_m_s = (self.integral_m_s + e_x * dt).clamp(-bound, bound);
        }
        self.filter.step(alpha_cmd, dt);

        // Yaw: the differential wheel speed that turns at ω_c, θ̇ = r δ / b.
        let k = self.b_m / self.r_m;
        let yaw = k * r.yaw_accel_rad_s2 + g.yaw_rate * (k * omega_c - delta_r);

        MotionOutput { alpha_d: self.filter.sample(), yaw, reference: r, capped_commands: self.capped }
    }
}
