//! The f32 controllers against the f64 ones on the measurements that the
//! AVR firmware replays (`embedded/avr-bench/src/recorded.rs`, recorded from
//! the section-4 closed loop at T = 5 ms by `embedded/record`).
//!
//! Both twins are fed the same inputs (the recorded f32 values, widened
//! exactly for f64), so the differences are rounding in the controllers'
//! own arithmetic only. Tolerance, per torque: 1e-5 N·m. The torques are
//! differences of terms of the size of mp·g·L ≈ 7.4 N·m (the pendulum's
//! gravity torque in (16), h1Ξ̂, f1, …); f32's unit roundoff is 6e-8, so
//! a few roundings of such terms give ~1e-6 N·m, which is what is seen
//! (max 1.0e-6 over the 64 samples of the three controllers). The
//! estimators contract (ΓPT ≫ 1 at T = 5 ms), so errors do not accumulate
//! over the samples. A relative tolerance would not do: near a torque
//! reversal the torque is ~1e-4 N·m and its relative error 7e-5 from the
//! same absolute rounding. The same bound is used by the AVR harness.

use spherebot_core::controller::{Controller, ControllerConfig, Output};
use spherebot_core::lqi::Lqi;
use spherebot_core::{GainSet, Nnsmc, Pid, Preset, Real, Uesmc};

include!("../../../embedded/avr-bench/src/recorded.rs");
// The LQI gains the embedded images carry (the host design for this run).
include!("../../../embedded/avr-bench/src/lqi_gains.rs");

/// |τ_f32 − τ_f64| bound, N·m (see the module comment).
const TORQUE_TOLERANCE: f64 = 1e-5;
/// The bound for the two-component UE (the robust preset), N·m. Its f32
/// rounding errors do not contract as the scalar UE's do: they accumulate
/// over the samples (6.3e-5 N·m by the 64th with the robust preset, 2.4e-5
/// with its previous gains, 9.2e-7 with the scalar UE and the same gains),
/// and a transcendental one ulp off moves them as much (docs/EMBEDDED.md).
/// The worst case of that accumulation: one rounding of relative size
/// u = 2⁻²⁴ per sample on each of the four entries of the UE's 2×2
/// regression, each of the size of the gravity moment d = mp·g·l, added up
/// over the 64 samples without contraction: 4 · 64 · u · d = 1.13e-4 N·m.
/// (Rounding the inputs alone moves the f64 torques by 3.6e-7: what grows is
/// the estimator's own arithmetic.)
#[cfg(feature = "two-component-ue")]
const TWO_COMPONENT_TOLERANCE: f64 = 4.0 * 64.0 * f32::EPSILON as f64 / 2.0 * 8.0 * 9.81 * 0.094;

fn replay<F: Real>(mut ctrl: impl Controller<F>) -> Vec<Output<F>> {
    RECORDED
        .iter()
        .map(|s| ctrl.update(&recorded_measurement::<F>(s), &recorded_setpoint()))
        .collect()
}

/// PID, given the recorded true Ξ before each update.
fn replay_pid<F: Real>(mut ctrl: Pid<F>) -> Vec<Output<F>> {
    RECORDED
        .iter()
        .map(|s| {
            ctrl.set_reference_disturbance(recorded_disturbance(s));
            ctrl.update(&recorded_measurement::<F>(s), &recorded_setpoint())
        })
        .collect()
}

fn configs() -> (ControllerConfig<f32>, ControllerConfig<f64>) {
    (
        ControllerConfig::section4(GainSet::preset(Preset::Paper), RECORDED_PERIOD),
        ControllerConfig::section4(GainSet::preset(Preset::Paper), f64::from(RECORDED_PERIOD)),
    )
}

/// Checks every torque, and that no guard fired (a held output or an asin
/// clamp would make the replay a poor benchmark of the normal path).
fn compare(name: &str, single: &[Output<f32>], double: &[Output<f64>]) {
    compare_within(name, single, double, TORQUE_TOLERANCE);
}

/// [`compare`] with the bound `tolerance`, N·m.
fn compare_within(name: &str, single: &[Output<f32>], double: &[Output<f64>], tolerance: f64) {
    assert_eq!(single.len(), RECORDED_LEN);
    assert_eq!(double.len(), RECORDED_LEN);
    let mut worst = 0.0f64;
    for (k, (a, b)) in single.iter().zip(double).enumerate() {
        assert!(
            !a.diagnostics.faults.any() && !b.diagnostics.faults.any(),
            "{name} sample {k}: a guard fired: {:?} / {:?}",
            a.diagnostics.faults,
            b.diagnostics.faults
        );
        for ch in 0..2 {
            let d = (f64::from(a.torque[ch]) - b.torque[ch]).abs();
            worst = worst.max(d);
            assert!(
                d <= tolerance,
                "{name} sample {k} channel {ch}: f32 {} vs f64 {} (|diff| {d:e} > {tolerance:e} N·m)",
                a.torque[ch],
                b.torque[ch]
            );
        }
    }
    // The replay must exercise the law: torques well away from zero occur.
    let largest = double
        .iter()
        .flat_map(|o| o.torque)
        .fold(0.0f64, |m, t| m.max(t.abs()));
    assert!(largest > 0.5, "{name}: largest torque only {largest} N·m");
    eprintln!("{name}: max |tau_f32 - tau_f64| = {worst:.3e} N·m over {RECORDED_LEN} samples");
}

#[test]
fn recorded_period_and_length_match_the_firmware_budget() {
    #[cfg(feature = "two-component-ue")]
    assert!((TWO_COMPONENT_TOLERANCE - 1.13e-4).abs() < 1e-6);
    assert_eq!(RECORDED_LEN, 64);
    assert_eq!(RECORDED_PERIOD, 5e-3);
    // Consecutive samples, one period apart, from t = 0.
    for (k, s) in RECORDED.iter().enumerate() {
        assert!((f64::from(s[0]) - k as f64 * 5e-3).abs() < 1e-6, "t at {k}");
    }
}

#[test]
fn uesmc_f32_matches_f64_on_recorded_measurements() {
    let (c32, c64) = configs();
    compare(
        "UESMC",
        &replay(Uesmc::new(c32).unwrap()),
        &replay(Uesmc::new(c64).unwrap()),
    );
}

#[test]
fn nnsmc_f32_matches_f64_on_recorded_measurements() {
    let (c32, c64) = configs();
    compare(
        "NNSMC",
        &replay(Nnsmc::new(c32).unwrap()),
        &replay(Nnsmc::new(c64).unwrap()),
    );
}

#[test]
fn pid_f32_matches_f64_on_recorded_measurements() {
    let (c32, c64) = configs();
    compare(
        "PID",
        &replay_pid(Pid::new(c32).unwrap()),
        &replay_pid(Pid::new(c64).unwrap()),
    );
}

/// The robust preset (two-component UE, boundary layers): the
/// `uesmc-robust` image of the AVR benchmark.
#[cfg(feature = "two-component-ue")]
#[test]
fn uesmc_robust_f32_matches_f64_on_recorded_measurements() {
    let c32 = ControllerConfig::section4(GainSet::preset(Preset::Robust), RECORDED_PERIOD);
    let c64 =
        ControllerConfig::section4(GainSet::preset(Preset::Robust), f64::from(RECORDED_PERIOD));
    compare_within(
        "UESMC-robust",
        &replay(Uesmc::new(c32).unwrap()),
        &replay(Uesmc::new(c64).unwrap()),
        TWO_COMPONENT_TOLERANCE,
    );
}

/// LQI with the embedded images' gains (`lqi_gains.rs`).
#[test]
fn lqi_f32_matches_f64_on_recorded_measurements() {
    let (c32, c64) = configs();
    compare(
        "LQI",
        &replay(Lqi::designed(c32.validate().unwrap(), LQI_GAINS_F32).unwrap()),
        &replay(Lqi::designed(c64.validate().unwrap(), LQI_GAINS).unwrap()),
    );
}
