//! Closed-form tilt error of the ideal closed loop: with the form-matched
//! row and η_r(0) = η(0), e_α obeys ë + K_d ė + K_p e = 0 exactly.

/// e_α(t) [rad] from e(0) = `e0_rad`, ė(0) = `de0_rad_s`.
pub fn tilt_error(k_p: f64, k_d: f64, e0_rad: f64, de0_rad_s: f64, t_s: f64) -> f64 {
    let disc = k_d * k_d - 4.0 * k_p;
    let sigma = -k_d / 2.0;
    if disc > 1e-12 * k_d * k_d {
        let root = disc.sqrt() / 2.0;
        let (l1, l2) = (sigma + root, sigma - root);
        let c1 = (de0_rad_s - l2 * e0_rad) / (l1 - l2);
        let c2 = e0_rad - c1;
        c1 * (l1 * t_s).exp() + c2 * (l2 * t_s).exp()
    } else if disc < -1e-12 * k_d * k_d {
        let omega = (-disc).sqrt() / 2.0;
        let (s, c) = (omega * t_s).sin_cos();
        (sigma * t_s).exp() * (e0_rad * c + (de0_rad_s - sigma * e0_rad) / omega * s)
    } else {
        (e0_rad + (de0_rad_s - sigma * e0_rad) * t_s) * (sigma * t_s).exp()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The model document's table for K_p = 100, K_d = 50, e(0) = −π/3.
    #[test]
    fn matches_the_published_table() {
        let e0 = -std::f64::consts::FRAC_PI_3;
        let table = [(0.1, -0.888), (0.5, -0.386), (1.0, -0.136), (2.0, -0.0169), (5.0, -3.2e-5), (10.0, -9.4e-10)];
        for (t, want) in table {
            let got = tilt_error(100.0, 50.0, e0, 0.0, t);
            assert!(((got - want) / want).abs() < 0.02, "t = {t}: {got} vs {want}");
        }
    }

    /// Every damping regime satisfies the ODE and the initial conditions.
    #[test]
    fn solves_the_ode_in_every_regime() {
        for (k_p, k_d) in [(100.0, 50.0), (100.0, 20.0), (100.0, 5.0)] {
            let (e0, de0) = (0.3, -1.2);
            let h = 1e-4;
            assert!((tilt_error(k_p, k_d, e0, de0, 0.0) - e0).abs() < 1e-12);
            let d0 = (tilt_error(k_p, k_d, e0, de0, h) - tilt_error(k_p, k_d, e0, de0, -h)) / (2.0 * h);
            assert!((d0 - de0).abs() < 1e-5);
            for t in [0.1, 0.7, 2.0] {
                let e = |t| tilt_error(k_p, k_d, e0, de0, t);
                let d1 = (e(t + h) - e(t - h)) / (2.0 * h);
                let d2 = (e(t + h) - 2.0 * e(t) + e(t - h)) / (h * h);
                assert!((d2 + k_d * d1 + k_p * e(t)).abs() < 1e-4, "k_d {k_d} t {t}");
            }
        }
    }
}
