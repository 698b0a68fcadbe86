//! A sweep through the whole on-board chain from switch-on, CI-sized:
//! `scenarios/robustness-chain.toml` (robots ±20 % off the controller's
//! model, each started at rest where it sits, 100 Hz with 9.5 ms of
//! computation delay predicted over, estimated states, the 35 kg·cm servo
//! and the gear motor, the robust preset), 6 runs of 10 s. The full
//! figures (60 runs of 20 s) are docs/HARDWARE.md's.

#[path = "../../spherebot-sim/tests/common/mod.rs"]
mod common;

use spherebot_lab::sweep::{run_sweep, RunRecord, Sweep};
use std::sync::atomic::AtomicBool;

/// Every robot survives the start and the first friction ramp and keeps
/// section 4's speed bound (max |x6 − θ̇d| ≤ 0.5 rad/s after 6 s; measured
/// 0.17–0.32 in these six with the robust preset as retuned, 0.26–0.46
/// with the first one, up to 0.60 while the estimator lagged the
/// servo inverse's predicted β by 30 ms); the estimator's errors stay
/// bounded from switch-on: p95 of x6 below 0.1 rad/s (measured
/// 0.030–0.045), of x3 below 0.035 rad (measured 0.008–0.017; with the
/// first preset 0.012–0.030: without the lag x3 follows the nominal
/// model's prediction of the pendulum, 6.9e-3–1.33e-2 with it, but the loop
/// keeps 78 % of 60 robots within the bounds instead of 2 %,
/// docs/HARDWARE.md).
#[test]
fn robots_off_the_model_balance_through_the_chain_from_switch_on() {
    let text = common::read_repo_file("scenarios/robustness-chain.toml")
        .replace("duration = 20.0", "duration = 10.0");
    for r in &six_robots_survive(&text) {
        let m = r.metrics.as_ref().unwrap();
        let e6 = m.max_abs_e6_after_6s.unwrap();
        assert!(e6 <= 0.5, "run {}: max|e6| after 6 s {e6}", r.index);
        let e = m
            .onboard
            .as_ref()
            .unwrap()
            .estimation_error
            .as_ref()
            .unwrap();
        assert!(e.p95[2] < 0.035, "run {}: x3 p95 {}", r.index, e.p95[2]);
        assert!(e.p95[5] < 0.1, "run {}: x6 p95 {}", r.index, e.p95[5]);
    }
}

/// The same six robots on the 3D plant, 10 s: each keeps the shaft tilt
/// within 0.1 rad after 6 s (measured 0.005–0.029; the whole chain's 60-robot figure, 60 of 60,
/// is docs/HARDWARE.md's). Predicting the balance channel with its model
/// accelerations lost most of them (7 of 60).
#[test]
fn robots_off_the_model_keep_their_tilt_on_the_3d_plant() {
    let text = common::read_repo_file("scenarios/robustness-chain.toml")
        .replace("duration = 20.0", "duration = 10.0")
        .replace("[initial]\n", "[plant]\nkind = \"3d\"\n\n[initial]\n");
    for r in &six_robots_survive(&text) {
        let path = r.metrics.as_ref().unwrap().path.unwrap();
        let tilt = path.tilt_max_after_6s.unwrap();
        assert!(tilt <= 0.1, "run {}: tilt after 6 s {tilt}", r.index);
    }
}

/// The first six robots of the sweep `text`, each checked to have survived.
fn six_robots_survive(text: &str) -> Vec<RunRecord> {
    let sweep = Sweep::from_toml_str(text).unwrap();
    let stop = AtomicBool::new(false);
    let result = run_sweep(&sweep, 6, 1, &stop, &|_| {});
    assert_eq!(result.runs.len(), 6);
    for r in &result.runs {
        assert!(r.success(), "run {}: {}", r.index, r.reason());
    }
    result.runs
}
