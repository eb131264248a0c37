//! Classic fourth-order Runge–Kutta on statically sized vectors (no heap).

use nalgebra::SVector;

/// One RK4 step of ẏ = f(t, y) from (t, y) over h.
#[inline]
pub fn rk4_step<const N: usize>(
    f: &mut impl FnMut(f64, &SVector<f64, N>) -> SVector<f64, N>,
    t: f64,
    y: &SVector<f64, N>,
    h: f64,
) -> SVector<f64, N> {
    let k1 = f(t, y);
    let k2 = f(t + h / 2.0, &(y + k1 * (h / 2.0)));
    let k3 = f(t + h / 2.0, &(y + k2 * (h / 2.0)));
    let k4 = f(t + h, &(y + k3 * h));
    y + (k1 + (k2 + k3) * 2.0 + k4) * (h / 6.0)
}

/// `n` equal RK4 steps covering [t, t + span].
#[inline]
pub fn rk4_span<const N: usize>(
    f: &mut impl FnMut(f64, &SVector<f64, N>) -> SVector<f64, N>,
    t: f64,
    y: &SVector<f64, N>,
    span: f64,
    n: u32,
) -> SVector<f64, N> {
    let h = span / f64::from(n);
    let mut y = *y;
    for i in 0..n {
        y = rk4_step(f, t + f64::from(i) * h, &y, h);
    }
    y
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::Vector2;

    /// Harmonic oscillator: global error falls as h⁴.
    #[test]
    fn fourth_order_convergence() {
        let err = |n| {
            let mut f = |_t: f64, y: &Vector2<f64>| Vector2::new(y[1], -y[0]);
            let y = rk4_span(&mut f, 0.0, &Vector2::new(1.0, 0.0), 10.0, n);
            (y[0] - 10f64.cos()).abs()
        };
        let ratio = err(400) / err(800);
        assert!((ratio - 16.0).abs() < 1.0, "ratio {ratio}");
    }
}
