//! Three-vectors, 3×3 matrices and unit quaternions as plain arrays: the few
//! operations the 3D plant needs, inlined and allocation-free. Each is
//! generic over [`Lane`]: on `f64` one robot, on `wide::f64x8` the batch
//! engine's eight (the same operations in the same order either way).

use spherebot_core::Lane;

/// A vector in ℝ³ (of `f64`, or of lanes).
pub type Vec3<T = f64> = [T; 3];
/// A 3×3 matrix, row-major: `m[i][j]` is row i, column j.
pub type Mat3<T = f64> = [[T; 3]; 3];
/// A unit quaternion (w, x, y, z) rotating body-frame vectors into the world frame.
pub type Quat<T = f64> = [T; 4];

/// The identity rotation.
pub const IDENTITY: Quat = [1.0, 0.0, 0.0, 0.0];
/// World up, ẑ.
pub const UP: Vec3 = [0.0, 0.0, 1.0];

/// `v` in every lane.
#[inline(always)]
pub fn splat<T: Lane, const N: usize>(v: [f64; N]) -> [T; N] {
    v.map(T::splat)
}

/// a + b.
#[inline(always)]
pub fn add<T: Lane>(a: Vec3<T>, b: Vec3<T>) -> Vec3<T> {
    [a[0] + b[0], a[1] + b[1], a[2] + b[2]]
}

/// a − b.
#[inline(always)]
pub fn sub<T: Lane>(a: Vec3<T>, b: Vec3<T>) -> Vec3<T> {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}

/// s·a.
#[inline(always)]
pub fn scale<T: Lane>(s: T, a: Vec3<T>) -> Vec3<T> {
    [s * a[0], s * a[1], s * a[2]]
}

/// a · b.
#[inline(always)]
pub fn dot<T: Lane>(a: Vec3<T>, b: Vec3<T>) -> T {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

/// a × b.
#[inline(always)]
pub fn cross<T: Lane>(a: Vec3<T>, b: Vec3<T>) -> Vec3<T> {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}

/// |a|.
#[inline(always)]
pub fn norm<T: Lane>(a: Vec3<T>) -> T {
    dot(a, a).sqrt_each()
}

/// m·v.
#[inline(always)]
pub fn mat_vec<T: Lane>(m: &Mat3<T>, v: Vec3<T>) -> Vec3<T> {
    [dot(m[0], v), dot(m[1], v), dot(m[2], v)]
}

/// mᵀ·v.
#[inline(always)]
pub fn mat_t_vec<T: Lane>(m: &Mat3<T>, v: Vec3<T>) -> Vec3<T> {
    [
        m[0][0] * v[0] + m[1][0] * v[1] + m[2][0] * v[2],
        m[0][1] * v[0] + m[1][1] * v[1] + m[2][1] * v[2],
        m[0][2] * v[0] + m[1][2] * v[1] + m[2][2] * v[2],
    ]
}

/// a·b.
#[inline(always)]
pub fn mat_mul<T: Lane>(a: &Mat3<T>, b: &Mat3<T>) -> Mat3<T> {
    core::array::from_fn(|i| {
        core::array::from_fn(|j| a[i][0] * b[0][j] + a[i][1] * b[1][j] + a[i][2] * b[2][j])
    })
}

/// Column j of m.
#[inline(always)]
pub fn column<T: Lane>(m: &Mat3<T>, j: usize) -> Vec3<T> {
    [m[0][j], m[1][j], m[2][j]]
}

/// r·i·rᵀ: a body-frame inertia tensor `i` expressed in the world frame.
#[inline(always)]
pub fn rotate_tensor<T: Lane>(r: &Mat3<T>, i: &Mat3<T>) -> Mat3<T> {
    let ri = mat_mul(r, i);
    core::array::from_fn(|a| {
        core::array::from_fn(|b| ri[a][0] * r[b][0] + ri[a][1] * r[b][1] + ri[a][2] * r[b][2])
    })
}

/// The rotation matrix of a unit quaternion.
#[inline(always)]
pub fn quat_to_mat<T: Lane>(q: Quat<T>) -> Mat3<T> {
    let [w, x, y, z] = q;
    let (one, two) = (T::splat(1.0), T::splat(2.0));
    [
        [
            one - two * (y * y + z * z),
            two * (x * y - w * z),
            two * (x * z + w * y),
        ],
        [
            two * (x * y + w * z),
            one - two * (x * x + z * z),
            two * (y * z - w * x),
        ],
        [
            two * (x * z - w * y),
            two * (y * z + w * x),
            one - two * (x * x + y * y),
        ],
    ]
}

/// The Hamilton product p ⊗ q (rotate by q, then by p).
#[inline(always)]
pub fn quat_mul<T: Lane>(p: Quat<T>, q: Quat<T>) -> Quat<T> {
    [
        p[0] * q[0] - p[1] * q[1] - p[2] * q[2] - p[3] * q[3],
        p[0] * q[1] + p[1] * q[0] + p[2] * q[3] - p[3] * q[2],
        p[0] * q[2] - p[1] * q[3] + p[2] * q[0] + p[3] * q[1],
        p[0] * q[3] + p[1] * q[2] - p[2] * q[1] + p[3] * q[0],
    ]
}

/// The rotation by `angle` about the unit `axis`.
#[inline]
pub fn quat_axis_angle(axis: Vec3, angle: f64) -> Quat {
    let (s, c) = (0.5 * angle).sin_cos();
    [c, s * axis[0], s * axis[1], s * axis[2]]
}

/// q̇ = ½ (0, ω) ⊗ q for the world-frame angular velocity ω.
#[inline(always)]
pub fn quat_rate<T: Lane>(q: Quat<T>, omega: Vec3<T>) -> Quat<T> {
    let p = quat_mul([T::splat(0.0), omega[0], omega[1], omega[2]], q);
    let half = T::splat(0.5);
    [half * p[0], half * p[1], half * p[2], half * p[3]]
}

/// q / |q|.
#[inline(always)]
pub fn quat_normalize<T: Lane>(q: Quat<T>) -> Quat<T> {
    let n = (q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3]).sqrt_each();
    [q[0] / n, q[1] / n, q[2] / n, q[3] / n]
}

/// The rotation about body x̂ by `angle`: rows (1, 0, 0), (0, c, −s), (0, s, c).
#[inline(always)]
pub fn rot_x<T: Lane>(angle: T) -> Mat3<T> {
    let (s, c) = angle.sin_cos_each();
    let (zero, one) = (T::splat(0.0), T::splat(1.0));
    [[one, zero, zero], [zero, c, -s], [zero, s, c]]
}

/// The rotation about body −ŷ by `angle` (it swings −ẑ towards +x̂).
#[inline(always)]
pub fn rot_neg_y<T: Lane>(angle: T) -> Mat3<T> {
    let (s, c) = angle.sin_cos_each();
    let (zero, one) = (T::splat(0.0), T::splat(1.0));
    [[c, zero, -s], [zero, one, zero], [s, zero, c]]
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The matrix of a quaternion product is the product of the matrices, and
    /// the elementary rotations agree with their axis–angle quaternions.
    #[test]
    fn quaternion_algebra_matches_matrices() {
        let p: Quat = quat_normalize([0.3, -0.4, 0.5, 0.2]);
        let q: Quat = quat_normalize([0.9, 0.1, -0.2, 0.3]);
        let a = quat_to_mat(quat_mul(p, q));
        let b = mat_mul(&quat_to_mat(p), &quat_to_mat(q));
        for i in 0..3 {
            for j in 0..3 {
                assert!((a[i][j] - b[i][j]).abs() < 1e-15);
            }
        }
        let x = quat_to_mat(quat_axis_angle([1.0, 0.0, 0.0], 0.7));
        let y = quat_to_mat(quat_axis_angle([0.0, -1.0, 0.0], 0.7));
        for i in 0..3 {
            for j in 0..3 {
                assert!((x[i][j] - rot_x(0.7f64)[i][j]).abs() < 1e-15);
                assert!((y[i][j] - rot_neg_y(0.7f64)[i][j]).abs() < 1e-15);
            }
        }
        // rot_neg_y swings the downward rod forward (+x).
        let rod = mat_vec(&rot_neg_y(0.3f64), [0.0, 0.0, -1.0]);
        assert!((rod[0] - 0.3f64.sin()).abs() < 1e-16 && rod[0] > 0.0);
    }
}
