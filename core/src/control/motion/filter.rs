//! The third-order filter between the outer loops and the paper's law: the
//! law needs α_d with α̇_d and α̈_d, and the outer loops' lean command is
//! only piecewise smooth (it carries measured speeds and positions). Three
//! equal poles at ω: the value and its first two derivatives are the
//! filter's states, so all three are continuous and consistent. The same
//! filter, run on the reference speed, gives the speed the robot can follow
//! (see [`super::reference`]).

use balbot_model::WaveSample;

#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Smoother {
    omega_rad_s: f64,
    /// Value, its rate and its second rate.
    state: [f64; 3],
}

impl Smoother {
    pub fn new(omega_rad_s: f64) -> Self {
        Self { omega_rad_s, state: [0.0; 3] }
    }

    /// Start at rest at `value`.
    pub fn reset(&mut self, value: f64) {
        self.state = [value, 0.0, 0.0];
    }

    /// The filtered value and its two rates now.
    pub fn sample(&self) -> WaveSample {
        WaveSample { value: self.state[0], d1: self.state[1], d2: self.state[2] }
    }

    /// The third rate while driven by `input`.
    pub fn jerk(&self, input: f64) -> f64 {
        let w = self.omega_rad_s;
        let [p, v, a] = self.state;
        w * w * w * (input - p) - 3.0 * w * w * v - 3.0 * w * a
    }

    /// At rest at its input (within `tolerance`).
    pub fn settled(&self, input: f64, tolerance: f64) -> bool {
        let [p, v, a] = self.state;
        (p - input).abs() < tolerance && v.abs() < tolerance && a.abs() < tolerance
    }

    /// Advance `dt_s` toward `input` (semi-implicit Euler: stable for ω·dt
    /// well below 1; balbot's periods give ω·dt ≤ 0.05).
    pub fn step(&mut self, input: f64, dt_s: f64) {
        let [p, v, a] = self.state;
        let a = a + self.jerk(input) * dt_s;
        let v = v + a * dt_s;
        self.state = [p + v * dt_s, v, a];
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A step settles without overshoot (three equal real poles) and its
    /// derivatives are the finite differences of its value.
    #[test]
    fn a_step_settles_smoothly_and_its_derivatives_agree() {
        let mut f = Smoother::new(10.0);
        let dt = 1e-3;
        let mut last = f.sample();
        let mut max = 0.0f64;
        for _ in 0..3000 {
            let jerk = f.jerk(0.1);
            f.step(0.1, dt);
            let s = f.sample();
            assert!(((s.value - last.value) / dt - s.d1).abs() < 2e-3, "first rate");
            assert!(((s.d1 - last.d1) / dt - s.d2).abs() < 0.2, "second rate");
            assert!(((s.d2 - last.d2) / dt - jerk).abs() < 1e-9, "third rate");
            max = max.max(s.value);
            last = s;
        }
        assert!((last.value - 0.1).abs() < 1e-6 && max <= 0.1 + 1e-9, "settles at 0.1 without overshoot: {max}");
        assert!(f.settled(0.1, 1e-5));
    }
}
