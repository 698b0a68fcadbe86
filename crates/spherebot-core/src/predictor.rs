//! Delay-aware control: the state predicted to the instant the torque
//! computed from it is applied.
//!
//! A controller that reads its sensors at t_k and writes its outputs at
//! t_k + δ (δ its computation time, up to one period T) acts, without
//! this, on a state δ old. Over [t_k, t_k + δ] the torque still applied is
//! the previous period's, τ_{k−1}, which the controller knows; so it can
//! compute from the predicted state instead, by its own model (6)/(12) at
//! the measured x with τ_{k−1} and its Ξ̂:
//!
//! ```text
//! a = (ẍ1, ẍ3, ẍ5, ẍ7) of (7)/(13) at x, τ_{k−1}, Ξ̂
//! angle ← angle + δ·rate + δ²/2·a,   rate ← rate + δ·a
//! ```
//!
//! This is exact when the accelerations do not change over δ (a double
//! integrator, the linear plant of the tests: the delayed loop with the
//! predictor is then the undelayed loop shifted by δ, to rounding); on the
//! robot the model's jerk leaves O(δ³) in the angles and O(δ²) in the rates
//! (tested: halving δ divides the misses by 8 and 4). Cost: one model evaluation (`CoupledTerms::with`: two sincos, one
//! square root, three divides, ~40 multiplies) plus 24 multiply–adds, about
//! a fifth of a UESMC update; the controller's own evaluation at the
//! predicted state is the one it does anyway.
//!
//! [`Predictor::rates_only_on_balance`] takes the balance channel's
//! accelerations as 0 (x1..x4 advanced by their rates): what the
//! simulator's chain and the firmware run, because on the 3D robot the
//! roll's model accelerations of (7) miss its coupling to the shell's
//! rolling and turning (docs/HARDWARE.md).

use crate::model::MassProperties;
use crate::params::{require_non_negative, ParamError, RobotParams};
use crate::plant::{CoupledTerms, State};
use crate::real::Real;

/// The predictor for a known delay.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Predictor<F> {
    mass: MassProperties<F>,
    delay: F,
    /// Whether the balance channel (x1..x4) is advanced with its model
    /// accelerations (else by its rates alone).
    balance_accelerations: bool,
}

/// x advanced by `delay` with the accelerations `a` = (ẍ1, ẍ3, ẍ5, ẍ7) held.
#[inline]
pub fn advance<F: Real>(x: &State<F>, a: [F; 4], delay: F) -> State<F> {
    let half = F::of(0.5) * delay * delay;
    let mut y = *x;
    for (i, acc) in a.into_iter().enumerate() {
        let (angle, rate) = (2 * i, 2 * i + 1);
        y[angle] = x[angle] + delay * x[rate] + half * acc;
        y[rate] = x[rate] + delay * acc;
    }
    y
}

impl<F: Real> Predictor<F> {
    /// A predictor over `delay` s (≥ 0) by the controller's model `model`.
    pub fn new(model: &RobotParams<F>, delay: F) -> Result<Self, ParamError> {
        model.validate()?;
        require_non_negative("controller.computation_delay", delay)?;
        Ok(Self::from_checked(model, delay))
    }

    /// A predictor from a model and delay checked elsewhere.
    pub fn from_checked(model: &RobotParams<F>, delay: F) -> Self {
        Self {
            mass: MassProperties::of(model),
            delay,
            balance_accelerations: true,
        }
    }

    /// The same predictor with the balance channel (x1..x4) advanced by
    /// its rates alone (its accelerations taken as 0), the velocity
    /// channel as before. On the 3D robot the roll's model accelerations
    /// of (7) leave out its coupling to the shell's rolling and turning,
    /// and predicting with them loses robots that a rate-only balance
    /// prediction keeps (docs/HARDWARE.md: 7 of 60 against 59 of 60
    /// through the whole chain); the balance angles then miss by O(δ²),
    /// its rates by O(δ).
    pub fn rates_only_on_balance(mut self) -> Self {
        self.balance_accelerations = false;
        self
    }

    /// The delay, s.
    pub fn delay(&self) -> F {
        self.delay
    }

    /// The state at t + δ from the measured `x` at t, with `torque` (τx, τy)
    /// applied over [t, t + δ] and the disturbance estimate `disturbance`
    /// (Ξ̂x, Ξ̂y on the shell rows, as the paper's UE). A non-finite input
    /// gives a non-finite prediction, which the controller's guard refuses
    /// like a bad measurement.
    pub fn predict(&self, x: &State<F>, torque: [F; 2], disturbance: [F; 2]) -> State<F> {
        let z = F::zero();
        self.predict_lumped(x, torque, [[disturbance[0], z], [disturbance[1], z]])
    }

    /// [`Predictor::predict`] with the two-component UE's lumped torques
    /// D̂ = (D̂1, D̂2) per channel (docs/ESTIMATOR.md): Ẍ = ω + h·D̂1 −
    /// (β + h)·D̂2. With a model error, D̂2 carries the pendulum row's
    /// (d − d̂)·sin q: without it the model's accelerations at the robot's
    /// equilibrium are not zero, and the prediction would put a rate into
    /// a pendulum at rest (a bias the controller then balances against).
    pub fn predict_lumped(&self, x: &State<F>, torque: [F; 2], lumped: [[F; 2]; 2]) -> State<F> {
        if self.delay == F::zero() {
            return *x;
        }
        let t = CoupledTerms::with(&self.mass, x);
        let row = |e: &crate::model::ExplicitTerms<F>, tau: F, d: [F; 2]| {
            let (p, q) = e.accelerations(tau, d[0]);
            (p - (e.beta1 + e.h1) * d[1], q - (e.beta2 + e.h2) * d[1])
        };
        let (a1, a3) = if self.balance_accelerations {
            row(&t.balance_terms, torque[0], lumped[0])
        } else {
            (F::zero(), F::zero())
        };
        let (a5, a7) = row(&t.velocity_terms, torque[1], lumped[1]);
        advance(x, [a1, a3, a5, a7], self.delay)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::plant::Plant;

    /// A linear plant, a double integrator per coordinate (q̈ = u), under a
    /// sampled PD law u_k = −K·x(t_k): with a delay δ and the predictor,
    /// the torque computed at t_k from the prediction is the one the
    /// undelayed loop computes at t_k + δ, and the two trajectories agree
    /// (closed form: x(t + h) = x + h·v + h²/2·u, v(t + h) = v + h·u).
    /// Without the predictor the delayed loop differs at first order.
    #[test]
    fn the_predictor_removes_a_known_delay_exactly_for_a_linear_plant() {
        let (t, delay, k) = (0.01, 0.0095, [30.0, 8.0]);
        let law = |x: [f64; 2]| -(k[0] * x[0] + k[1] * x[1]);
        let flow = |x: [f64; 2], u: f64, h: f64| [x[0] + h * x[1] + 0.5 * h * h * u, x[1] + h * u];
        // The undelayed loop sampled at s_k = δ + kT, started at x(δ).
        let start = [0.2, -0.1];
        let mut reference = flow(start, 0.0, delay);
        let mut expected = [[0.0; 2]; 200];
        for e in expected.iter_mut() {
            let u = law(reference);
            *e = reference;
            reference = flow(reference, u, t);
        }
        // The delayed loop: sample at kT, torque applied at kT + δ.
        let mut x = start;
        let mut held = 0.0; // applied over [kT, kT + δ]
        let mut worst = 0.0f64;
        let mut plain_worst = 0.0f64;
        let mut y = start; // the same loop without the predictor
        let mut y_held = 0.0;
        for e in &expected {
            let state = [x[0], x[1], 0.0, 0.0, 0.0, 0.0, 0.0, 0.0];
            let p = advance(&state, [held, 0.0, 0.0, 0.0], delay);
            let u = law([p[0], p[1]]);
            let at_apply = flow(x, held, delay);
            worst = worst.max((at_apply[0] - e[0]).abs().max((at_apply[1] - e[1]).abs()));
            x = flow(at_apply, u, t - delay);
            held = u;
            let uy = law(y);
            let y_apply = flow(y, y_held, delay);
            plain_worst = plain_worst.max((y_apply[0] - e[0]).abs());
            y = flow(y_apply, uy, t - delay);
            y_held = uy;
        }
        assert!(worst < 1e-14, "{worst}");
        assert!(plain_worst > 1e-3, "{plain_worst}");
    }

    /// On the robot's model (nonlinear), against RK4 with 1000 substeps.
    #[test]
    fn on_the_robot_the_miss_is_third_order() {
        let p = RobotParams::<f64>::section4();
        let plant = Plant::new(p);
        let x = [0.05, 0.1, 0.5, 0.4, 0.0, 0.5, 0.08, -0.2];
        let (tau, xi) = ([3.0, 0.8], [3.69, 0.5]);
        let truth = |d: f64| {
            let n = 1000;
            let h = d / n as f64;
            let mut s = x;
            let f = |s: &[f64; 8]| plant.derivative(s, tau, xi);
            for _ in 0..n {
                let k1 = f(&s);
                let k2 = f(&core::array::from_fn(|i| s[i] + 0.5 * h * k1[i]));
                let k3 = f(&core::array::from_fn(|i| s[i] + 0.5 * h * k2[i]));
                let k4 = f(&core::array::from_fn(|i| s[i] + h * k3[i]));
                s = core::array::from_fn(|i| {
                    s[i] + h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i])
                });
            }
            s
        };
        let miss = |d: f64, first: usize| {
            let pr = Predictor::new(&p, d).unwrap().predict(&x, tau, xi);
            let tr = truth(d);
            (first..8)
                .step_by(2)
                .map(|i| (pr[i] - tr[i]).abs())
                .fold(0.0, f64::max)
        };
        // Angles: O(δ³), ratio ≈ 8; rates: O(δ²), ratio ≈ 4.
        for (first, lo, hi, bound) in [(0, 6.5, 9.5, 1e-4), (1, 3.3, 4.7, 1e-2)] {
            let (m1, m2) = (miss(0.01, first), miss(0.005, first));
            assert!(m1 < bound, "{m1}");
            let order = m1 / m2;
            assert!((lo..hi).contains(&order), "{first}: {m1} {m2} {order}");
        }
        // D̂2 is a torque on the pendulum row only: Ẍ = M⁻¹(τ − D1, τ − D2),
        // so it adds M⁻¹(0, −D2) to the accelerations, hence δ times it to the rates.
        let d2 = 0.4;
        let pr = Predictor::new(&p, 1e-3).unwrap();
        let a = pr.predict_lumped(&x, tau, [[xi[0], d2], [xi[1], 0.0]]);
        let b = pr.predict(&x, tau, xi);
        let sub = crate::model::Subsystem::new(&p, CoupledTerms::at(&p, &x).lengths.balance);
        let m = sub.mass_matrix(x[2]);
        let det = m[0][0] * m[1][1] - m[0][1] * m[1][0];
        // M⁻¹(0, −d2): the pendulum row's extra torque.
        let extra = [m[0][1] * d2 / det, -m[0][0] * d2 / det];
        let h = 1e-3f64;
        assert!(
            (a[1] - b[1] - h * extra[0]).abs() < 1e-12,
            "{} {}",
            a[1] - b[1],
            h * extra[0]
        );
        assert!((a[3] - b[3] - h * extra[1]).abs() < 1e-12);
        // Rates alone on the balance channel: x1..x4 advanced by their
        // rates, x5..x8 as the full prediction.
        let d = 0.0095;
        let full = Predictor::new(&p, d).unwrap();
        let lumped = [[xi[0], d2], [xi[1], 0.1]];
        let r = full.rates_only_on_balance().predict_lumped(&x, tau, lumped);
        let f = full.predict_lumped(&x, tau, lumped);
        for i in [0, 2] {
            assert_eq!(r[i], x[i] + d * x[i + 1]);
            assert_eq!(r[i + 1], x[i + 1]);
        }
        assert_eq!(r[4..], f[4..]);
        let zero = Predictor::new(&p, 0.0).unwrap();
        assert_eq!(zero.predict(&x, tau, xi), x);
        assert!(Predictor::new(&p, -1.0).is_err());
    }
}
