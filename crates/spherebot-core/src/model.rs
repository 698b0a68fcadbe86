//! One planar subsystem of section 2.2: balance Σ_X (5)–(7) or velocity Σ_Y (11)–(13).
//!
//! Both subsystems have the same form; they differ only in the pendulum length
//! L (l2 for Σ_X, l1 for Σ_Y, from the projection (14)) and in the disturbance
//! Ξ (eccentric torque Ξx, rolling friction Ξy). With shell angle p (φ or θ)
//! and pendulum angle q (ζ or γ) the equations (5)/(11), typos corrected as in
//! ERRATA items 1–3, are
//!
//! ```text
//! a p̈ + b cos q · q̈ − b q̇² sin q + Ξ = τ
//! b cos q · p̈ + c q̈ + d sin q       = τ
//! ```
//!
//! with a = (5Ms + 3mp)R²/3, b = mp R L, c = mp L², d = mp g L. The motor puts
//! +τ on the pendulum and −τ on the shell, so the generalised force on (p, q)
//! is (τ − Ξ, τ). The determinant D = ac − b²cos²q = mp L²R²(5/3·Ms + mp sin²q)
//! is positive for every q, so the explicit form (7)/(13) is never singular.

use crate::params::RobotParams;
use crate::real::{Lane, Real};

/// The coefficients a, b, c, d of (5)/(11) for one pendulum length L.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Subsystem<F> {
    /// a = (5Ms + 3mp)R²/3, kg·m².
    pub a: F,
    /// b = mp R L (b_x with L = l2, b_y with L = l1), kg·m².
    pub b: F,
    /// c = mp L², kg·m².
    pub c: F,
    /// d = mp g L, N·m: the largest gravity torque of the pendulum.
    pub d: F,
}

/// The explicit terms of (7)/(13) at one state: p̈ = f1 + β1τ + h1Ξ, q̈ = f2 + β2τ + h2Ξ.
///
/// For Σ_Y the paper names them f3, f4, β3, β4, h3, h4; here index 1 is always
/// the shell row and index 2 the pendulum row.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ExplicitTerms<F> {
    /// f1 (f3): the drift of the shell acceleration.
    pub f1: F,
    /// f2 (f4): the drift of the pendulum acceleration.
    pub f2: F,
    /// β1 (β3): the torque gain of the shell acceleration. It vanishes where
    /// cos q = c/b = L/R, which is why (20) is used in multiplied form.
    pub beta1: F,
    /// β2 (β4): the torque gain of the pendulum acceleration.
    pub beta2: F,
    /// h1 (h3) = −c/D: the disturbance gain of the shell acceleration.
    pub h1: F,
    /// h2 (h4) = b cos q/D: the disturbance gain of the pendulum acceleration.
    pub h2: F,
}

impl<F: Lane> ExplicitTerms<F> {
    /// (p̈, q̈) for torque τ and disturbance Ξ: the right-hand side of (6)/(12).
    #[inline]
    pub fn accelerations(&self, torque: F, disturbance: F) -> (F, F) {
        (
            self.f1 + self.beta1 * torque + self.h1 * disturbance,
            self.f2 + self.beta2 * torque + self.h2 * disturbance,
        )
    }

    /// The disturbance-free part of the accelerations, ω of (17): (f1 + β1τ, f2 + β2τ).
    #[inline]
    pub fn drift(&self, torque: F) -> [F; 2] {
        [self.f1 + self.beta1 * torque, self.f2 + self.beta2 * torque]
    }

    /// ϑ of (17): (h1, h2).
    #[inline]
    pub fn disturbance_gain(&self) -> [F; 2] {
        [self.h1, self.h2]
    }
}

/// The parameter products that do not depend on the state, computed once so
/// that a model evaluation costs three multiplies per subsystem for a, b, c, d
/// (this matters on an 8-bit microcontroller, where a float multiply is ~140
/// cycles and a divide ~470).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MassProperties<F> {
    /// a = (5Ms + 3mp)R²/3 of (5)/(11).
    pub a: F,
    /// mp.
    pub mp: F,
    /// mp·R.
    pub mp_r: F,
    /// mp·g.
    pub mp_g: F,
    /// l, the true pendulum length projected by (14).
    pub length: F,
}

impl<F: Real> MassProperties<F> {
    /// The products of `params`.
    pub fn of(params: &RobotParams<F>) -> Self {
        let mp = params.pendulum_mass;
        Self {
            a: params.rolling_inertia(),
            mp,
            mp_r: mp * params.shell_radius,
            mp_g: mp * params.gravity,
            length: params.pendulum_length,
        }
    }
}

impl<F: Lane> MassProperties<F> {
    /// The subsystem coefficients for pendulum length L.
    #[inline]
    pub fn subsystem(&self, length: F) -> Subsystem<F> {
        Subsystem {
            a: self.a,
            b: self.mp_r * length,
            c: self.mp * length * length,
            d: self.mp_g * length,
        }
    }
}

impl<F: Real> Subsystem<F> {
    /// The coefficients for pendulum length `length` (L = l2 for Σ_X, l1 for Σ_Y).
    #[inline]
    pub fn new(params: &RobotParams<F>, length: F) -> Self {
        MassProperties::of(params).subsystem(length)
    }
}

impl<F: Lane> Subsystem<F> {
    /// The mass matrix M(q) = [[a, b cos q], [b cos q, c]] of (5)/(11).
    pub fn mass_matrix(&self, pendulum_angle: F) -> [[F; 2]; 2] {
        let bc = self.b * pendulum_angle.sin_cos_each().1;
        [[self.a, bc], [bc, self.c]]
    }

    /// The explicit terms (7)/(13) from the pendulum rate q̇ and sin q, cos q
    /// (passed in so that a caller that already has them does not recompute).
    #[inline]
    pub fn terms_sc(&self, sin_q: F, cos_q: F, pendulum_rate: F) -> ExplicitTerms<F> {
        let Self { a, b, c, d } = *self;
        let bcos = b * cos_q;
        let inv_det = F::splat(1.0) / (a * c - bcos * bcos);
        let qd2 = pendulum_rate * pendulum_rate;
        let sin_over_det = sin_q * inv_det;
        ExplicitTerms {
            // (b c q̇² sin q + b d sin q cos q)/D and −(a d sin q + b² cos q q̇² sin q)/D, factored.
            f1: b * sin_over_det * (c * qd2 + d * cos_q),
            f2: -sin_over_det * (a * d + bcos * b * qd2),
            beta1: (c - bcos) * inv_det,
            beta2: (a - bcos) * inv_det,
            h1: -c * inv_det,
            h2: bcos * inv_det,
        }
    }

    /// The explicit terms (7)/(13) at pendulum angle q and rate q̇.
    #[inline]
    pub fn terms(&self, pendulum_angle: F, pendulum_rate: F) -> ExplicitTerms<F> {
        let (s, c) = pendulum_angle.sin_cos_each();
        self.terms_sc(s, c, pendulum_rate)
    }

    /// Mechanical energy T + V of the subsystem, with V = −d cos q (zero at the
    /// pivot height): T = ½aṗ² + b cos q ṗq̇ + ½cq̇².
    ///
    /// With L frozen, its rate is the power (τ − Ξ)ṗ + τq̇ of the generalised force.
    pub fn energy(&self, shell_rate: F, pendulum_angle: F, pendulum_rate: F) -> F {
        let half = F::splat(0.5);
        let cq = pendulum_angle.sin_cos_each().1;
        half * self.a * shell_rate * shell_rate
            + self.b * cq * shell_rate * pendulum_rate
            + half * self.c * pendulum_rate * pendulum_rate
            - self.d * cq
    }

    /// The static pendulum angle of the reference (16): sin q = Ξ/(mp g L) = Ξ/d.
    ///
    /// At constant shell rate, τ = Ξ and this q make both accelerations zero.
    /// For |Ξ/d| ≥ 1 no such angle exists: the ratio is clamped to ±1 and the
    /// second value is `true` (the "asin guard" of ERRATA); NaN gives 0 and
    /// `true`. Per lane on a [`Lane`] of several values (the asin only when
    /// some lane is inside ±1).
    #[inline]
    pub fn equilibrium_angle(&self, disturbance: F) -> (F, F::Mask) {
        let ratio = disturbance / self.d;
        let nan = ratio.nan_mask();
        let high = ratio.ge_mask(F::splat(1.0));
        let low = ratio.le_mask(F::splat(-1.0));
        let clamped = nan | high | low;
        let angle = F::choose(
            clamped,
            || {
                let half_pi = F::splat(core::f64::consts::FRAC_PI_2);
                F::select(nan, F::splat(0.0), F::select(high, half_pi, -half_pi))
            },
            || ratio.asin_each(),
        );
        (angle, clamped)
    }
}
