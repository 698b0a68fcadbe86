//! The projection constraint (14): the equivalent pendulum lengths l1, l2.
//!
//! The pendulum of true length l is projected onto the planes of Σ_Y and Σ_X:
//!
//! ```text
//! l1 cos γ = l2 cos ζ
//! l1² + (l2 sin ζ)² = l²
//! ```
//!
//! For |ζ|, |γ| < π/2 its positive solution in tan-free form (ERRATA) is
//! N = √(1 − sin²ζ sin²γ), l1 = l cos ζ / N, l2 = l cos γ / N.

use crate::real::Lane;

/// l1 (velocity subsystem Σ_Y) and l2 (balance subsystem Σ_X) of (14).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ProjectedLengths<F> {
    /// l1: the pendulum length seen by Σ_Y (used in b_y, c_y, d_y of (13)).
    pub velocity: F,
    /// l2: the pendulum length seen by Σ_X (used in b_x, c_x, d_x of (7)).
    pub balance: F,
}

/// l1, l2 of (14) from sin and cos of ζ (balance pendulum, x3) and γ (velocity pendulum, x7).
#[inline]
pub fn projected_lengths_sc<F: Lane>(
    length: F,
    sin_zeta: F,
    cos_zeta: F,
    sin_gamma: F,
    cos_gamma: F,
) -> ProjectedLengths<F> {
    let s = sin_zeta * sin_gamma;
    // 1 − s² ≥ 1 − max(sin²) > 0 for angles inside (−π/2, π/2).
    let l_over_n = length / (F::splat(1.0) - s * s).sqrt_each();
    ProjectedLengths {
        velocity: l_over_n * cos_zeta,
        balance: l_over_n * cos_gamma,
    }
}

/// l1, l2 of (14) for ζ = x3 and γ = x7.
pub fn projected_lengths<F: Lane>(length: F, zeta: F, gamma: F) -> ProjectedLengths<F> {
    let (sz, cz) = zeta.sin_cos_each();
    let (sg, cg) = gamma.sin_cos_each();
    projected_lengths_sc(length, sz, cz, sg, cg)
}
