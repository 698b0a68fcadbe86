//! The float abstraction: one source for `f32` and `f64`.

use num_traits::{Float, FloatConst};

/// A floating-point scalar the core can compute with (`f32` or `f64`).
///
/// Everything in the core is generic over this trait so that the same source
/// runs on a desktop in `f64` and on a microcontroller in `f32`. Math comes
/// from `num-traits` with its `libm` backend, so no `std` is needed.
pub trait Real: Float + FloatConst + core::fmt::Debug + Default + 'static {
    /// Converts an `f64` constant (a gain, a physical constant) to `Self`.
    fn of(value: f64) -> Self;
    /// Converts `self` to `f64` (for logging and comparisons).
    fn to_f64_lossy(self) -> f64;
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
#[inline]
pub fn phi1<F: Real>(z: F) -> F {
    if z.abs() < F::of(1e-6) {
        // Two-term series: relative error below z²/6 < 2e-13.
        F::one() + z * F::of(0.5)
    } else {
        z.exp_m1() / z
    }
}
