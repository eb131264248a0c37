//! What the robot's sensors report: wheel angles quantised by the encoders
//! (speeds from the difference of quantised angles over a window, as an
//! adapter computes them), pitch and pitch rate from an IMU with white noise
//! and bias — either as a pitch estimate, or raw (gyro and accelerometer)
//! through the [`TiltEstimator`] an adapter would run. Seeded: the same
//! scenario gives the same readings. Fixed-size buffers: no heap after
//! construction.

use balbot_model::params::MAX_DELAY_PERIODS;
use balbot_model::state::q_index;
use balbot_model::{RobotState, SensorModel};
use balbot_plant::estimator::{specific_force_m_s2, EstimatorConfig, ImuReading, TiltEstimator};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal};

#[derive(Debug, Clone)]
pub struct Sensors {
    model: Option<SensorModel>,
    rng: ChaCha8Rng,
    /// Quantised wheel angles of the last `window` readings [rad] (ring).
    history: [[f64; 2]; MAX_DELAY_PERIODS as usize],
    readings: usize,
    window: usize,
    period_s: f64,
    r_m: f64,
    g_m_s2: f64,
    /// With a raw IMU: the estimator behind the reported α, α̇.
    estimator: Option<TiltEstimator>,
}

/// The body's accelerations the accelerometer feels, from the plant's model.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct BodyAccel {
    /// The axle's forward acceleration ẍ [m/s²].
    pub forward_m_s2: f64,
}

impl Sensors {
    pub fn perfect() -> Self {
        Self {
            model: None,
            rng: ChaCha8Rng::seed_from_u64(0),
            history: [[0.0; 2]; MAX_DELAY_PERIODS as usize],
            readings: 0,
            window: 1,
            period_s: 1.0,
            r_m: 1.0,
            g_m_s2: 9.81,
            estimator: None,
        }
    }

    /// The sensors of a robot with wheel radius `r_m` under gravity `g_m_s2`.
    pub fn new(model: SensorModel, period_s: f64, r_m: f64, g_m_s2: f64) -> Self {
        let window = model.speed_window_periods.unwrap_or(1).clamp(1, MAX_DELAY_PERIODS) as usize;
        let estimator = model.imu.map(|imu| {
            let cpr = f64::from(model.encoder_cpr.unwrap_or(1 << 16));
            TiltEstimator::new(EstimatorConfig {
                period_s,
                g_m_s2,
                gyro_noise_rad_s: imu.gyro_noise_rad_s,
                accel_noise_m_s2: imu.accel_noise_m_s2,
                encoder_step_m: r_m * std::f64::consts::TAU / cpr,
            })
        });
        Self {
            model: Some(model),
            rng: ChaCha8Rng::seed_from_u64(model.seed),
            window,
            period_s,
            r_m,
            g_m_s2,
            estimator,
            ..Self::perfect()
        }
    }

    /// The raw IMU's reading of the true state, with its noise and bias
    /// (None without a raw IMU): what a stand-in device serves an adapter.
    pub fn imu_reading(&mut self, truth: &RobotState, accel: &BodyAccel) -> Option<ImuReading> {
        let imu = self.model?.imu?;
        let (fx, fz) = specific_force_m_s2(truth.alpha(), accel.forward_m_s2, self.g_m_s2);
        Some(ImuReading {
            gyro_rad_s: truth.alpha_dot + imu.gyro_bias_rad_s + gaussian(&mut self.rng, imu.gyro_noise_rad_s),
            accel_x_m_s2: fx + imu.accel_bias_m_s2 + gaussian(&mut self.rng, imu.accel_noise_m_s2),
            accel_z_m_s2: fz + gaussian(&mut self.rng, imu.accel_noise_m_s2),
        })
    }

    /// One reading of the true state, once per period (a raw IMU reads
    /// the robot at rest: use [`Self::measure_moving`]).
    pub fn measure(&mut self, truth: &RobotState) -> RobotState {
        self.measure_moving(truth, &BodyAccel::default())
    }

    /// One reading of the true state with the body accelerating by `accel`.
    pub fn measure_moving(&mut self, truth: &RobotState, accel: &BodyAccel) -> RobotState {
        let Some(m) = self.model else { return *truth };
        let mut out = *truth;
        if let Some(cpr) = m.encoder_cpr {
            let step = 2.0 * std::f64::consts::PI / f64::from(cpr);
            let phi = [truth.q[q_index::PHI1], truth.q[q_index::PHI2]].map(|p| (p / step).round() * step);
            out.q[q_index::PHI1] = phi[0];
            out.q[q_index::PHI2] = phi[1];
            // Speed over the window (shorter while the first readings come in;
            // the very first reading has no past: it reports the true speed).
            let span = self.readings.min(self.window);
            if span > 0 {
                let old = self.history[(self.readings - span) % self.window];
                for i in 0..2 {
                    out.eta[i] = (phi[i] - old[i]) / (span as f64 * self.period_s);
                }
            }
            self.history[self.readings % self.window] = phi;
            self.readings += 1;
        }
        if let Some(reading) = self.imu_reading(truth, accel) {
            let distance_m = self.r_m * (out.q[q_index::PHI1] + out.q[q_index::PHI2]) / 2.0;
            if let Some(est) = &mut self.estimator {
                let e = est.update(distance_m, &reading);
                out.q[q_index::ALPHA] = e.alpha_rad;
                out.alpha_dot = e.alpha_dot_rad_s;
            }
            return out;
        }
        out.q[q_index::ALPHA] += m.alpha_bias_rad + gaussian(&mut self.rng, m.alpha_noise_rad);
        out.alpha_dot += m.rate_bias_rad_s + gaussian(&mut self.rng, m.rate_noise_rad_s);
        out
    }
}

fn gaussian(rng: &mut ChaCha8Rng, sigma: f64) -> f64 {
    match Normal::new(0.0, sigma) {
        Ok(n) if sigma > 0.0 => n.sample(rng),
        _ => 0.0,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::Vector2;

    #[test]
    fn perfect_sensors_report_the_truth() {
        let s = RobotState { eta: Vector2::new(1.0, 2.0), alpha_dot: 0.3, ..Default::default() };
        assert_eq!(Sensors::perfect().measure(&s), s);
    }

    #[test]
    fn encoders_quantise_and_difference() {
        let m = SensorModel { encoder_cpr: Some(360), ..Default::default() };
        let mut sensors = Sensors::new(m, 1e-3, 0.04, 9.81);
        let mut s = RobotState::default();
        s.q[3] = 0.3;
        let first = sensors.measure(&s);
        let deg = std::f64::consts::PI / 180.0;
        assert!((first.q[3] - 17.0 * deg).abs() < 1e-12, "{}", first.q[3]);
        s.q[3] += 0.1 * deg; // less than a count: no speed seen
        assert_eq!(sensors.measure(&s).eta[0], 0.0);
        s.q[3] += 1.0 * deg;
        assert!((sensors.measure(&s).eta[0] - deg / 1e-3).abs() < 1e-9);
    }

    #[test]
    fn speed_window_averages_counts() {
        let m = SensorModel { encoder_cpr: Some(360), speed_window_periods: Some(10), ..Default::default() };
        let mut sensors = Sensors::new(m, 1e-3, 0.04, 9.81);
        let mut s = RobotState::default();
        let deg = std::f64::consts::PI / 180.0;
        let mut last = 0.0;
        for _ in 0..50 {
            s.q[3] += 0.3 * deg; // 0.3 counts per period
            last = sensors.measure(&s).eta[0];
        }
        let truth = 0.3 * deg / 1e-3;
        assert!((last - truth).abs() <= deg / 10e-3 + 1e-9, "{last} vs {truth}");
    }

    #[test]
    fn imu_noise_is_seeded_with_the_stated_spread() {
        let m = SensorModel { alpha_noise_rad: 0.01, alpha_bias_rad: 0.005, seed: 9, ..Default::default() };
        let s = RobotState::default();
        let draw = || {
            let mut sensors = Sensors::new(m, 1e-3, 0.04, 9.81);
            (0..20_000).map(|_| sensors.measure(&s).alpha()).collect::<Vec<_>>()
        };
        let a = draw();
        assert_eq!(a, draw(), "same seed, same readings");
        let mean = a.iter().sum::<f64>() / a.len() as f64;
        let sd = (a.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / a.len() as f64).sqrt();
        assert!((mean - 0.005).abs() < 3e-4 && (sd - 0.01).abs() < 5e-4, "mean {mean}, sd {sd}");
    }
}
