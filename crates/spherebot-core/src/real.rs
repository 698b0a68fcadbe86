//! The float abstraction: one source for `f32` and `f64`.

use core::ops::{Add, BitAnd, BitOr, Div, Mul, Neg, Not, Sub};
use num_traits::{Float, FloatConst};

/// The arithmetic the plant model needs, for one value or for several in
/// SIMD lanes: the operators, the transcendentals, and comparisons that give
/// a *mask* (one truth value per lane) instead of one `bool`.
///
/// Its methods have names of their own (`splat`, `sin_cos_each`, …) so
/// that they never clash with [`Real`]'s and `num-traits`' in scalar code.
/// Code written against `Lane` runs unchanged on `f32`/`f64` (where the mask
/// is a `bool` and [`Lane::select`]/[`Lane::choose`] are an `if`, so the
/// scalar and AVR code keeps its branches) and, with the feature `lanes`, on
/// `wide::f64x4` and `wide::f64x8`: four or eight runs of the simulator stepped at once
/// (docs/PERFORMANCE.md). A branch on a value becomes a `select` of both
/// sides, or a [`Lane::choose`] that computes only the side(s) some lane takes.
pub trait Lane:
    Copy
    + core::fmt::Debug
    + 'static
    + Add<Output = Self>
    + Sub<Output = Self>
    + Mul<Output = Self>
    + Div<Output = Self>
    + Neg<Output = Self>
{
    /// One truth value per lane (`bool` for a scalar).
    type Mask: Copy
        + BitAnd<Output = Self::Mask>
        + BitOr<Output = Self::Mask>
        + Not<Output = Self::Mask>;
    /// An `f64` constant (a gain, a physical constant) in every lane.
    fn splat(value: f64) -> Self;
    /// (sin x, cos x) per lane ([`Real::sincos`] for a scalar).
    fn sin_cos_each(self) -> (Self, Self);
    /// asin x per lane, for |x| ≤ 1 ([`Real::arcsin`] for a scalar).
    fn asin_each(self) -> Self;
    /// eˣ per lane ([`Real::exponential`] for a scalar).
    fn exp_each(self) -> Self;
    /// √x per lane ([`Real::square_root`] for a scalar).
    fn sqrt_each(self) -> Self;
    /// |x| per lane.
    fn abs_each(self) -> Self;
    /// atan2(self, x) per lane: the angle of (x, self) in (−π, π]
    /// ([`Real::arctan2`] for a scalar).
    fn atan2_each(self, x: Self) -> Self;
    /// max(self, other) per lane, as `f64::max`: the other value where one is NaN.
    fn max_each(self, other: Self) -> Self;
    /// `self < other`, per lane (false for NaN).
    fn lt_mask(self, other: Self) -> Self::Mask;
    /// `self ≤ other`, per lane (false for NaN).
    fn le_mask(self, other: Self) -> Self::Mask;
    /// `self > other`, per lane (false for NaN).
    fn gt_mask(self, other: Self) -> Self::Mask;
    /// `self ≥ other`, per lane (false for NaN).
    fn ge_mask(self, other: Self) -> Self::Mask;
    /// True in the lanes that hold NaN.
    fn nan_mask(self) -> Self::Mask;
    /// Per lane, `if_true` where `mask` holds, else `if_false`.
    fn select(mask: Self::Mask, if_true: Self, if_false: Self) -> Self;
    /// True when `mask` holds in every lane.
    fn all(mask: Self::Mask) -> bool;
    /// True when `mask` holds in some lane.
    fn any(mask: Self::Mask) -> bool;
    /// [`Lane::select`] of two values computed only when some lane needs
    /// them: for a scalar exactly `if mask { if_true() } else { if_false() }`
    /// (a microcontroller pays only for the side it takes).
    #[inline(always)]
    fn choose(
        mask: Self::Mask,
        if_true: impl FnOnce() -> Self,
        if_false: impl FnOnce() -> Self,
    ) -> Self {
        if Self::all(mask) {
            if_true()
        } else if !Self::any(mask) {
            if_false()
        } else {
            Self::select(mask, if_true(), if_false())
        }
    }
}

/// A floating-point scalar the core can compute with (`f32` or `f64`).
///
/// Everything in the core is generic over this trait so that the same source
/// runs on a desktop in `f64` and on a microcontroller in `f32`; the parts
/// that also run in SIMD lanes (the plant model) ask only for its
/// supertrait [`Lane`], whose mask is a `bool` here.
///
/// The core calls exactly six transcendental functions, all through this
/// trait: [`sincos`](Real::sincos), [`arcsin`](Real::arcsin),
/// [`exponential`](Real::exponential), [`square_root`](Real::square_root)
/// and [`arctan2`](Real::arctan2) (sin and cos count as two). By default they come from `num-traits`
/// (`std` when some crate enables it, else its pure-Rust `libm` backend). With
/// the feature `avr-libc`, `f32` calls avr-libc's hand-written `sin`, `cos`,
/// `asin`, `exp`, `sqrt`, `atan2` (on AVR, C's `double` is 32-bit) through `extern "C"`;
/// the controller code does not change.
pub trait Real: Lane<Mask = bool> + Float + FloatConst + Default {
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
    /// atan2(self, x): the angle of (x, self) in (−π, π] (the state
    /// estimator's; the controllers do not call it).
    #[inline(always)]
    fn arctan2(self, x: Self) -> Self {
        Float::atan2(self, x)
    }
    /// True when `self` is neither NaN nor infinite. For `f32` and `f64` a
    /// test of the exponent bits: without an FPU a float comparison is a
    /// subroutine call, and the no-NaN guard makes some thirty of these.
    #[inline(always)]
    fn finite(self) -> bool {
        Float::is_finite(self)
    }
    /// |self| ≤ `limit` for a finite `limit` ≥ 0, false for NaN. For `f32`
    /// and `f64` an integer comparison of the magnitude bits, which order
    /// as the magnitudes do (NaN's above infinity's).
    #[inline(always)]
    fn within(self, limit: Self) -> bool {
        self.abs() <= limit
    }
}

/// [`Real::finite`] and [`Real::within`] on the IEEE bit patterns.
macro_rules! ieee_tests {
    ($exponent:expr, $magnitude:expr) => {
        #[inline(always)]
        fn finite(self) -> bool {
            self.to_bits() & $exponent != $exponent
        }
        #[inline(always)]
        fn within(self, limit: Self) -> bool {
            self.to_bits() & $magnitude <= limit.to_bits() & $magnitude
        }
    };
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
    ieee_tests!(0x7ff0_0000_0000_0000u64, 0x7fff_ffff_ffff_ffffu64);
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
    ieee_tests!(0x7f80_0000u32, 0x7fff_ffffu32);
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
    #[cfg(feature = "avr-libc")]
    #[inline(always)]
    fn arctan2(self, x: Self) -> Self {
        // SAFETY: as above; atan2 is defined for every pair.
        unsafe { avr_libc::atan2(self, x) }
    }
}

/// [`Lane`] for a scalar float: the mask is a `bool`, `select` and
/// `choose` an `if`, the transcendentals [`Real`]'s (avr-libc's with the
/// feature `avr-libc`).
macro_rules! scalar_lane {
    ($t:ty) => {
        impl Lane for $t {
            type Mask = bool;
            #[inline(always)]
            fn splat(value: f64) -> Self {
                Real::of(value)
            }
            #[inline(always)]
            fn sin_cos_each(self) -> (Self, Self) {
                Real::sincos(self)
            }
            #[inline(always)]
            fn asin_each(self) -> Self {
                Real::arcsin(self)
            }
            #[inline(always)]
            fn exp_each(self) -> Self {
                Real::exponential(self)
            }
            #[inline(always)]
            fn sqrt_each(self) -> Self {
                Real::square_root(self)
            }
            #[inline(always)]
            fn abs_each(self) -> Self {
                Float::abs(self)
            }
            #[inline(always)]
            fn atan2_each(self, x: Self) -> Self {
                Real::arctan2(self, x)
            }
            #[inline(always)]
            fn max_each(self, other: Self) -> Self {
                Float::max(self, other)
            }
            #[inline(always)]
            fn lt_mask(self, other: Self) -> bool {
                self < other
            }
            #[inline(always)]
            fn le_mask(self, other: Self) -> bool {
                self <= other
            }
            #[inline(always)]
            fn gt_mask(self, other: Self) -> bool {
                self > other
            }
            #[inline(always)]
            fn ge_mask(self, other: Self) -> bool {
                self >= other
            }
            #[inline(always)]
            fn nan_mask(self) -> bool {
                Float::is_nan(self)
            }
            #[inline(always)]
            fn select(mask: bool, if_true: Self, if_false: Self) -> Self {
                if mask {
                    if_true
                } else {
                    if_false
                }
            }
            #[inline(always)]
            fn all(mask: bool) -> bool {
                mask
            }
            #[inline(always)]
            fn any(mask: bool) -> bool {
                mask
            }
            #[inline(always)]
            fn choose(
                mask: bool,
                if_true: impl FnOnce() -> Self,
                if_false: impl FnOnce() -> Self,
            ) -> Self {
                if mask {
                    if_true()
                } else {
                    if_false()
                }
            }
        }
    };
}

scalar_lane!(f64);
scalar_lane!(f32);

/// [`Lane`] for `wide`'s `f64` vectors: four or eight runs of the
/// simulator in SIMD lanes (`wide`'s portable vectors: AVX or AVX-512 where
/// the build enables it, else SSE2 halves). Their transcendentals are
/// `wide`'s polynomials, which differ from the scalar ones in the last bits.
#[cfg(feature = "lanes")]
macro_rules! wide_lane {
    ($t:ty) => {
        impl Lane for $t {
            type Mask = $t;
            #[inline(always)]
            fn splat(value: f64) -> Self {
                <$t>::splat(value)
            }
            #[inline(always)]
            fn sin_cos_each(self) -> (Self, Self) {
                self.sin_cos()
            }
            #[inline(always)]
            fn asin_each(self) -> Self {
                self.asin()
            }
            #[inline(always)]
            fn exp_each(self) -> Self {
                self.exp()
            }
            #[inline(always)]
            fn sqrt_each(self) -> Self {
                self.sqrt()
            }
            #[inline(always)]
            fn abs_each(self) -> Self {
                self.abs()
            }
            #[inline(always)]
            fn atan2_each(self, x: Self) -> Self {
                self.atan2(x)
            }
            #[inline(always)]
            fn max_each(self, other: Self) -> Self {
                self.max(other)
            }
            #[inline(always)]
            fn lt_mask(self, other: Self) -> Self {
                self.simd_lt(other)
            }
            #[inline(always)]
            fn le_mask(self, other: Self) -> Self {
                self.simd_le(other)
            }
            #[inline(always)]
            fn gt_mask(self, other: Self) -> Self {
                self.simd_gt(other)
            }
            #[inline(always)]
            fn ge_mask(self, other: Self) -> Self {
                self.simd_ge(other)
            }
            #[inline(always)]
            fn nan_mask(self) -> Self {
                self.is_nan()
            }
            #[inline(always)]
            fn select(mask: Self, if_true: Self, if_false: Self) -> Self {
                mask.select(if_true, if_false)
            }
            #[inline(always)]
            fn all(mask: Self) -> bool {
                mask.all()
            }
            #[inline(always)]
            fn any(mask: Self) -> bool {
                mask.any()
            }
        }
    };
}

#[cfg(feature = "lanes")]
wide_lane!(wide::f64x4);
#[cfg(feature = "lanes")]
wide_lane!(wide::f64x8);

/// avr-libc's `libm.a`, where `double` is a 32-bit float.
#[cfg(feature = "avr-libc")]
mod avr_libc {
    extern "C" {
        pub fn sin(x: f32) -> f32;
        pub fn cos(x: f32) -> f32;
        pub fn asin(x: f32) -> f32;
        pub fn exp(x: f32) -> f32;
        pub fn sqrt(x: f32) -> f32;
        pub fn atan2(y: f32, x: f32) -> f32;
    }
}

/// sign(v) with sign(0) = 0 (and sign(NaN) = 0), as used by the switching terms of (28)/(29).
#[inline]
pub fn sign<F: Real>(v: F) -> F {
    scaled_sign(F::one(), v)
}

/// k·sign(v), chosen rather than multiplied (a multiply is a subroutine on
/// an 8-bit microcontroller).
#[inline]
pub fn scaled_sign<F: Real>(k: F, v: F) -> F {
    if v > F::zero() {
        k
    } else if v < F::zero() {
        -k
    } else {
        F::zero()
    }
}

/// φ1(z) = (eᶻ − 1)/z with φ1(0) = 1: the weight of exponential Euler.
///
/// Uses only [`Real::exponential`] (avr-libc has no `expm1`): for |z| < 0.01
/// the series 1 + z/2 + z²/6 + z³/24 + z⁴/120 (remainder < |z|⁵/720 < 1.4e-13); above, the
/// quotient, whose cancellation costs at most ε/|z| (2e-14 in f64, 1.2e-5 in f32).
///
/// For z below ln(2⁻²⁵) ≈ −17.3 in f32 (ln(2⁻⁵⁴) ≈ −37.4 in f64), eᶻ is less
/// than half the spacing of floats just below 1, so eᶻ − 1 rounds to −1 and
/// the quotient is −1/z bit for bit: the exponential is skipped (it is the
/// dearest call of the estimator on a microcontroller, and with the paper's
/// gains z = −ΓPT is about −100 once P has built up).
#[inline]
pub fn phi1<F: Real>(z: F) -> F {
    let negligible = if F::epsilon() > F::of(1e-10) {
        F::of(-17.5)
    } else {
        F::of(-37.5)
    };
    if z < negligible {
        -F::one() / z
    } else if z.abs() < F::of(0.01) {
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

    /// The bit tests agree with the float ones on every class of value.
    #[test]
    fn bit_tests_match_the_float_ones() {
        fn check<F: Real>(extra: [F; 2]) {
            let values = [
                F::zero(),
                -F::zero(),
                F::one(),
                -F::max_value(),
                F::max_value(),
                F::min_positive_value(),
                F::infinity(),
                F::neg_infinity(),
                F::nan(),
                -F::nan(),
                extra[0],
                extra[1],
            ];
            let limits = [F::zero(), F::one(), F::of(1e6), F::max_value(), extra[0]];
            for &v in &values {
                assert_eq!(v.finite(), Float::is_finite(v), "{v:?}");
                for &l in &limits {
                    assert_eq!(v.within(l), v.abs() <= l, "{v:?} {l:?}");
                }
            }
        }
        // The smallest subnormal and a large finite value of each width.
        check([1e-45f32, -3.4e38]);
        check([5e-324f64, -1e300]);
    }

    /// Past the cut, −1/z equals the quotient (eᶻ − 1)/z bit for bit.
    #[test]
    fn phi1_skips_only_a_negligible_exponential() {
        for &z in &[-17.6f32, -18.0, -25.0, -100.0, -3.0e4] {
            assert_eq!(phi1(z), (z.exp() - 1.0) / z, "f32 z={z}");
        }
        for &z in &[-37.6f64, -38.0, -60.0, -250.0, -1.0e6] {
            assert_eq!(phi1(z), (z.exp() - 1.0) / z, "f64 z={z}");
        }
        // Just above the cut the exponential still counts.
        assert_ne!(f32::exp(-17.0) - 1.0, -1.0);
        assert_ne!(f64::exp(-37.0) - 1.0, -1.0);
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
