//! Reference shaping: a speed that moves toward its target with bounded
//! acceleration and jerk, braking in time so it does not overshoot — what
//! keeps a commanded speed step from asking the robot for a lean it cannot
//! hold.

#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Shaper {
    max_rate: f64,
    max_accel: f64,
    max_jerk: f64,
    /// The shaped value and its rate.
    pub value: f64,
    pub rate: f64,
}

impl Shaper {
    /// A value limited to ±`max_rate`... of which `value` is the speed: its
    /// rate (acceleration) to ±`max_accel`, and that rate's rate (jerk) to
    /// ±`max_jerk`.
    pub fn new(max_value: f64, max_accel: f64, max_jerk: f64) -> Self {
        Self { max_rate: max_value, max_accel, max_jerk, value: 0.0, rate: 0.0 }
    }

    /// Move `dt_s` toward `target` (clamped to the limit).
    pub fn step(&mut self, target: f64, dt_s: f64) {
        let target = target.clamp(-self.max_rate, self.max_rate);
        let gap = target - self.value;
        // The acceleration from which the jerk limit can still bring the
        // rate to zero exactly at the target: a² = 2 j |gap|.
        let wanted = gap.signum() * self.max_accel.min((2.0 * self.max_jerk * gap.abs()).sqrt());
        let step = self.max_jerk * dt_s;
        self.rate += (wanted - self.rate).clamp(-step, step);
        let next = self.value + self.rate * dt_s;
        // Land on the target instead of dithering around it.
        if (target - next) * gap <= 0.0 && self.rate.abs() <= step {
            self.value = target;
            self.rate = 0.0;
        } else {
            self.value = next;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_step_keeps_its_limits_and_arrives() {
        let mut s = Shaper::new(0.4, 0.5, 2.0);
        let dt = 1e-3;
        let (mut max_a, mut max_j, mut last_a, mut max_v) = (0.0f64, 0.0f64, 0.0, 0.0f64);
        for _ in 0..5000 {
            s.step(0.3, dt);
            max_a = max_a.max(s.rate.abs());
            max_j = max_j.max(((s.rate - last_a) / dt).abs());
            max_v = max_v.max(s.value);
            last_a = s.rate;
        }
        assert!(max_a <= 0.5 + 1e-9 && max_j <= 2.0 + 1e-6, "a {max_a}, j {max_j}");
        assert!((s.value - 0.3).abs() < 1e-9 && max_v < 0.3 + 0.01, "arrives without much overshoot: {max_v}");
        s.step(9.0, dt);
        for _ in 0..10_000 {
            s.step(9.0, dt);
        }
        assert!((s.value - 0.4).abs() < 1e-9, "clamped to the limit");
    }
}
