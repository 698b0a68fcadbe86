//! Classical fixed-step fourth-order Runge–Kutta.

/// One classical RK4 step of size `h` from `(t, x)` for ẋ = f(t, x).
///
/// The caller holds the control input inside `f` (zero-order hold over the
/// step); time-varying disturbances are evaluated by `f` at the stage times
/// t, t + h/2, t + h/2, t + h.
#[inline]
pub fn rk4_step<const N: usize>(
    t: f64,
    x: &[f64; N],
    h: f64,
    mut f: impl FnMut(f64, &[f64; N]) -> [f64; N],
) -> [f64; N] {
    let k1 = f(t, x);
    rk4_step_from(t, x, h, k1, f)
}

/// [`rk4_step`] with the first stage k1 = f(t, x) already evaluated (a caller
/// that needed the model at (t, x) anyway does not evaluate it twice).
#[inline]
pub fn rk4_step_from<const N: usize>(
    t: f64,
    x: &[f64; N],
    h: f64,
    k1: [f64; N],
    mut f: impl FnMut(f64, &[f64; N]) -> [f64; N],
) -> [f64; N] {
    let stage = |x: &[f64; N], k: &[f64; N], s: f64| -> [f64; N] {
        let mut y = *x;
        for i in 0..N {
            y[i] += s * k[i];
        }
        y
    };
    let k2 = f(t + 0.5 * h, &stage(x, &k1, 0.5 * h));
    let k3 = f(t + 0.5 * h, &stage(x, &k2, 0.5 * h));
    let k4 = f(t + h, &stage(x, &k3, h));
    let mut out = *x;
    for i in 0..N {
        out[i] += h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]);
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    /// ẋ = −x from 1 over 1 s: RK4's global error is O(h⁴); at h = 0.01 it
    /// is about 1e-11 relative (local error h⁵/120 per step), far below 1e-9.
    #[test]
    fn exponential_decay_is_fourth_order() {
        let mut x = [1.0];
        let h = 0.01;
        for k in 0..100 {
            x = rk4_step(k as f64 * h, &x, h, |_, x| [-x[0]]);
        }
        let exact = (-1.0f64).exp();
        assert!((x[0] - exact).abs() / exact < 1e-9, "{}", x[0]);
        // Halving the step divides the error by about 2⁴ = 16.
        let err = |h: f64| {
            let n = (1.0 / h).round() as usize;
            let mut x = [1.0];
            for k in 0..n {
                x = rk4_step(k as f64 * h, &x, h, |_, x| [-x[0]]);
            }
            (x[0] - exact).abs()
        };
        let ratio = err(0.1) / err(0.05);
        assert!((14.0..18.0).contains(&ratio), "ratio {ratio}");
    }

    /// Stage times: ẋ = t integrates exactly (Simpson's rule is exact for t).
    #[test]
    fn time_dependent_rhs_uses_stage_times() {
        let x = rk4_step(1.0, &[0.0], 0.5, |t, _| [t * t]);
        let exact = (1.5f64.powi(3) - 1.0) / 3.0;
        assert!((x[0] - exact).abs() < 1e-15);
    }
}
