//! The state estimator's accuracy through transients and turns
//! (spherebot_core::attitude, docs/HARDWARE.md "What is not observed"):
//! from switch-on, from section 4's start (the pendulum hanging, Ξx at
//! once) and in a 0.1 rad lean turn on the 3D plant, with true actuators
//! and no computation delay, so that the error is the estimator's.
//!
//! The bound is what the sensor leaves once the accelerations are taken
//! out, from `[estimation]`'s defaults: the accelerometer's bias b (per
//! axis, b/g of tilt; a projected angle such as x7 at a 30° lean can carry
//! both axes) plus 3σ of its white noise after the complementary filter,
//! σ_y = σ_a/g·√((1 − a)/(1 + a)), a = τ/(τ + T). Without the compensation
//! the shell's accelerations read as tilt well beyond it (R·θ̈/g, R·λ̈/g,
//! and v²λ/(gR) = 0.0146 rad in the turn).

mod common;

use spherebot_sim::imu::ImuModel;
use spherebot_sim::onboard::EstimationSpec;
use spherebot_sim::run::simulate;
use spherebot_sim::scenario::Scenario;

/// b_x/g + b_y/g + 3σ_y for the default IMU at 100 Hz (4.8e-3 rad).
fn angle_bound() -> f64 {
    let (imu, spec, g, t) = (ImuModel::default(), EstimationSpec::default(), 9.81, 0.01);
    let a = spec.attitude_time_constant / (spec.attitude_time_constant + t);
    let sigma = imu.accel_noise / g * ((1.0 - a) / (1.0 + a)).sqrt();
    (imu.accel_bias[0].abs() + imu.accel_bias[1].abs()) / g + 3.0 * sigma
}

fn replaced(text: String, pairs: &[(&str, &str)]) -> String {
    pairs.iter().fold(text, |t, (from, to)| {
        assert!(t.contains(from), "the scenario no longer has {from:?}");
        t.replace(from, to)
    })
}

/// The scenario without the tables whose header line starts with one of `drop`.
fn without_tables(text: &str, drop: &[&str]) -> String {
    let mut skip = false;
    let mut out = String::new();
    for line in text.lines() {
        if line.starts_with('[') {
            skip = drop.iter().any(|d| line.starts_with(d));
        }
        if !skip {
            out.push_str(line);
            out.push('\n');
        }
    }
    assert!(out.len() < text.len(), "none of {drop:?} found");
    out
}

/// p95 of |x̂i − xi| per state over the run, which must complete.
fn p95(toml: &str) -> Vec<f64> {
    let log = simulate(&Scenario::from_toml_str(toml).unwrap()).unwrap();
    assert!(log.diverged.is_none(), "{:?}", log.diverged);
    log.onboard.unwrap().estimation_error.unwrap().p95
}

fn check(name: &str, p95: &[f64], states: &[usize]) {
    let bound = angle_bound();
    assert!((4.0e-3..6.0e-3).contains(&bound), "{bound}");
    for &i in states {
        assert!(
            p95[i] <= bound,
            "{name}: x{} p95 {} > {bound}",
            i + 1,
            p95[i]
        );
    }
}

/// Switch-on (scenarios/switch-on.toml without `[hardware]` and delay):
/// the robot leans 30° at rest and the start-up ramps it upright while
/// it accelerates. Uncompensated, x5 and x7 carried R·θ̈/g and the lean's
/// rolling: p95 9.1e-3 and 1.2e-2 rad.
#[test]
fn from_switch_on_the_angles_hold_the_sensor_floor() {
    let text = replaced(
        common::read_repo_file("scenarios/switch-on.toml"),
        &[("computation_delay = 0.0095", "computation_delay = 0.0")],
    );
    let text = without_tables(&text, &["[hardware"]);
    check("switch-on", &p95(&text), &[0, 2, 4, 6]);
}

/// Section 4's start at 100 Hz (robust preset): the pendulum hanging and
/// Ξx applied at once throw x1 sideways; uncompensated, R·λ̈/g read as
/// lean: x1 p95 2.2e-2 rad.
#[test]
fn from_section4_start_x1_holds_the_sensor_floor() {
    let text = replaced(
        common::read_repo_file("scenarios/paper-section-4.toml"),
        &[
            ("control_period = 1e-4 ", "control_period = 0.01 "),
            ("gains = \"paper\"", "gains = \"robust\""),
        ],
    ) + "\n[estimation]\nenabled = true\n";
    check("section 4", &p95(&text), &[0, 2]);
}

/// A steady 0.1 rad lean turn at 0.5 m/s on the 3D plant (spin none, so
/// ψ̇ = Ωλ): the centripetal v²λ/R reads as 0.0146 rad of lean without
/// the compensation, and the loop on those estimates was lost at 10.6 s.
#[test]
fn in_a_lean_turn_on_the_3d_plant_x1_holds_the_sensor_floor() {
    let text = replaced(
        common::read_repo_file("scenarios/guidance-circle.toml"),
        &[("duration = 40.0", "duration = 30.0")],
    );
    let text = without_tables(&text, &["[hardware", "[guidance]"])
        + "\n[reference]\nvelocity = 2.857142857142857\nlean = 0.1\n";
    check("3D turn", &p95(&text), &[0, 2, 6]);
}
