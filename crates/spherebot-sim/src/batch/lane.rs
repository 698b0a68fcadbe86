//! The lane type of the batch engine and its few helpers.

use wide::f64x8;

/// Runs stepped together.
pub const LANES: usize = 8;

/// Eight values, one per run.
pub(super) type V = f64x8;

/// A mask lane that holds (all bits set).
pub(super) const TRUE: f64 = f64::from_bits(u64::MAX);

/// Lane `i` of `v` set to `value`.
pub(super) fn with_lane(v: V, i: usize, value: f64) -> V {
    let mut a = v.to_array();
    a[i] = value;
    V::from(a)
}

/// The lanes set in a bitmask, in order.
pub(super) fn lanes_of(bits: u32) -> impl Iterator<Item = usize> {
    (0..LANES).filter(move |i| bits & (1 << i) != 0)
}
