//! The reference robot: a unicycle (x, y, θ) that moves as the goal asks,
//! within the envelope. Its progress is shaped twice: first by acceleration
//! and jerk limits (braking in time to stop where a pose or a path ends),
//! then by what the balancing robot can do with such a speed — the lean
//! filter and the non-minimum-phase zero of lean → acceleration,
//! v_m = F(s)(1 − τ²s²)·v_shaped. The robot, fed the shaped acceleration's
//! lean through the same filter, moves exactly so in the linear model; the
//! outer loops' feedback then only has to correct disturbances (two degrees
//! of freedom). A goal change continues from where the reference is, so
//! every reference is continuous.

use super::filter::Smoother;
use super::lean::Envelope;
use super::shaper::Shaper;
use balbot_model::Goal;
use std::f64::consts::{FRAC_PI_4, TAU};

/// Below these a pose phase counts as reached [m], [rad]; a filter as at rest.
const ARRIVED_M: f64 = 1e-4;
const ARRIVED_RAD: f64 = 1e-4;
const SETTLED: f64 = 1e-5;
/// Share of the acceleration limit a braking curve uses: the jerk-limited
/// shaper follows it with room to spare, so it stops on the mark.
const BRAKING_SHARE: f64 = 0.5;

/// Where the reference robot is and how it moves.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct RefPoint {
    pub x_m: f64,
    pub y_m: f64,
    pub theta_rad: f64,
    /// Speed the robot can follow, v_m [m/s].
    pub v_m_s: f64,
    pub omega_rad_s: f64,
    /// Shaped acceleration [m/s²]: the lean feed-forward.
    pub accel_ff_m_s2: f64,
    pub yaw_accel_rad_s2: f64,
}

/// Progress along the reference: the shaped speed, and the speed a
/// balancing robot makes of it.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Progress {
    shaper: Shaper,
    filter: Smoother,
    /// τ² of the non-minimum-phase zero [s²].
    tau2_s2: f64,
}

impl Progress {
    fn step(&mut self, target_m_s: f64, dt_s: f64) {
        self.shaper.step(target_m_s, dt_s);
        self.filter.step(self.shaper.value, dt_s);
    }

    /// v_m = F v − τ² F v̈ [m/s].
    fn speed(&self) -> f64 {
        let s = self.filter.sample();
        s.value - self.tau2_s2 * s.d2
    }

    /// dv_m/dt [m/s²].
    fn accel(&self) -> f64 {
        self.filter.sample().d1 - self.tau2_s2 * self.filter.jerk(self.shaper.value)
    }

    fn shaped_speed(&self) -> f64 {
        self.shaper.value
    }

    /// The shaped speed is zero and the robot's has come to rest.
    fn at_rest(&self) -> bool {
        self.shaper.value == 0.0 && self.filter.settled(0.0, SETTLED)
    }
}

#[derive(Debug, Clone, Copy, PartialEq)]
enum PosePhase {
    Face,
    Drive,
    Turn,
    Done,
}

/// A straight segment: where it starts, its heading, how far the shaped
/// and the followable progress have come along it [m].
#[derive(Debug, Clone, Copy, PartialEq, Default)]
struct Segment {
    start: [f64; 2],
    heading_rad: f64,
    shaped_m: f64,
    model_m: f64,
}

#[derive(Debug, Clone, Copy, PartialEq)]
enum Mode {
    Velocity { v_m_s: f64, omega_rad_s: f64 },
    Pose { mark: [f64; 2], theta_rad: f64, phase: PosePhase, segment: Segment },
    Figure(Figure),
}

/// A lemniscate of Gerono, p(u) = a (sin u, sin u cos u), rotated so that
/// it leaves its start along the robot's heading; u runs 0 → 2π once.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Figure {
    lobe_m: f64,
    speed_m_s: f64,
    origin: [f64; 2],
    /// Rotation of the curve: the start heading minus the curve's own 45°.
    rotation_rad: f64,
    /// Parameter of the shaped progress and of the followable one.
    u_shaped: f64,
    u_model: f64,
}

impl Figure {
    /// p(u) and its first three derivatives in the curve's frame.
    fn derivatives(&self, u: f64) -> [[f64; 2]; 4] {
        let a = self.lobe_m;
        let (s, c) = u.sin_cos();
        let (s2, c2) = (2.0 * u).sin_cos();
        [[a * s, a * s2 / 2.0], [a * c, a * c2], [-a * s, -2.0 * a * s2], [-a * c, -4.0 * a * c2]]
    }

    fn rotate(&self, p: [f64; 2]) -> [f64; 2] {
        let (s, c) = self.rotation_rad.sin_cos();
        [c * p[0] - s * p[1], s * p[0] + c * p[1]]
    }

    /// |p'(u)|: never zero on a Gerono lemniscate (cos u and cos 2u have no common zero).
    fn speed_per_u(&self, u: f64) -> f64 {
        let d = self.derivatives(u)[1];
        d[0].hypot(d[1])
    }

    /// Curvature κ(u) and dκ/du [1/m, 1/m per unit u].
    fn curvature(&self, u: f64) -> (f64, f64) {
        let [_, d1, d2, d3] = self.derivatives(u);
        let n2 = d1[0] * d1[0] + d1[1] * d1[1];
        let cross = d1[0] * d2[1] - d1[1] * d2[0];
        let kappa = cross / n2.powf(1.5);
        let dcross = d1[0] * d3[1] - d1[1] * d3[0];
        let dn2 = 2.0 * (d1[0] * d2[0] + d1[1] * d2[1]);
        let dkappa = dcross / n2.powf(1.5) - 1.5 * cross * dn2 / n2.powf(2.5);
        (kappa, dkappa)
    }
}

/// The reference robot.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Reference {
    point: RefPoint,
    progress: Progress,
    yaw: Shaper,
    mode: Mode,
    envelope: Envelope,
}

pub use balbot_model::motion::wrap_angle as wrap;

/// A speed toward a mark `remaining` away that still stops on it with `brake` deceleration.
fn braking(remaining: f64, top: f64, brake: f64) -> f64 {
    remaining.signum() * top.min((2.0 * brake * remaining.abs()).sqrt())
}

impl Reference {
    /// Within `envelope`; `filter_rad_s` and `tau_s` are the lean filter's
    /// corner and the time of the non-minimum-phase zero.
    pub fn new(envelope: Envelope, filter_rad_s: f64, tau_s: f64) -> Self {
        let e = envelope;
        Self {
            point: RefPoint::default(),
            progress: Progress {
                shaper: Self::speed_shaper(&e),
                filter: Smoother::new(filter_rad_s),
                tau2_s2: tau_s * tau_s,
            },
            yaw: Self::yaw_shaper(&e),
            mode: Mode::Velocity { v_m_s: 0.0, omega_rad_s: 0.0 },
            envelope,
        }
    }

    fn speed_shaper(e: &Envelope) -> Shaper {
        Shaper::new(e.speed_m_s, e.accel_m_s2, e.jerk_m_s3)
    }

    /// Yaw jerk: reach the yaw acceleration limit in 0.1 s.
    fn yaw_shaper(e: &Envelope) -> Shaper {
        Shaper::new(e.yaw_rate_rad_s, e.yaw_accel_rad_s2, 10.0 * e.yaw_accel_rad_s2)
    }

    /// Stand still at a pose (the robot's, when the loops start).
    pub fn reset(&mut self, x_m: f64, y_m: f64, theta_rad: f64) {
        let mut filter = self.progress.filter;
        filter.reset(0.0);
        self.progress = Progress { shaper: Self::speed_shaper(&self.envelope), filter, ..self.progress };
        self.yaw = Self::yaw_shaper(&self.envelope);
        self.mode = Mode::Velocity { v_m_s: 0.0, omega_rad_s: 0.0 };
        self.point = RefPoint { x_m, y_m, theta_rad, ..RefPoint::default() };
    }

    pub fn point(&self) -> RefPoint {
        self.point
    }

    /// The goal the reference moves toward, from where it is now.
    pub fn set_goal(&mut self, goal: Goal) {
        self.mode = match goal {
            Goal::Hold => Mode::Velocity { v_m_s: 0.0, omega_rad_s: 0.0 },
            Goal::Velocity { v_m_s, omega_rad_s } => Mode::Velocity { v_m_s, omega_rad_s },
            Goal::Pose { x_m, y_m, theta_rad } => {
                Mode::Pose { mark: [x_m, y_m], theta_rad, phase: PosePhase::Face, segment: Segment::default() }
            }
            Goal::FigureEight { lobe_m, speed_m_s } => Mode::Figure(Figure {
                lobe_m,
                speed_m_s,
                origin: [self.point.x_m, self.point.y_m],
                rotation_rad: self.point.theta_rad - FRAC_PI_4,
                u_shaped: 0.0,
                u_model: 0.0,
            }),
        };
    }

    /// Advance `dt_s`.
    pub fn step(&mut self, dt_s: f64) {
        if dt_s <= 0.0 {
            return;
        }
        match self.mode {
            Mode::Velocity { v_m_s, omega_rad_s } => self.drive(v_m_s, omega_rad_s, dt_s),
            Mode::Pose { mark, theta_rad, phase, segment } => self.pose(mark, theta_rad, phase, segment, dt_s),
            Mode::Figure(figure) => self.figure(figure, dt_s),
        }
    }

    /// Shape (v, ω) toward a target and move the unicycle.
    fn drive(&mut self, v_m_s: f64, omega_rad_s: f64, dt_s: f64) {
        self.progress.step(v_m_s, dt_s);
        self.yaw.step(omega_rad_s, dt_s);
        let v = self.progress.speed();
        let p = &mut self.point;
        let theta_mid = p.theta_rad + 0.5 * self.yaw.value * dt_s;
        p.x_m += v * theta_mid.cos() * dt_s;
        p.y_m += v * theta_mid.sin() * dt_s;
        p.theta_rad += self.yaw.value * dt_s;
        self.set_speeds();
    }

    fn set_speeds(&mut self) {
        let p = &mut self.point;
        p.v_m_s = self.progress.speed();
        p.omega_rad_s = self.yaw.value;
        p.accel_ff_m_s2 = self.progress.shaper.rate;
        p.yaw_accel_rad_s2 = self.yaw.rate;
    }

    /// Turn to face the mark, drive to it, turn to θ; then hold.
    fn pose(&mut self, mark: [f64; 2], theta_rad: f64, phase: PosePhase, mut seg: Segment, dt_s: f64) {
        let e = self.envelope;
        let next = match phase {
            PosePhase::Face => {
                let (dx, dy) = (mark[0] - self.point.x_m, mark[1] - self.point.y_m);
                if dx.hypot(dy) < ARRIVED_M {
                    PosePhase::Turn
                } else {
                    let heading = dy.atan2(dx);
                    if self.turn_toward(wrap(heading - self.point.theta_rad), dt_s) {
                        seg = Segment { start: [self.point.x_m, self.point.y_m], heading_rad: heading, ..seg };
                        PosePhase::Drive
                    } else {
                        PosePhase::Face
                    }
                }
            }
            PosePhase::Drive => {
                let length = (mark[0] - seg.start[0]).hypot(mark[1] - seg.start[1]);
                let remaining = length - seg.shaped_m;
                self.progress.step(braking(remaining, e.speed_m_s, BRAKING_SHARE * e.accel_m_s2), dt_s);
                seg.shaped_m += self.progress.shaped_speed() * dt_s;
                if (length - seg.shaped_m) * remaining <= 0.0 {
                    // On the mark: what is left over is less than a step.
                    seg.shaped_m = length;
                    self.progress.shaper = Self::speed_shaper(&e);
                }
                seg.model_m += self.progress.speed() * dt_s;
                self.yaw.step(0.0, dt_s);
                let (s, c) = seg.heading_rad.sin_cos();
                self.point.x_m = seg.start[0] + c * seg.model_m;
                self.point.y_m = seg.start[1] + s * seg.model_m;
                self.set_speeds();
                if seg.shaped_m == length && self.progress.at_rest() {
                    self.point.x_m = mark[0];
                    self.point.y_m = mark[1];
                    PosePhase::Turn
                } else {
                    PosePhase::Drive
                }
            }
            PosePhase::Turn => {
                if self.turn_toward(wrap(theta_rad - self.point.theta_rad), dt_s) {
                    PosePhase::Done
                } else {
                    PosePhase::Turn
                }
            }
            PosePhase::Done => {
                self.drive(0.0, 0.0, dt_s);
                PosePhase::Done
            }
        };
        if let Mode::Pose { phase, segment, .. } = &mut self.mode {
            *phase = next;
            *segment = seg;
        }
    }

    /// Rotate in place by `off` [rad], braking to stop on it; true once
    /// there and the forward motion has come to rest.
    fn turn_toward(&mut self, off: f64, dt_s: f64) -> bool {
        let e = self.envelope;
        self.progress.step(0.0, dt_s);
        self.yaw.step(braking(off, e.yaw_rate_rad_s, BRAKING_SHARE * e.yaw_accel_rad_s2), dt_s);
        let turned = self.yaw.value * dt_s;
        let landed = turned * off > 0.0 && turned.abs() >= off.abs();
        if landed {
            // Would turn past the mark: land on it.
            self.point.theta_rad += off;
            self.yaw = Self::yaw_shaper(&e);
        } else {
            self.point.theta_rad += turned;
        }
        self.set_speeds();
        (landed || (off.abs() < ARRIVED_RAD && self.yaw.value == 0.0)) && self.progress.at_rest()
    }

    /// Once round the figure at its speed, braking to stop where it began; then hold.
    fn figure(&mut self, mut f: Figure, dt_s: f64) {
        let e = self.envelope;
        let remaining_m = (TAU - f.u_shaped).max(0.0) * f.speed_per_u(f.u_shaped);
        self.progress.step(braking(remaining_m, f.speed_m_s.min(e.speed_m_s), BRAKING_SHARE * e.accel_m_s2), dt_s);
        f.u_shaped += self.progress.shaped_speed().max(0.0) / f.speed_per_u(f.u_shaped) * dt_s;
        if f.u_shaped >= TAU {
            f.u_shaped = TAU;
            self.progress.shaper = Self::speed_shaper(&e);
        }
        let v = self.progress.speed();
        f.u_model += v / f.speed_per_u(f.u_model) * dt_s;
        self.place_on(&f, v);
        if f.u_shaped == TAU && self.progress.at_rest() {
            self.mode = Mode::Velocity { v_m_s: 0.0, omega_rad_s: 0.0 };
            self.yaw = Self::yaw_shaper(&e);
            self.set_speeds();
        } else {
            self.mode = Mode::Figure(f);
        }
    }

    /// The reference point at the figure's followable `u`, moving at `v`.
    fn place_on(&mut self, f: &Figure, v: f64) {
        let u = f.u_model;
        let [p, d1, _, _] = f.derivatives(u);
        let p = f.rotate(p);
        let d1 = f.rotate(d1);
        let (kappa, dkappa_du) = f.curvature(u);
        let u_dot = v / f.speed_per_u(u);
        let accel = self.progress.accel();
        let heading = d1[1].atan2(d1[0]);
        let pt = &mut self.point;
        // Keep θ continuous (the robot's θ counts whole turns).
        pt.theta_rad += wrap(heading - pt.theta_rad);
        pt.x_m = f.origin[0] + p[0];
        pt.y_m = f.origin[1] + p[1];
        pt.v_m_s = v;
        pt.omega_rad_s = kappa * v;
        pt.accel_ff_m_s2 = self.progress.shaper.rate;
        pt.yaw_accel_rad_s2 = kappa * accel + dkappa_du * u_dot * v;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn envelope() -> Envelope {
        Envelope {
            speed_m_s: 0.4,
            accel_m_s2: 0.5,
            jerk_m_s3: 2.0,
            yaw_rate_rad_s: 2.0,
            yaw_accel_rad_s2: 3.0,
            lean_rad: 0.1,
        }
    }

    fn run(r: &mut Reference, seconds: f64) {
        for _ in 0..(seconds / 1e-3) as usize {
            r.step(1e-3);
        }
    }

    #[test]
    fn a_pose_is_reached_by_turning_driving_and_turning() {
        let mut r = Reference::new(envelope(), 10.0, 0.1);
        r.reset(0.0, 0.0, 0.0);
        r.set_goal(Goal::Pose { x_m: 0.0, y_m: 1.0, theta_rad: std::f64::consts::PI });
        run(&mut r, 15.0);
        let p = r.point();
        assert!(p.x_m.abs() < 1e-3 && (p.y_m - 1.0).abs() < 1e-3, "{p:?}");
        assert!(wrap(p.theta_rad - std::f64::consts::PI).abs() < 1e-3, "{p:?}");
        assert!(p.v_m_s.abs() < 1e-9 && p.omega_rad_s.abs() < 1e-9, "at rest: {p:?}");
    }

    #[test]
    fn a_figure_eight_returns_to_its_start_and_bends_both_ways() {
        let mut r = Reference::new(envelope(), 10.0, 0.1);
        r.reset(0.5, -0.2, 0.3);
        r.set_goal(Goal::FigureEight { lobe_m: 1.0, speed_m_s: 0.2 });
        let (mut left, mut right, mut max_x) = (0.0f64, 0.0f64, 0.0f64);
        for _ in 0..60_000 {
            r.step(1e-3);
            let p = r.point();
            left = left.max(p.omega_rad_s);
            right = right.min(p.omega_rad_s);
            max_x = max_x.max(((p.x_m - 0.5).powi(2) + (p.y_m + 0.2).powi(2)).sqrt());
        }
        let p = r.point();
        // Within the model progress's residue (it settles like the smoother).
        assert!((p.x_m - 0.5).hypot(p.y_m + 0.2) < 1e-4, "back at the start: {p:?}");
        assert!(wrap(p.theta_rad - 0.3).abs() < 1e-6, "facing as it started");
        // The lobes' tightest bends have κ = 4.79/a (numerically, from
        // p(u)): ω = 4.79 v/a there, one lobe to the left, one to the right.
        assert!((left - 4.79 * 0.2).abs() < 0.01 && (right + 4.79 * 0.2).abs() < 0.01, "{left} {right}");
        assert!((max_x - 1.0).abs() < 0.01, "a lobe reaches 1 m out: {max_x}");
    }

    /// The figure's ω̇ is the derivative of its ω, and its ω that of its θ.
    #[test]
    fn figure_rates_are_consistent() {
        let mut r = Reference::new(envelope(), 10.0, 0.1);
        r.reset(0.0, 0.0, 0.0);
        r.set_goal(Goal::FigureEight { lobe_m: 1.0, speed_m_s: 0.2 });
        let dt = 1e-3;
        run(&mut r, 3.0);
        let mut last = r.point();
        for _ in 0..5000 {
            r.step(dt);
            let p = r.point();
            assert!(((p.theta_rad - last.theta_rad) / dt - p.omega_rad_s).abs() < 2e-3);
            assert!(((p.omega_rad_s - last.omega_rad_s) / dt - p.yaw_accel_rad_s2).abs() < 2e-3);
            last = p;
        }
    }

    #[test]
    fn velocity_then_hold_stops_with_continuous_speed() {
        let mut r = Reference::new(envelope(), 10.0, 0.1);
        r.reset(0.0, 0.0, 0.0);
        r.set_goal(Goal::Velocity { v_m_s: 0.3, omega_rad_s: 0.0 });
        run(&mut r, 3.0);
        assert!((r.point().v_m_s - 0.3).abs() < 1e-9);
        r.set_goal(Goal::Hold);
        let mut last = r.point().v_m_s;
        for _ in 0..5000 {
            r.step(1e-3);
            let p = r.point();
            assert!(p.accel_ff_m_s2.abs() <= 0.5 + 1e-12, "accel-limited: {p:?}");
            assert!((p.v_m_s - last).abs() < 2e-3, "continuous: {p:?}");
            last = p.v_m_s;
        }
        assert!(r.point().v_m_s.abs() < 1e-9);
    }
}
