//! The float abstraction: one source for `f32` and `f64`.

use num_traits::{Float, FloatConst};

/// A floating-point scalar the core can compute with (`f32` or `f64`).
///
/// Everything in the core is generic over this trait so that the same source
/// runs on a desktop in `f64` and on a microcontroller in `f32`.
///
/// The core calls exactly five transcendental functions, all through this
/// trait: [`sincos`](Real::sincos), [`arcsin`](Real::arcsin),
/// [`exponential`](Real::exponential) and [`square_root`](Real::square_root)
/// (sin and cos count as two). By default they come from `num-traits`
/// (`std` when some crate enables it, else its pure-Rust `libm` backend). With
/// the feature `avr-libc`, `f32` calls avr-libc's hand-written `sin`, `cos`,
/// `asin`, `exp`, `sqrt` (on AVR, C's `double` is 32-bit) through `extern "C"`;
/// the controller code does not change.
pub trait Real: Float + FloatConst + core::fmt::Debug + Default + 'static {
    /// Converts an `f64` constant (a gain, a physical constant) to `Self`.
    fn of(value: f64) -> Self;
    /// Converts `self` to `f64` (for logging and comparisons).
    fn to_f64_lossy(self) -> f64;
    /// (sin x, cos x).
    #[inline(always)]
    fn sincos(self) -> (Self, Self) {
        Float::sin_cos(self)
    }
    /// asin x, for |x| ≤ 1.
    #[inline(always)]
    fn arcsin(self) -> Self {
        Float::asin(self)
    }
    /// eˣ.
    #[inline(always)]
    fn exponential(self) -> Self {
        Float::exp(self)
    }
    /// √x.
    #[inline(always)]
    fn square_root(self) -> Self {
        Float::sqrt(self)
    }
}

impl Real for f64 {
    #[inline(always)]
    fn of(value: f64) -> Self {
        value
    }
    #[inline(always)]
    fn to_f64_lossy(self) -> f64 {
        self
    }
}

impl Real for f32 {
    #[inline(always)]
    fn of(value: f64) -> Self {
        value as f32
    }
    #[inline(always)]
    fn to_f64_lossy(self) -> f64 {
        self as f64
    }
    #[cfg(feature = "avr-libc")]
    #[inline(always)]
    fn sincos(self) -> (Self, Self) {
        // SAFETY: avr-libc's functions are pure and accept every float.
        unsafe { (avr_libc::sin(self), avr_libc::cos(self)) }
    }
    #[cfg(feature = "avr-libc")]
    #[inline(always)]
    fn arcsin(self) -> Self {
        // SAFETY: as above; asin of |x| > 1 returns NaN, never traps.
        unsafe { avr_libc::asin(self) }
    }
    #[cfg(feature = "avr-libc")]
    #[inline(always)]
    fn exponential(self) -> Self {
        // SAFETY: as above.
        unsafe { avr_libc::exp(self) }
    }
    #[cfg(feature = "avr-libc")]
    #[inline(always)]
    fn square_root(self) -> Self {
        // SAFETY: as above; sqrt of x < 0 returns NaN.
        unsafe { avr_libc::sqrt(self) }
    }
}

/// avr-libc's `libm.a`, where `double` is a 32-bit float.
#[cfg(feature = "avr-libc")]
mod avr_libc {
    extern "C" {
        pub fn sin(x: f32) -> f32;
        pub fn cos(x: f32) -> f32;
        pub fn asin(x: f32) -> f32;
        pub fn exp(x: f32) -> f32;
        pub fn sqrt(x: f32) -> f32;
    }
}

/// sign(v) with sign(0) = 0 (and sign(NaN) = 0), as used by the switching terms of (28)/(29).
#[inline]
pub fn sign<F: Real>(v: F) -> F {
    if v > F::zero() {
        F::one()
    } else if v < F::zero() {
        -F::one()
    } else {
        F::zero()
    }
}

/// φ1(z) = (eᶻ − 1)/z with φ1(0) = 1: the weight of exponential Euler.
///
/// Uses only [`Real::exponential`] (avr-libc has no `expm1`): for |z| < 0.01
/// the series 1 + z/2 + z²/6 + z³/24 + z⁴/120 (remainder < |z|⁵/720 < 1.4e-13); above, the
/// quotient, whose cancellation costs at most ε/|z| (2e-14 in f64, 1.2e-5 in f32).
#[inline]
pub fn phi1<F: Real>(z: F) -> F {
    if z.abs() < F::of(0.01) {
        F::one()
            + z * (F::of(0.5)
                + z * (F::of(1.0 / 6.0) + z * (F::of(1.0 / 24.0) + z * F::of(1.0 / 120.0))))
    } else {
        (z.exponential() - F::one()) / z
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// φ1 against e^z − 1 computed by `exp_m1` (exact to an ulp), on both
    /// sides of the series threshold, in f64 and f32.
    #[test]
    fn phi1_matches_expm1_over_z() {
        for &z in &[
            -60.0, -2.0, -0.5, -0.011, -0.0099, -1e-5, 0.0, 1e-7, 0.005, 0.3, 3.0,
        ] {
            let exact = if z == 0.0 { 1.0 } else { f64::exp_m1(z) / z };
            let rel = |v: f64| (v - exact).abs() / exact;
            assert!(rel(phi1(z)) < 1e-12, "f64 z={z}: {}", phi1(z));
            assert!(
                rel(phi1(z as f32) as f64) < 3e-5,
                "f32 z={z}: {}",
                phi1(z as f32)
            );
        }
    }

    #[test]
    fn sign_of_zero_and_nan_is_zero() {
        assert_eq!(sign(0.0), 0.0);
        assert_eq!(sign(-0.0), 0.0);
        assert_eq!(sign(f64::NAN), 0.0);
        assert_eq!(sign(-3.0f32), -1.0);
        assert_eq!(sign(1e-30), 1.0);
    }
}
