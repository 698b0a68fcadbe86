//! Physics verification of the planar model (5)–(7)/(11)–(13), the projection
//! (14) and the coupled plant, against closed forms written here independently
//! of the library (Cramer's rule on the mass-matrix form, the determinant
//! identity, the static equilibrium sin q = Ξ/(mp g L), an algebraic solution
//! of (14)).
//!
//! Conventions (ERRATA "The model is right"): per subsystem, shell angle p and
//! pendulum angle q, with a = (5Ms+3mp)R²/3, b = mp R L, c = mp L², d = mp g L,
//!
//! ```text
//! a p̈ + b cos q q̈ − b q̇² sin q + Ξ = τ
//! b cos q p̈ + c q̈ + d sin q       = τ
//! ```
//!
//! Random states come from a fixed-seed SplitMix64, so every run is the same.

use spherebot_core::model::Subsystem;
use spherebot_core::projection::projected_lengths;
use spherebot_core::{Plant, Problem, RobotParams};

/// f64 unit roundoff 2⁻⁵³.
const U64: f64 = f64::EPSILON / 2.0;
/// f32 unit roundoff 2⁻²⁴.
const U32: f64 = f32::EPSILON as f64 / 2.0;

/// SplitMix64: a tiny deterministic generator (no dependency needed).
struct Rng(u64);

impl Rng {
    fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }
    /// Uniform in [0, 1).
    fn unit(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 / (1u64 << 53) as f64
    }
    /// Uniform in (lo, hi) (the endpoints have probability ~0).
    fn range(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * self.unit()
    }
}

fn section4() -> RobotParams<f64> {
    RobotParams::section4()
}

/// Closed-form coefficients (a, b, c, d) of the conventions above.
fn coeffs(p: &RobotParams<f64>, len: f64) -> (f64, f64, f64, f64) {
    let (ms, mp, r, g) = (p.shell_mass, p.pendulum_mass, p.shell_radius, p.gravity);
    (
        (5.0 * ms + 3.0 * mp) * r * r / 3.0,
        mp * r * len,
        mp * len * len,
        mp * g * len,
    )
}

/// Solves the mass-matrix form by Cramer's rule.
///
/// Returns ((p̈, q̈), (scale_p, scale_q)) where scale is the same expression
/// with every term replaced by its absolute value: the size of the rounding
/// error any evaluation order can make, used to normalise errors so that a
/// near-cancellation (e.g. β1 = 0 at cos q = L/R) is not mistaken for a bug.
fn cramer(
    p: &RobotParams<f64>,
    len: f64,
    q: f64,
    qd: f64,
    tau: f64,
    xi: f64,
) -> ((f64, f64), (f64, f64)) {
    let (a, b, c, d) = coeffs(p, len);
    let (s, co) = (q.sin(), q.cos());
    let m12 = b * co;
    // Right-hand sides once the Coriolis and gravity terms move across.
    let r1 = tau - xi + b * qd * qd * s;
    let r2 = tau - d * s;
    let det = a * c - m12 * m12;
    let pdd = (c * r1 - m12 * r2) / det;
    let qdd = (a * r2 - m12 * r1) / det;
    let r1s = tau.abs() + xi.abs() + (b * qd * qd * s).abs();
    let r2s = tau.abs() + (d * s).abs();
    let sp = (c * r1s + m12.abs() * r2s) / det;
    let sq = (a * r2s + m12.abs() * r1s) / det;
    ((pdd, qdd), (sp, sq))
}

/// Relative difference |x − y| / |y| (|y| > 0 required).
fn rel(x: f64, y: f64) -> f64 {
    (x - y).abs() / y.abs()
}

// ---------------------------------------------------------------------------
// 1. Explicit form (7)/(13) = inverse of the mass-matrix form (5)/(11).
// ---------------------------------------------------------------------------

#[test]
fn explicit_form_equals_cramer_solve_of_mass_matrix_form() {
    let params = section4();
    let mut rng = Rng(0x5EED_0001);
    let mut worst = 0.0f64;
    let mut worst_plain = 0.0f64;
    for _ in 0..5000 {
        let len = rng.range(0.02, 0.094);
        let q = rng.range(-1.5, 1.5);
        let qd = rng.range(-10.0, 10.0);
        let tau = rng.range(-5.0, 5.0);
        let xi = rng.range(-5.0, 5.0);
        let sub = Subsystem::new(&params, len);
        let (pdd, qdd) = sub.terms(q, qd).accelerations(tau, xi);
        let ((pdd_ref, qdd_ref), (sp, sq)) = cramer(&params, len, q, qd, tau, xi);
        let e = ((pdd - pdd_ref).abs() / sp).max((qdd - qdd_ref).abs() / sq);
        worst = worst.max(e);
        // Plain relative error where the result is not a near-cancellation.
        if pdd_ref.abs() > 1e-3 * sp && qdd_ref.abs() > 1e-3 * sq {
            worst_plain = worst_plain.max(rel(pdd, pdd_ref).max(rel(qdd, qdd_ref)));
        }
    }
    println!(
        "explicit vs Cramer: max error/scale {worst:.3e}, max plain relative {worst_plain:.3e}"
    );
    // Both sides are ~10 roundings of terms bounded by `scale`; the D division
    // costs at most ac/D ≤ 2.6 more: ≲ 60u ≈ 7e-15, 1e-12 leaves ample margin.
    assert!(worst <= 1e-12, "error/scale {worst:e}");
    // Away from cancellation the plain relative error obeys the same bound
    // amplified by at most 1e3 (the filter above): still ≤ 1e-12 in practice.
    assert!(worst_plain <= 1e-12, "plain relative {worst_plain:e}");
}

#[test]
fn explicit_form_equals_cramer_for_random_parameters() {
    // The identity holds for any positive parameters, not only section 4: this
    // catches a section-4 constant hard-coded in the library.
    let mut rng = Rng(0x5EED_0002);
    let mut worst = 0.0f64;
    for _ in 0..2000 {
        let params = RobotParams {
            shell_mass: rng.range(0.5, 10.0),
            pendulum_mass: rng.range(0.5, 20.0),
            shell_radius: rng.range(0.05, 0.5),
            pendulum_length: 0.1,
            gravity: rng.range(1.0, 20.0),
        };
        let len = rng.range(0.2, 0.9) * params.shell_radius;
        let (q, qd) = (rng.range(-1.5, 1.5), rng.range(-10.0, 10.0));
        let (tau, xi) = (rng.range(-5.0, 5.0), rng.range(-5.0, 5.0));
        let (pdd, qdd) = Subsystem::new(&params, len)
            .terms(q, qd)
            .accelerations(tau, xi);
        let ((pr, qr), (sp, sq)) = cramer(&params, len, q, qd, tau, xi);
        worst = worst.max(((pdd - pr).abs() / sp).max((qdd - qr).abs() / sq));
    }
    println!("explicit vs Cramer, random parameters: max error/scale {worst:.3e}");
    // Same rounding argument; ac/D = 1 + 3mp/(5Ms) ≤ 121 here, so ≲ 1e-12.
    assert!(worst <= 1e-12, "error/scale {worst:e}");
}

#[test]
fn coefficients_mass_matrix_and_determinant_identity() {
    let params = section4();
    let mut rng = Rng(0x5EED_0003);
    let mut worst_det = 0.0f64;
    for _ in 0..2000 {
        let len = rng.range(0.02, 0.094);
        let q = rng.range(-1.5, 1.5);
        let sub = Subsystem::new(&params, len);
        let (a, b, c, d) = coeffs(&params, len);
        // Same closed forms, at most a different association: 2u ≈ 4.4e-16.
        for (got, want) in [(sub.a, a), (sub.b, b), (sub.c, c), (sub.d, d)] {
            assert!(rel(got, want) <= 4.0 * U64, "{got} vs {want}");
        }
        let m = sub.mass_matrix(q);
        assert!(rel(m[0][0], a) <= 4.0 * U64);
        assert!(rel(m[0][1], b * q.cos()) <= 4.0 * U64);
        assert_eq!(m[0][1], m[1][0], "M must be symmetric");
        assert!(rel(m[1][1], c) <= 4.0 * U64);

        // D = ac − b²cos²q = mp L²R²(5/3·Ms + mp sin²q) > 0.
        let det = m[0][0] * m[1][1] - m[0][1] * m[1][0];
        let (ms, mp, r) = (params.shell_mass, params.pendulum_mass, params.shell_radius);
        let closed = mp * len * len * r * r * (5.0 / 3.0 * ms + mp * q.sin().powi(2));
        assert!(closed > 0.0 && det > 0.0);
        worst_det = worst_det.max(rel(det, closed));
    }
    println!("determinant identity: max relative {worst_det:.3e}");
    // ac − b²cos²q cancels by at most ac/D = 13/5 = 2.6: ≲ 2.6·6u ≈ 3.5e-15.
    assert!(worst_det <= 1e-14, "{worst_det:e}");
}

// ---------------------------------------------------------------------------
// 2. Static equilibrium (16): sin q = Ξ/(mp g L), τ = Ξ, q̇ = 0.
// ---------------------------------------------------------------------------

#[test]
fn equilibrium_has_zero_accelerations() {
    let params = section4();
    let l = params.pendulum_length;
    let sub = Subsystem::new(&params, l);
    let d = params.pendulum_mass * params.gravity * l;
    let xi_x_exact = params.shell_mass * params.gravity * 47.0 / 375.0;
    for xi in [3.6887, xi_x_exact, 0.0, 1.0, -2.5, 0.5, 7.0, -7.3] {
        let q = (xi / d).asin();
        // Residual: p̈ = bcos q (d sin q − Ξ)/D, q̈ = a(Ξ − d sin q)/D at most
        // ~12·|Ξ|·few u ≈ 1e-14 while the terms themselves are ~20: 1e-12
        // is ~200 ulps of the individual terms.
        let (pdd, qdd) = sub.terms(q, 0.0).accelerations(xi, xi);
        assert!(
            pdd.abs() <= 1e-12 && qdd.abs() <= 1e-12,
            "Ξ={xi}: {pdd:e} {qdd:e}"
        );
        // The library's own equilibrium angle agrees with asin (same function;
        // up to a few ulps if it computed the ratio differently).
        let (qe, clamped) = sub.equilibrium_angle(xi);
        assert!(!clamped, "Ξ={xi} should not clamp");
        assert!(
            (qe - q).abs() <= 4.0 * U64 * (1.0 + q.abs()) / q.cos(),
            "{qe} vs {q}"
        );
        // Through the coupled plant, for any constant shell rate: with γ = 0
        // the balance length is l2 = l; ζ = 0 gives l1 = l for Σ_Y likewise.
        let plant = Plant::new(params);
        for shell_rate in [0.0, 0.5, -3.0, 20.0] {
            let xb = [1.0, shell_rate, q, 0.0, 0.0, 0.0, 0.0, 0.0];
            let f = plant.derivative(&xb, [xi, 0.0], [xi, 0.0]);
            assert_eq!(f[0], shell_rate);
            assert!(f[1].abs() <= 1e-12 && f[3].abs() <= 1e-12, "{f:?}");
            let xv = [0.0, 0.0, 0.0, 0.0, -2.0, shell_rate, q, 0.0];
            let f = plant.derivative(&xv, [0.0, xi], [0.0, xi]);
            assert_eq!(f[4], shell_rate);
            assert!(f[5].abs() <= 1e-12 && f[7].abs() <= 1e-12, "{f:?}");
        }
    }
    // Equilibrium only where τ = Ξ: with τ ≠ Ξ the shell must accelerate.
    let q = (1.0f64 / d).asin();
    let (pdd, _) = sub.terms(q, 0.0).accelerations(1.5, 1.0);
    assert!(pdd.abs() > 0.1, "{pdd}");
}

#[test]
fn section4_eccentric_torque_gives_thirty_degrees() {
    let params = section4();
    let xi_x = params.shell_mass * params.gravity * 47.0 / 375.0;
    // 3·9.81·47/375 = 3.68856: the paper's 3.6887 is this rounded.
    assert!((xi_x - 3.688_56).abs() < 1e-12, "{xi_x}");
    assert!((xi_x - 3.6887).abs() < 2e-4);
    let l = params.pendulum_length;
    // Ξx/(mp g l) = 3·47/(375·8·0.094) = 141/282 = 1/2 exactly in the reals.
    let ratio = xi_x / (params.pendulum_mass * params.gravity * l);
    assert!((ratio - 0.5).abs() <= 4.0 * U64, "{ratio}");
    let (q, clamped) = Subsystem::new(&params, l).equilibrium_angle(xi_x);
    assert!(!clamped);
    // asin(½ + δ) = π/6 + δ/cos(π/6), δ ≲ 4u: error ≲ 5u·(2/√3) ≈ 1.3e-15.
    assert!((q - core::f64::consts::FRAC_PI_6).abs() <= 1e-14, "{q}");
    // The rounded 3.6887 is 1.9e-5 relative larger: q a little above π/6, and
    // the difference is the derivative 1/(d cos q) times the torque offset.
    let (q_rounded, _) = Subsystem::new(&params, l).equilibrium_angle(3.6887);
    let predicted = (3.6887 - xi_x)
        / (params.pendulum_mass * params.gravity * l)
        / core::f64::consts::FRAC_PI_6.cos();
    // Second-order term of asin is ~δ²·tan/2 ≈ 1e-10 for δ = 2e-5.
    assert!(((q_rounded - q) - predicted).abs() < 1e-9);
}

#[test]
fn equilibrium_angle_clamps_and_flags() {
    let params = section4();
    let sub = Subsystem::new(&params, params.pendulum_length);
    let half_pi = core::f64::consts::FRAC_PI_2;
    // |Ξ| ≥ d has no static angle: clamp to ±π/2 and flag it.
    for (xi, want) in [
        (sub.d, half_pi),
        (-sub.d, -half_pi),
        (1.5 * sub.d, half_pi),
        (-10.0 * sub.d, -half_pi),
        (f64::INFINITY, half_pi),
        (f64::NEG_INFINITY, -half_pi),
    ] {
        let (q, clamped) = sub.equilibrium_angle(xi);
        assert!(clamped, "Ξ={xi} must be flagged");
        assert_eq!(q, want, "Ξ={xi}");
    }
    // NaN is flagged and returns a finite angle (0), never NaN.
    let (q, clamped) = sub.equilibrium_angle(f64::NAN);
    assert!(clamped && q == 0.0, "{q} {clamped}");
    // Just inside the range: not flagged, |q| < π/2.
    for xi in [sub.d * (1.0 - 1e-9), -sub.d * (1.0 - 1e-9), 0.0] {
        let (q, clamped) = sub.equilibrium_angle(xi);
        assert!(!clamped && q.abs() < half_pi, "Ξ={xi}: {q} {clamped}");
    }
}

// ---------------------------------------------------------------------------
// 3. Projection constraint (14).
// ---------------------------------------------------------------------------

#[test]
fn projected_lengths_satisfy_constraint_14() {
    let l = 0.094;
    let mut rng = Rng(0x5EED_0004);
    let (mut worst1, mut worst2, mut worst_alg) = (0.0f64, 0.0f64, 0.0f64);
    for _ in 0..5000 {
        let zeta = rng.range(-1.5, 1.5);
        let gamma = rng.range(-1.5, 1.5);
        let p = projected_lengths(l, zeta, gamma);
        let (l1, l2) = (p.velocity, p.balance);
        assert!(l1 > 0.0 && l2 > 0.0 && l1 <= l * (1.0 + 4.0 * U64) && l2 <= l * (1.0 + 4.0 * U64));

        // First line: l1 cos γ = l2 cos ζ. Both sides are l cos ζ cos γ/N with
        // ~4 roundings each (plus 1 ulp if the library's cos differs): ≤ 1e-15.
        let lhs = l1 * gamma.cos();
        let rhs = l2 * zeta.cos();
        worst1 = worst1.max(rel(lhs, rhs));

        // Second line: l1² + (l2 sin ζ)² = l². The library's N² = 1 − s², with
        // s = sin ζ sin γ, cancels: its rounding (~3u·s²) is amplified by
        // 1/(1 − s²) ≤ 1/(1 − sin⁴1.5) ≈ 100, so the tolerance is
        // 8u/(1 − s²) (≈ 1e-15 away from the corner |ζ|, |γ| → 1.5).
        let s = zeta.sin() * gamma.sin();
        let tol = 8.0 * U64 / (1.0 - s * s);
        let e2 = rel(l1 * l1 + (l2 * zeta.sin()).powi(2), l * l);
        assert!(e2 <= tol, "ζ={zeta} γ={gamma}: {e2:e} > {tol:e}");
        worst2 = worst2.max(e2 * (1.0 - s * s));

        // Independent algebraic solution of (14): from the first line
        // l1 = l2 cos ζ/cos γ; into the second, l2²(cos²ζ/cos²γ + sin²ζ) = l²,
        // i.e. l2 = l cos γ/√(cos²ζ + sin²ζ cos²γ) (a sum of squares: no
        // cancellation), and symmetrically for l1.
        let (sz, cz, sg, cg) = (zeta.sin(), zeta.cos(), gamma.sin(), gamma.cos());
        let l2_ref = l * cg / (cz * cz + sz * sz * cg * cg).sqrt();
        let l1_ref = l * cz / (cg * cg + sg * sg * cz * cz).sqrt();
        worst_alg = worst_alg
            .max(rel(l1, l1_ref) * (1.0 - s * s))
            .max(rel(l2, l2_ref) * (1.0 - s * s));
        // Same 1/(1 − s²) amplification of the library's N; ~half of it after √.
        assert!(
            rel(l1, l1_ref) <= tol && rel(l2, l2_ref) <= tol,
            "ζ={zeta} γ={gamma}"
        );
    }
    println!(
        "(14): line 1 max rel {worst1:.3e}; line 2 max rel·(1−s²) {worst2:.3e}; \
         vs algebraic solution max rel·(1−s²) {worst_alg:.3e}"
    );
    assert!(worst1 <= 1e-15, "{worst1:e}");
}

#[test]
fn projected_lengths_special_angles() {
    let l = 0.094;
    // Upright: both projections are the full length, exactly (N = 1).
    let p = projected_lengths(l, 0.0, 0.0);
    assert_eq!((p.velocity, p.balance), (l, l));
    // From (14) with ζ = 0: the first line is l1 cos γ = l2 and the second
    // l1² = l², so l1 = l, l2 = l cos γ. Symmetrically γ = 0 gives
    // l1 = l cos ζ, l2 = l.
    let mut rng = Rng(0x5EED_0005);
    for _ in 0..1000 {
        let ang = rng.range(-1.5, 1.5);
        let p = projected_lengths(l, 0.0, ang);
        // sin 0 = 0 makes N = 1 exactly: at most the single rounding of l·cos.
        assert!(rel(p.velocity, l) <= U64, "ζ=0 γ={ang}: l1={}", p.velocity);
        assert!(rel(p.balance, l * ang.cos()) <= 2.0 * U64, "ζ=0 γ={ang}");
        let p = projected_lengths(l, ang, 0.0);
        assert!(rel(p.balance, l) <= U64, "γ=0 ζ={ang}: l2={}", p.balance);
        assert!(rel(p.velocity, l * ang.cos()) <= 2.0 * U64, "γ=0 ζ={ang}");
        // Even in each angle, and swapping ζ ↔ γ swaps l1 ↔ l2.
        let other = rng.range(-1.5, 1.5);
        let p = projected_lengths(l, ang, other);
        let m = projected_lengths(l, -ang, -other);
        let s = projected_lengths(l, other, ang);
        assert!(rel(m.velocity, p.velocity) <= 2.0 * U64 && rel(m.balance, p.balance) <= 2.0 * U64);
        assert!(rel(s.velocity, p.balance) <= 4.0 * U64 && rel(s.balance, p.velocity) <= 4.0 * U64);
    }
}

// ---------------------------------------------------------------------------
// 4. Coupled plant = two subsystems with L = l2 (Σ_X) and L = l1 (Σ_Y).
// ---------------------------------------------------------------------------

fn random_state(rng: &mut Rng) -> [f64; 8] {
    [
        rng.range(-10.0, 10.0),
        rng.range(-5.0, 5.0),
        rng.range(-1.5, 1.5),
        rng.range(-8.0, 8.0),
        rng.range(-10.0, 10.0),
        rng.range(-5.0, 5.0),
        rng.range(-1.5, 1.5),
        rng.range(-8.0, 8.0),
    ]
}

#[test]
fn coupled_plant_is_two_projected_subsystems() {
    let params = section4();
    let plant = Plant::new(params);
    let l = params.pendulum_length;
    let mut rng = Rng(0x5EED_0006);
    let (mut worst_lib, mut worst_ind) = (0.0f64, 0.0f64);
    for _ in 0..3000 {
        let x = random_state(&mut rng);
        let tau = [rng.range(-5.0, 5.0), rng.range(-5.0, 5.0)];
        let xi = [rng.range(-5.0, 5.0), rng.range(-5.0, 5.0)];
        let f = plant.derivative(&x, tau, xi);
        // Kinematic rows: ẋ1 = x2, ẋ3 = x4, ẋ5 = x6, ẋ7 = x8 exactly.
        assert_eq!([f[0], f[2], f[4], f[6]], [x[1], x[3], x[5], x[7]]);

        // Composition from the library's projection and Subsystem (both
        // verified above): Σ_X with L = l2 at (x3, x4), Σ_Y with L = l1 at (x7, x8).
        let p = projected_lengths(l, x[2], x[6]);
        let bx = Subsystem::new(&params, p.balance).terms(x[2], x[3]);
        let by = Subsystem::new(&params, p.velocity).terms(x[6], x[7]);
        let (x2d, x4d) = bx.accelerations(tau[0], xi[0]);
        let (x6d, x8d) = by.accelerations(tau[1], xi[1]);

        // Fully independent: the algebraic solution of (14) and Cramer.
        let (sz, cz, sg, cg) = (x[2].sin(), x[2].cos(), x[6].sin(), x[6].cos());
        let l2 = l * cg / (cz * cz + sz * sz * cg * cg).sqrt();
        let l1 = l * cz / (cg * cg + sg * sg * cz * cz).sqrt();
        let ((r2, r4), (s2, s4)) = cramer(&params, l2, x[2], x[3], tau[0], xi[0]);
        let ((r6, r8), (s6, s8)) = cramer(&params, l1, x[6], x[7], tau[1], xi[1]);

        for (got, comp, ind, scale) in [
            (f[1], x2d, r2, s2),
            (f[3], x4d, r4, s4),
            (f[5], x6d, r6, s6),
            (f[7], x8d, r8, s8),
        ] {
            worst_lib = worst_lib.max((got - comp).abs() / scale);
            worst_ind = worst_ind.max((got - ind).abs() / scale);
        }
    }
    println!(
        "plant vs composition: max error/scale {worst_lib:.3e}; \
         vs independent Cramer + (14): {worst_ind:.3e}"
    );
    // Same arithmetic up to sin_cos vs sin/cos: a few ulps of the scale.
    assert!(worst_lib <= 1e-13, "{worst_lib:e}");
    // The length enters the accelerations as L^k (|k| ≤ 3 after division by
    // D), and its rounding is amplified ≤ 100 near |ζ|,|γ| = 1.5 (see (14)
    // test): ≲ 3·100·8u + Cramer's 60u ≈ 5e-13; 1e-11 is loose but still
    // 1e8 times smaller than swapping l1 ↔ l2 would give.
    assert!(worst_ind <= 1e-11, "{worst_ind:e}");
}

#[test]
fn plant_distinguishes_l1_from_l2() {
    // A state with ζ ≠ γ: swapping the lengths changes the accelerations by
    // O(1) relative, so the composition test above can fail.
    let params = section4();
    let plant = Plant::new(params);
    let x = [0.0, 0.1, 0.3, 0.2, 0.0, 0.2, 1.0, -0.4];
    let f = plant.derivative(&x, [0.5, 0.7], [0.2, 0.3]);
    let p = projected_lengths(params.pendulum_length, x[2], x[6]);
    assert!((p.velocity - p.balance).abs() > 0.01 * params.pendulum_length);
    let ((wrong, _), (scale, _)) = cramer(&params, p.velocity, x[2], x[3], 0.5, 0.2);
    assert!(
        (f[1] - wrong).abs() / scale > 1e-3,
        "l1/l2 indistinguishable here"
    );
}

#[test]
fn plant_energy_is_sum_of_projected_subsystem_energies() {
    let params = section4();
    let plant = Plant::new(params);
    let mut rng = Rng(0x5EED_0007);
    for _ in 0..1000 {
        let x = random_state(&mut rng);
        let p = projected_lengths(params.pendulum_length, x[2], x[6]);
        let e = |len: f64, pd: f64, q: f64, qd: f64| {
            let (a, b, c, d) = coeffs(&params, len);
            0.5 * a * pd * pd + b * q.cos() * pd * qd + 0.5 * c * qd * qd - d * q.cos()
        };
        let want = e(p.balance, x[1], x[2], x[3]) + e(p.velocity, x[5], x[6], x[7]);
        // Absolute terms up to ~½·0.4·25 ≈ 5; the sum is a handful of them.
        let scale = 0.5 * coeffs(&params, 0.094).0 * (x[1] * x[1] + x[5] * x[5]) + 20.0;
        assert!((plant.energy(&x) - want).abs() <= 1e-14 * scale);
    }
}

// ---------------------------------------------------------------------------
// 5. f32 and f64 agree to f32 precision.
// ---------------------------------------------------------------------------

#[test]
fn f32_agrees_with_f64() {
    // Parameters and inputs are generated in f32 and widened exactly, so the
    // two runs see identical numbers and differ only by arithmetic rounding.
    let p32 = RobotParams::<f32>::section4();
    let p64: RobotParams<f64> = p32.cast();
    let plant32 = Plant::new(p32);
    let plant64 = Plant::new(p64);
    let mut rng = Rng(0x5EED_0008);
    let (mut worst_terms, mut worst_plant) = (0.0f64, 0.0f64);
    for _ in 0..5000 {
        let x32: [f32; 8] = random_state(&mut rng).map(|v| v as f32);
        let x64 = x32.map(f64::from);
        let tau32 = [rng.range(-5.0, 5.0) as f32, rng.range(-5.0, 5.0) as f32];
        let xi32 = [rng.range(-5.0, 5.0) as f32, rng.range(-5.0, 5.0) as f32];
        let (tau64, xi64) = (tau32.map(f64::from), xi32.map(f64::from));

        let f32_ = plant32.derivative(&x32, tau32, xi32);
        let f64_ = plant64.derivative(&x64, tau64, xi64);
        let p = projected_lengths(f64::from(p32.pendulum_length), x64[2], x64[6]);
        let (_, (s2, s4)) = cramer(&p64, p.balance, x64[2], x64[3], tau64[0], xi64[0]);
        let (_, (s6, s8)) = cramer(&p64, p.velocity, x64[6], x64[7], tau64[1], xi64[1]);
        for (i, scale) in [(1, s2), (3, s4), (5, s6), (7, s8)] {
            worst_plant = worst_plant.max((f64::from(f32_[i]) - f64_[i]).abs() / scale);
        }
        for i in [0, 2, 4, 6] {
            assert_eq!(f64::from(f32_[i]), f64_[i]);
        }

        // Subsystem terms at a random length, entry by entry.
        let len32 = rng.range(0.02, 0.094) as f32;
        let t32 = Subsystem::new(&p32, len32).terms(x32[2], x32[3]);
        let t64 = Subsystem::new(&p64, f64::from(len32)).terms(x64[2], x64[3]);
        let (a, b, c, _) = coeffs(&p64, f64::from(len32));
        let bc = b * x64[2].cos();
        let det = a * c - bc * bc;
        // β1 = (c − b cos q)/D cancels where cos q = L/R; measure it against
        // (c + |b cos q|)/D, the size of what was rounded. The others have no
        // cancellation (f1, f2 are sums of like-signed terms for |q| < π/2).
        let pairs = [
            (t32.f1, t64.f1, t64.f1.abs()),
            (t32.f2, t64.f2, t64.f2.abs()),
            (t32.beta1, t64.beta1, (c + bc.abs()) / det),
            (t32.beta2, t64.beta2, t64.beta2.abs()),
            (t32.h1, t64.h1, t64.h1.abs()),
            (t32.h2, t64.h2, t64.h2.abs()),
        ];
        for (lo, hi, scale) in pairs {
            if scale > 0.0 {
                worst_terms = worst_terms.max((f64::from(lo) - hi).abs() / scale);
            }
        }
    }
    println!(
        "f32 vs f64: terms max error/scale {worst_terms:.3e} ({:.1} u32); \
         plant max error/scale {worst_plant:.3e} ({:.1} u32)",
        worst_terms / U32,
        worst_plant / U32
    );
    // Terms: ~10 f32 roundings (u = 6e-8) incl. sin/cos, times D's condition
    // ac/D ≤ 2.6: ≲ 2e-6; 1e-5 gives 5x margin.
    assert!(worst_terms <= 1e-5, "{worst_terms:e}");
    // Plant: additionally l1, l2 via N = √(1 − sin²ζ sin²γ), whose rounding is
    // amplified up to 1/(1 − sin⁴1.5) ≈ 100 at the corner, and L enters up to
    // the third power: ≲ 100·3·4u + 2e-6 ≈ 7e-5, hence 1e-4.
    assert!(worst_plant <= 1e-4, "{worst_plant:e}");
}

// ---------------------------------------------------------------------------
// 6. Parameter validation.
// ---------------------------------------------------------------------------

#[test]
fn validate_rejects_bad_fields_by_name() {
    let good = section4();
    assert_eq!(good.validate(), Ok(()));
    assert_eq!(RobotParams::<f32>::section4().validate(), Ok(()));
    type Setter = fn(&mut RobotParams<f64>, f64);
    let fields: [(&str, Setter); 5] = [
        ("shell_mass", |p, v| p.shell_mass = v),
        ("pendulum_mass", |p, v| p.pendulum_mass = v),
        ("shell_radius", |p, v| p.shell_radius = v),
        ("pendulum_length", |p, v| p.pendulum_length = v),
        ("gravity", |p, v| p.gravity = v),
    ];
    for (name, set) in fields {
        for (value, problem) in [
            (f64::NAN, Problem::NotFinite),
            (f64::INFINITY, Problem::NotFinite),
            (f64::NEG_INFINITY, Problem::NotFinite),
            (0.0, Problem::NotPositive),
            (-0.0, Problem::NotPositive),
            (-1.0, Problem::NotPositive),
        ] {
            let mut p = good;
            set(&mut p, value);
            let err = p.validate().expect_err(name);
            assert_eq!(err.field, name, "value {value}");
            assert_eq!(err.problem, problem, "{name} = {value}");
            assert!(err.to_string().contains(name));
        }
        // A tiny positive value is accepted.
        let mut p = good;
        set(&mut p, 1e-6);
        assert_eq!(p.validate(), Ok(()), "{name}");
    }
}
