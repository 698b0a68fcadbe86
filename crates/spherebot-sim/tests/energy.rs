//! Energy verification of the model under RK4.
//!
//! For one planar subsystem with frozen L the Lagrangian of ERRATA ("The model
//! is right") gives E = T + V,
//!
//! ```text
//! T = ½ a ṗ² + b cos q ṗ q̇ + ½ c q̇²,   V = −d cos q,
//! ```
//!
//! and the generalised force (τ − Ξ, τ) on (p, q), so dE/dt = τ(ṗ + q̇) − Ξṗ.
//! Everything below compares against these closed forms, written here.

use spherebot_core::model::Subsystem;
use spherebot_core::{Plant, RobotParams};
use spherebot_sim::integrator::rk4_step;

/// RK4 step of the tests, s.
const H: f64 = 1e-4;

fn section4() -> RobotParams<f64> {
    RobotParams::section4()
}

/// Closed-form (a, b, c, d) for pendulum length `len`.
fn coeffs(p: &RobotParams<f64>, len: f64) -> (f64, f64, f64, f64) {
    let (ms, mp, r, g) = (p.shell_mass, p.pendulum_mass, p.shell_radius, p.gravity);
    (
        (5.0 * ms + 3.0 * mp) * r * r / 3.0,
        mp * r * len,
        mp * len * len,
        mp * g * len,
    )
}

/// E(ṗ, q, q̇) in closed form.
fn energy(k: (f64, f64, f64, f64), pd: f64, q: f64, qd: f64) -> f64 {
    let (a, b, c, d) = k;
    0.5 * a * pd * pd + b * q.cos() * pd * qd + 0.5 * c * qd * qd - d * q.cos()
}

/// The power of the generalised force: τ(ṗ + q̇) − Ξṗ.
fn power(tau: f64, xi: f64, pd: f64, qd: f64) -> f64 {
    tau * (pd + qd) - xi * pd
}

/// The planar right-hand side [ṗ, p̈, q̇, q̈] from the library's explicit form.
fn planar_rhs(sub: Subsystem<f64>, tau: f64, xi: f64) -> impl Fn(f64, &[f64; 4]) -> [f64; 4] {
    move |_, x| {
        let (pdd, qdd) = sub.terms(x[2], x[3]).accelerations(tau, xi);
        [x[1], pdd, x[3], qdd]
    }
}

/// SplitMix64 for random states (deterministic).
struct Rng(u64);
impl Rng {
    fn range(&mut self, lo: f64, hi: f64) -> f64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^= z >> 31;
        lo + (hi - lo) * ((z >> 11) as f64 / (1u64 << 53) as f64)
    }
}

// ---------------------------------------------------------------------------
// 7. Conservation with frozen L, τ = Ξ = 0.
// ---------------------------------------------------------------------------

#[test]
fn frozen_length_subsystem_conserves_energy_under_rk4() {
    let params = section4();
    let l = params.pendulum_length;
    let k = coeffs(&params, l);
    let sub = Subsystem::new(&params, l);
    let f = planar_rhs(sub, 0.0, 0.0);
    let mut x = [0.0, 0.3, 1.0, 0.5];
    let e0 = energy(k, x[1], x[2], x[3]);
    // The library's energy is the same closed form (~1 ulp of the terms, ≤ 5).
    assert!((sub.energy(x[1], x[2], x[3]) - e0).abs() <= 1e-14);
    // The swing energy above the lowest possible (−d) is a stricter scale:
    // |E0| is dominated by the arbitrary V offset −d cos q.
    let swing = e0 + k.3;
    let mut drift = 0.0f64;
    let mut q_max = 0.0f64;
    let steps = (10.0 / H).round() as usize;
    for n in 0..steps {
        x = rk4_step(n as f64 * H, &x, H, &f);
        let e = energy(k, x[1], x[2], x[3]);
        drift = drift.max((e - e0).abs());
        q_max = q_max.max(x[2].abs());
    }
    println!(
        "frozen L, 10 s RK4 h=1e-4: E0 = {e0:.6} J, max |ΔE|/|E0| = {:.3e}, \
         max |ΔE|/(E0 + d) = {:.3e}, max |q| = {q_max:.3}",
        drift / e0.abs(),
        drift / swing
    );
    // The motion is non-trivial: the pendulum swings through ±1 rad.
    assert!(q_max >= 0.99, "{q_max}");
    // RK4's energy error per unit time is ~ω(hω)⁴ with ω ≈ √(ad/D) ≈ 28.5 s⁻¹
    // (hω ≈ 3e-3): ≲ 1e-10 relative over 10 s (measured ~4e-13: the error
    // oscillates rather than accumulating); roundoff of 1e5 steps ~1e-13.
    assert!(drift / e0.abs() <= 1e-9, "{:e}", drift / e0.abs());
    assert!(drift / swing <= 1e-9, "{:e}", drift / swing);
}

// ---------------------------------------------------------------------------
// 8. Power balance dE/dt = τ(ṗ + q̇) − Ξṗ.
// ---------------------------------------------------------------------------

#[test]
fn energy_rate_equals_power_along_rk4_trajectory() {
    let params = section4();
    let l = params.pendulum_length;
    let k = coeffs(&params, l);
    let (tau, xi) = (0.8, 0.5);
    let f = planar_rhs(Subsystem::new(&params, l), tau, xi);
    let mut xs = vec![[0.0, 0.3, 1.0, 0.5]];
    let steps = (5.0 / H).round() as usize;
    for n in 0..steps {
        let next = rk4_step(n as f64 * H, &xs[n], H, &f);
        xs.push(next);
    }
    let es: Vec<f64> = xs.iter().map(|x| energy(k, x[1], x[2], x[3])).collect();
    let ps: Vec<f64> = xs.iter().map(|x| power(tau, xi, x[1], x[3])).collect();
    let p_max = ps.iter().fold(0.0f64, |m, p| m.max(p.abs()));
    let e_max = es.iter().fold(0.0f64, |m, e| m.max(e.abs()));

    // (a) Over each pair of steps: ΔE = ∫P dt by Simpson's rule. Simpson's
    // error (2h)⁵/2880·|P⁗| ~ 1e-20·ω⁴P ≈ 1e-14·P·h and RK4's local error are
    // far below the roundoff floor of the difference, ~4u|E| ≈ 1e-14; 1e-12
    // absolute is ≈ 1e-8 of a step pair's ΔE ≈ 2h·P_max.
    let mut worst_pair = 0.0f64;
    let mut simpson_total = 0.0;
    for n in (0..steps - 1).step_by(2) {
        let integral = 2.0 * H / 6.0 * (ps[n] + 4.0 * ps[n + 1] + ps[n + 2]);
        simpson_total += integral;
        worst_pair = worst_pair.max((es[n + 2] - es[n] - integral).abs());
    }
    let de_total = es[steps - steps % 2] - es[0];
    let rel_total = (de_total - simpson_total).abs() / de_total.abs();

    // (b) Central difference (E(t+h) − E(t−h))/2h against P(t): truncation
    // h²/6·|E'''| ≈ (hω)²/6·P_scale ≈ 1.4e-6·P_scale, roundoff u|E|/h ≈ 1e-11.
    let mut worst_fd = 0.0f64;
    for n in 1..steps {
        let fd = (es[n + 1] - es[n - 1]) / (2.0 * H);
        worst_fd = worst_fd.max((fd - ps[n]).abs());
    }
    println!(
        "power balance over 5 s (τ={tau}, Ξ={xi}): max |E| {e_max:.3}, max |P| {p_max:.3}; \
         Simpson pair max |ΔE − ∫P| = {worst_pair:.3e} J; total ΔE = {de_total:.6} J, \
         rel. error {rel_total:.3e}; central difference max |dE/dt − P|/max|P| = {:.3e}",
        worst_fd / p_max
    );
    assert!(worst_pair <= 1e-12, "{worst_pair:e}");
    // The whole-run balance: 2.5e4 pairs of errors ≤ 1e-14 against ΔE ~ 1 J.
    assert!(rel_total <= 1e-9, "{rel_total:e}");
    // 1e-5 = ~7x the truncation estimate (1.4e-6) for P'' larger than ω²P.
    assert!(worst_fd <= 1e-5 * p_max, "{:e}", worst_fd / p_max);
    // The energy did change (the torque did work), so the test is not vacuous,
    // and a sign error in Ξ's power (2∫Ξṗ dt) would exceed the bound.
    let xi_work: f64 = xs.iter().map(|x| xi * x[1] * H).sum();
    assert!(
        de_total.abs() > 0.1 && xi_work.abs() > 0.1,
        "{de_total} {xi_work}"
    );
}

#[test]
fn instantaneous_energy_rate_is_gradient_dot_field() {
    // dE/dt = ∂E/∂ṗ·p̈ + ∂E/∂q·q̇ + ∂E/∂q̇·q̈ (∂E/∂p = 0), with
    //   ∂E/∂ṗ = aṗ + b cos q q̇,  ∂E/∂q = −b sin q ṗq̇ + d sin q,
    //   ∂E/∂q̇ = b cos q ṗ + c q̇,
    // and (p̈, q̈) from the library: must equal τ(ṗ + q̇) − Ξṗ.
    let params = section4();
    let mut rng = Rng(0x5EED_0009);
    let mut worst = 0.0f64;
    for _ in 0..5000 {
        let len = rng.range(0.02, 0.094);
        let (a, b, c, d) = coeffs(&params, len);
        let (pd, q, qd) = (
            rng.range(-5.0, 5.0),
            rng.range(-1.5, 1.5),
            rng.range(-8.0, 8.0),
        );
        let (tau, xi) = (rng.range(-5.0, 5.0), rng.range(-5.0, 5.0));
        let (pdd, qdd) = Subsystem::new(&params, len)
            .terms(q, qd)
            .accelerations(tau, xi);
        let (s, co) = (q.sin(), q.cos());
        let g_pd = a * pd + b * co * qd;
        let g_q = -b * s * pd * qd + d * s;
        let g_qd = b * co * pd + c * qd;
        let rate = g_pd * pdd + g_q * qd + g_qd * qdd;
        let want = power(tau, xi, pd, qd);
        // The three products cancel to the power: normalise by their sizes.
        let scale = (g_pd * pdd).abs() + (g_q * qd).abs() + (g_qd * qdd).abs();
        worst = worst.max((rate - want).abs() / scale);
    }
    println!("dE/dt = ∇E·f: max error/scale {worst:.3e}");
    // Accelerations carry ≲ 10u of their scale, the gradients ~4u: ≲ 3e-15
    // per product; 1e-12 is loose, while a wrong sign or term is O(1).
    assert!(worst <= 1e-12, "{worst:e}");
}

// ---------------------------------------------------------------------------
// 9. Coupled plant with the velocity pendulum hanging still.
// ---------------------------------------------------------------------------

#[test]
fn coupled_plant_with_velocity_pendulum_at_rest_is_planar_balance() {
    // At γ = γ̇ = 0, τy = Ξy = 0: f3 = f4 = 0 exactly (sin 0 = 0), so γ stays
    // 0, θ̇ stays constant, and (14) gives l2 = l cos 0/√(1 − 0) = l exactly:
    // the balance subsystem is the planar one with frozen L = l and must
    // conserve its energy, although the plant's summed energy need not.
    let params = section4();
    let l = params.pendulum_length;
    let plant = Plant::new(params);
    let k = coeffs(&params, l);
    let f = |_: f64, x: &[f64; 8]| plant.derivative(x, [0.0, 0.0], [0.0, 0.0]);
    let planar = planar_rhs(Subsystem::new(&params, l), 0.0, 0.0);
    let (theta0, theta_rate) = (0.2, 0.4);
    let mut x = [0.0, 0.3, 1.0, 0.5, theta0, theta_rate, 0.0, 0.0];
    let mut xp = [x[0], x[1], x[2], x[3]];
    let e0 = energy(k, x[1], x[2], x[3]);
    let total0 = plant.energy(&x);
    let (mut drift, mut planar_gap, mut total_dev, mut theta_err) =
        (0.0f64, 0.0f64, 0.0f64, 0.0f64);
    let steps = (10.0 / H).round() as usize;
    for n in 0..steps {
        let t = n as f64 * H;
        x = rk4_step(t, &x, H, f);
        xp = rk4_step(t, &xp, H, &planar);
        assert!(x[6] == 0.0 && x[7] == 0.0, "γ left 0 at step {n}: {x:?}");
        assert_eq!(x[5], theta_rate, "θ̇ changed at step {n}");
        theta_err = theta_err.max((x[4] - (theta0 + theta_rate * (t + H))).abs());
        drift = drift.max((energy(k, x[1], x[2], x[3]) - e0).abs());
        for i in 0..4 {
            planar_gap = planar_gap.max((x[i] - xp[i]).abs());
        }
        total_dev = total_dev.max((plant.energy(&x) - total0).abs());
    }
    println!(
        "coupled, γ ≡ 0, 10 s: balance max |ΔE|/|E0| = {:.3e}; max |x_bal − x_planar| = \
         {planar_gap:.3e}; θ error {theta_err:.3e}; summed plant energy varies by {total_dev:.3e} J",
        drift / e0.abs()
    );
    // Same bound and reason as the frozen-L test.
    assert!(drift / e0.abs() <= 1e-9, "{:e}", drift / e0.abs());
    // Identical arithmetic to the planar run (l2 = l exactly); 1e-12 only
    // allows for sin_cos vs separate sin/cos ulps amplified over 1e5 steps.
    assert!(planar_gap <= 1e-12, "{planar_gap:e}");
    // θ = θ0 + θ̇t: 1e5 additions of 0.4h, ~1e5·u·|θ| ≈ 1e-10 at worst.
    assert!(theta_err <= 1e-9, "{theta_err:e}");
}
