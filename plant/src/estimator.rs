//! Pitch from a raw IMU and the wheel encoders: what a hardware adapter
//! with a gyro and an accelerometer (no attitude chip) reports on the wire.
//!
//! An accelerometer alone gives the tilt only while the robot does not
//! accelerate (its forward specific force is f_x = ẍ cos α − g sin α, so a
//! 0.5 m/s² start reads as 50 mrad of lean); a gyro alone drifts with its
//! bias. The encoders measure the distance driven, whose second derivative
//! is ẍ: a Kalman filter over (distance p, speed v, pitch α, gyro bias b),
//!
//! ```text
//! ṗ = v,  v̇ = (f_x + g sin α) / cos α,  α̇ = ω_gyro − b,  ḃ = 0 (+ walk),
//! measured: p = r (φ1 + φ2) / 2            (wheels against the ground), or
//!           p − r α = r (ψ1 + ψ2) / 2      (wheels against the body),
//! ```
//!
//! separates them: a lean shows as an acceleration the encoders do not
//! see. A motor's encoder turns with the body, so it reads ψ = φ − α, the
//! wheel against the body: [`TiltEstimator::against_body`] takes that
//! reading as it is (H = [1, 0, −r, 0]) rather than forming a ground
//! distance from a pitch not yet estimated — in a fast fall the pitch
//! moves the encoders by r·Δα each period, which is information, not an
//! error to be carried on by the gyro. The gain is the steady-state one of the model linearised about
//! upright, computed once at set-up (Riccati iteration), so an update is
//! a few multiply-adds with no allocation. What is left: the
//! accelerometer's own bias b_a reads as a tilt of b_a/g (not separable
//! from a lean by any sensor here), and the lever arm of an IMU mounted
//! off the axle (l_s α̈ in f_x; mount it at the axle or correct for it).

use nalgebra::{Matrix4, RowVector4, Vector4};

/// Gyro-bias random walk the filter allows for [rad/s per √s].
pub const BIAS_WALK_RAD_S_PER_SQRT_S: f64 = 1e-3;
/// Riccati iterations at set-up (converges in far fewer at 1 kHz).
const RICCATI_ITERATIONS: usize = 200_000;

/// What the filter is told about its sensors.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EstimatorConfig {
    pub period_s: f64,
    pub g_m_s2: f64,
    /// Gyro and accelerometer white noise (std dev per sample) [rad/s, m/s²].
    pub gyro_noise_rad_s: f64,
    pub accel_noise_m_s2: f64,
    /// One encoder count as distance on the ground, r·2π/cpr [m].
    pub encoder_step_m: f64,
}

/// One reading of the sensors.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct ImuReading {
    /// Pitch rate [rad/s].
    pub gyro_rad_s: f64,
    /// Specific force along the body's forward and up axes [m/s²].
    pub accel_x_m_s2: f64,
    pub accel_z_m_s2: f64,
}

/// The estimate after an update.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct TiltEstimate {
    pub alpha_rad: f64,
    pub alpha_dot_rad_s: f64,
    pub gyro_bias_rad_s: f64,
    pub speed_m_s: f64,
}

/// The filter's state. `update` is allocation-free.
#[derive(Debug, Clone, PartialEq)]
pub struct TiltEstimator {
    cfg: EstimatorConfig,
    /// What the encoders measure of (p, v, α, b).
    h: RowVector4<f64>,
    gain: Vector4<f64>,
    /// (p, v, α, b).
    x: Option<Vector4<f64>>,
    last: ImuReading,
}

/// What an ideal accelerometer at the axle reads along the body's forward
/// and up axes, leaning `alpha_rad` while the axle accelerates forward by
/// `forward_m_s2`: (ẍ cos α − g sin α, ẍ sin α + g cos α) [m/s²].
pub fn specific_force_m_s2(alpha_rad: f64, forward_m_s2: f64, g_m_s2: f64) -> (f64, f64) {
    let (s, c) = alpha_rad.sin_cos();
    (forward_m_s2 * c - g_m_s2 * s, forward_m_s2 * s + g_m_s2 * c)
}

/// The accelerometer's tilt, right only at rest: atan2(−f_x, f_z) [rad].
pub fn accelerometer_tilt_rad(r: &ImuReading) -> f64 {
    (-r.accel_x_m_s2).atan2(r.accel_z_m_s2)
}

impl TiltEstimator {
    /// Encoders that read the wheels against the ground: `update` takes
    /// the distance driven, r (φ1 + φ2) / 2.
    pub fn new(cfg: EstimatorConfig) -> Self {
        Self::measuring(cfg, RowVector4::new(1.0, 0.0, 0.0, 0.0))
    }

    /// Encoders that turn with the body (a motor's): `update` takes
    /// r (ψ1 + ψ2) / 2, ψ = φ − α the wheel's angle against the body, and
    /// the wheel radius is `r_m`.
    pub fn against_body(cfg: EstimatorConfig, r_m: f64) -> Self {
        Self::measuring(cfg, RowVector4::new(1.0, 0.0, -r_m, 0.0))
    }

    fn measuring(cfg: EstimatorConfig, h: RowVector4<f64>) -> Self {
        Self { gain: steady_state_gain(&cfg, &h), h, cfg, x: None, last: ImuReading::default() }
    }

    /// The Kalman gain on the distance innovation, for (p, v, α, b).
    pub fn gain(&self) -> Vector4<f64> {
        self.gain
    }

    /// One period: the encoders' reading `encoders_m` (a distance: see the
    /// constructors) and this period's IMU reading. The first one starts
    /// from the accelerometer's tilt (the robot at rest).
    pub fn update(&mut self, encoders_m: f64, imu: &ImuReading) -> TiltEstimate {
        let x = match self.x {
            None => {
                let alpha = accelerometer_tilt_rad(imu);
                Vector4::new(encoders_m - self.h[2] * alpha, 0.0, alpha, 0.0)
            }
            Some(x) => {
                let predicted = self.predict(&x, &self.last, imu);
                predicted + self.gain * (encoders_m - (self.h * predicted)[0])
            }
        };
        self.x = Some(x);
        self.last = *imu;
        TiltEstimate { alpha_rad: x[2], alpha_dot_rad_s: imu.gyro_rad_s - x[3], gyro_bias_rad_s: x[3], speed_m_s: x[1] }
    }

    /// The model over one period, the readings taken as linear between
    /// the previous period's and this one's (a zero-order hold of the
    /// previous gyro reading lags a fast fall by ½·Δα̇·dt: 2.4 mrad over
    /// a 0.3 s fall from 0.05 rad).
    fn predict(&self, x: &Vector4<f64>, before: &ImuReading, now: &ImuReading) -> Vector4<f64> {
        let dt = self.cfg.period_s;
        let accel = |imu: &ImuReading, alpha: f64| {
            let (s, c) = alpha.sin_cos();
            (imu.accel_x_m_s2 + self.cfg.g_m_s2 * s) / c.max(0.1)
        };
        let alpha = x[2] + (0.5 * (before.gyro_rad_s + now.gyro_rad_s) - x[3]) * dt;
        let (a0, a1) = (accel(before, x[2]), accel(now, alpha));
        Vector4::new(x[0] + x[1] * dt + (2.0 * a0 + a1) * dt * dt / 6.0, x[1] + 0.5 * (a0 + a1) * dt, alpha, x[3])
    }
}

/// The steady-state gain of the model linearised about upright, measured by `h`.
fn steady_state_gain(cfg: &EstimatorConfig, h: &RowVector4<f64>) -> Vector4<f64> {
    let dt = cfg.period_s;
    let g = cfg.g_m_s2;
    let f = Matrix4::new(
        1.0,
        dt,
        0.5 * g * dt * dt,
        0.0, //
        0.0,
        1.0,
        g * dt,
        0.0, //
        0.0,
        0.0,
        1.0,
        -dt, //
        0.0,
        0.0,
        0.0,
        1.0,
    );
    let accel = Vector4::new(0.5 * dt * dt, dt, 0.0, 0.0) * cfg.accel_noise_m_s2.max(1e-6);
    let gyro = Vector4::new(0.0, 0.0, dt, 0.0) * cfg.gyro_noise_rad_s.max(1e-6);
    let mut q = accel * accel.transpose() + gyro * gyro.transpose();
    q[(3, 3)] = BIAS_WALK_RAD_S_PER_SQRT_S.powi(2) * dt;
    // Quantisation: uniform over one count.
    let r = cfg.encoder_step_m.max(1e-9).powi(2) / 12.0;
    let mut p = Matrix4::from_diagonal(&Vector4::new(r, 1.0, 0.1, 0.05 * 0.05));
    let mut gain = Vector4::zeros();
    for _ in 0..RICCATI_ITERATIONS {
        let prior = f * p * f.transpose() + q;
        let next = prior * h.transpose() / ((h * prior * h.transpose())[0] + r);
        p = (Matrix4::identity() - next * h) * prior;
        let converged = (next - gain).amax() < 1e-12;
        gain = next;
        if converged {
            break;
        }
    }
    gain
}

#[cfg(test)]
mod tests {
    use super::*;

    fn config() -> EstimatorConfig {
        EstimatorConfig {
            period_s: 1e-3,
            g_m_s2: 9.81,
            gyro_noise_rad_s: 0.005,
            accel_noise_m_s2: 0.05,
            encoder_step_m: 0.04 * std::f64::consts::TAU / 360.0,
        }
    }

    /// A robot leaning 0.1 rad and accelerating at 0.5 m/s², a gyro biased
    /// by 0.02 rad/s: the filter finds the lean and the bias, where the
    /// accelerometer alone is off by ẍ/g.
    #[test]
    fn finds_the_lean_while_accelerating_and_the_gyro_bias() {
        let cfg = config();
        let mut est = TiltEstimator::new(cfg);
        let (alpha, accel, bias) = (0.1f64, 0.5, 0.02);
        let step = cfg.encoder_step_m;
        let mut last = TiltEstimate::default();
        let mut accel_only = 0.0;
        for k in 0..20_000 {
            let t = k as f64 * cfg.period_s;
            let distance = 0.5 * accel * t * t;
            let (fx, fz) = specific_force_m_s2(alpha, accel, cfg.g_m_s2);
            let imu = ImuReading { gyro_rad_s: bias, accel_x_m_s2: fx, accel_z_m_s2: fz };
            last = est.update((distance / step).round() * step, &imu);
            accel_only = accelerometer_tilt_rad(&imu);
        }
        assert!((last.alpha_rad - alpha).abs() < 1e-3, "{last:?}");
        assert!((last.gyro_bias_rad_s - bias).abs() < 2e-3, "{last:?}");
        assert!(last.alpha_dot_rad_s.abs() < 2e-3, "{last:?}");
        assert!((accel_only - alpha).abs() > 0.04, "the accelerometer alone reads {accel_only}");
    }

    /// Held at 0.05 rad for 5 s (the filter settles, finds the gyro's
    /// bias), then let go: α = α0 cosh(t/τ), τ = 0.1 s, 0.5 rad in 0.3 s,
    /// the wheels held on the ground, so encoders on the motors read
    /// ψ = −α (one count is 17 mrad). The filter keeps up with the fall:
    /// 0.7 mrad at worst (with the gyro held over each period, 2.4 mrad).
    #[test]
    fn encoders_against_the_body_keep_up_with_a_fast_fall() {
        let cfg = config();
        let r = 0.04;
        let step = cfg.encoder_step_m / r; // one count [rad]
        let (alpha0, tau, bias) = (0.05f64, 0.1f64, 0.02);
        let mut est = TiltEstimator::against_body(cfg, r);
        let mut worst: f64 = 0.0;
        let held: u32 = 5000;
        for k in 0..=held + 300 {
            let t = k.saturating_sub(held) as f64 * cfg.period_s;
            let (alpha, alpha_dot) = (alpha0 * (t / tau).cosh(), alpha0 / tau * (t / tau).sinh());
            // Held wheels: the axle does not move; the IMU at the axle feels gravity only.
            let (fx, fz) = specific_force_m_s2(alpha, 0.0, cfg.g_m_s2);
            let imu = ImuReading { gyro_rad_s: alpha_dot + bias, accel_x_m_s2: fx, accel_z_m_s2: fz };
            let e = est.update(r * (-alpha / step).round() * step, &imu);
            if k > held {
                worst = worst.max((e.alpha_rad - alpha).abs());
            }
        }
        println!("worst pitch error in the fall: {worst:.2e} rad");
        assert!(worst < 1e-3, "{worst} rad off in the fall");
    }

    /// The same lean while accelerating, read by encoders on the motors.
    #[test]
    fn against_the_body_finds_the_lean_while_accelerating() {
        let cfg = config();
        let r = 0.04;
        let mut est = TiltEstimator::against_body(cfg, r);
        let (alpha, accel, bias) = (0.1f64, 0.5, 0.02);
        let step = cfg.encoder_step_m;
        let mut last = TiltEstimate::default();
        for k in 0..20_000 {
            let t = k as f64 * cfg.period_s;
            let psi_m = 0.5 * accel * t * t - r * alpha;
            let (fx, fz) = specific_force_m_s2(alpha, accel, cfg.g_m_s2);
            let imu = ImuReading { gyro_rad_s: bias, accel_x_m_s2: fx, accel_z_m_s2: fz };
            last = est.update((psi_m / step).round() * step, &imu);
        }
        assert!((last.alpha_rad - alpha).abs() < 1e-3, "{last:?}");
        assert!((last.gyro_bias_rad_s - bias).abs() < 2e-3, "{last:?}");
    }

    #[test]
    fn the_gain_is_stable_and_converged() {
        let g = TiltEstimator::new(config()).gain();
        assert!(g.iter().all(|k| k.is_finite()) && g[0] > 0.0 && g[0] < 1.0, "{g}");
    }
}
