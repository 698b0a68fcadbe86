//! The realism options of a scenario: sensor, actuator, model mismatch and
//! disturbance pulses — their file format and their effect on a run.

mod common;

use spherebot_sim::run::simulate;
use spherebot_sim::runner::simulate_with_metrics;
use spherebot_sim::scenario::{ControllerKind, Scenario};

fn base(extra: &str) -> String {
    format!(
        "duration = 2.0\ncontrol_period = 1e-3\n[controller]\nkind = \"uesmc\"\ngains = \"corrected\"\n{extra}"
    )
}

fn parse(extra: &str) -> Result<Scenario, String> {
    Scenario::from_toml_str(&base(extra)).map_err(|e| e.to_string())
}

#[test]
fn realism_keys_parse() {
    let s = parse(
        "[controller.model]\nshell_mass = 3.6\n\
         [sensor]\nseed = 9\nangle_noise = 1e-3\nrate_noise = 2e-3\nangle_bias = 0.01\n\
         rate_bias = -0.02\nangle_resolution = 1e-4\nrate_resolution = 1e-4\n\
         dropout_probability = 0.1\ndropout = \"nan\"\ndelay = 2\n\
         [actuator]\ntorque_limit = [6.0, 4]\nrate_limit = [100.0, 50.0]\n\
         [[disturbance.pulse]]\nchannel = \"velocity\"\nstart = 1.0\nduration = 0.2\ntorque = 0.5\n",
    )
    .unwrap();
    assert_eq!(s.controller.model.unwrap().shell_mass, 3.6);
    assert_eq!(
        s.controller.model.unwrap().pendulum_mass,
        s.robot.pendulum_mass
    );
    assert_eq!(s.sensor.seed, 9);
    assert_eq!(s.sensor.delay, 2);
    assert_eq!(s.actuator.torque_limit, [6.0, 4.0]);
    assert_eq!(s.pulses.len(), 1);
    assert!(parse("").unwrap().sensor.is_perfect());
}

/// Each bad value is one line naming its key.
#[test]
fn bad_realism_values_name_their_key() {
    let cases = [
        ("[sensor]\nangle_noise = -1.0\n", "sensor.angle_noise"),
        ("[sensor]\nrate_noise = nan\n", "sensor.rate_noise"),
        ("[sensor]\ndropout = \"drop\"\n", "sensor.dropout"),
        ("[sensor]\ndropout_probability = 1.5\n", "sensor.dropout_probability"),
        ("[sensor]\ndelay = 1.5\n", "sensor.delay"),
        ("[sensor]\nseed = -3\n", "sensor.seed"),
        ("[sensor]\nnoise = 1.0\n", "sensor.noise"),
        ("[actuator]\ntorque_limit = [1.0]\n", "actuator.torque_limit"),
        ("[actuator]\nrate_limit = [1.0, -2.0]\n", "actuator.rate_limit"),
        ("[actuator]\ntorque_limit = [1.0, inf]\n", "actuator.torque_limit"),
        ("[controller.model]\nshell_mass = -1.0\n", "controller.model.shell_mass"),
        ("[controller.model]\nmass = 1.0\n", "controller.model.mass"),
        (
            "[[disturbance.pulse]]\nchannel = \"roll\"\nstart = 1.0\nduration = 0.1\ntorque = 1.0\n",
            "disturbance.pulse[0].channel",
        ),
        (
            "[[disturbance.pulse]]\nchannel = \"balance\"\nstart = 1.0\nduration = 0.0\ntorque = 1.0\n",
            "disturbance.pulse[0].duration",
        ),
        (
            "[[disturbance.pulse]]\nchannel = \"balance\"\nstart = 1.0\nduration = 0.1\n",
            "disturbance.pulse[0].torque",
        ),
        (
            "[[disturbance.pulse]]\nchannel = \"balance\"\nstart = 1.0\nduration = 0.1\ntorque = 1.0\nwidth = 2\n",
            "disturbance.pulse[0].width",
        ),
    ];
    for (extra, key) in cases {
        let e = parse(extra).expect_err(extra);
        assert!(!e.contains('\n'), "{e}");
        assert!(e.contains(key), "{extra}: {e}");
    }
}

/// The applied torque never exceeds the limit, and never changes faster than the slew limit.
#[test]
fn actuator_limits_hold_in_the_loop() {
    let s = parse("[actuator]\ntorque_limit = [4.0, 0.8]\nrate_limit = [50.0, 20.0]\n").unwrap();
    let log = simulate(&s).unwrap();
    assert!(log.diverged.is_none());
    let mut saturated = false;
    for w in log.rows.windows(2) {
        for i in 0..2 {
            let limit = [4.0, 0.8][i];
            assert!(w[1].torque[i].abs() <= limit + 1e-12);
            saturated |= w[1].torque[i].abs() > limit - 1e-9;
            let dt = w[1].t - w[0].t;
            let rate = [50.0, 20.0][i];
            assert!((w[1].torque[i] - w[0].torque[i]).abs() <= rate * dt + 1e-9);
        }
    }
    assert!(
        saturated,
        "the limits were never reached: the test proves nothing"
    );
}

/// Noise is reproducible by seed and changes with it; NaN dropouts are held
/// by the controller (counted as faults), not propagated.
#[test]
fn sensor_noise_is_seeded_and_dropouts_are_survived() {
    let noisy = |seed: u64| {
        let s = parse(&format!(
            "[sensor]\nseed = {seed}\nangle_noise = 1e-3\nrate_noise = 2e-3\n"
        ))
        .unwrap();
        simulate(&s).unwrap().rows
    };
    let (a, b, c) = (noisy(1), noisy(1), noisy(2));
    assert_eq!(a, b);
    assert_ne!(a, c);

    let s = parse("[sensor]\ndropout_probability = 0.05\ndropout = \"nan\"\n").unwrap();
    let (log, metrics) = simulate_with_metrics::<f64>(&s).unwrap();
    assert!(log.diverged.is_none());
    // 2000 samples × 5 %: ~100 dropouts; the bound is 5 σ (σ ≈ 9.7) on either side.
    assert!((50..150).contains(&metrics.faults), "{}", metrics.faults);
    assert!(log
        .rows
        .iter()
        .all(|r| r.torque.iter().all(|v| v.is_finite())));
}

/// A pulse adds to the true disturbance the controller must estimate.
#[test]
fn pulses_enter_the_true_disturbance() {
    let s = parse(
        "[[disturbance.pulse]]\nchannel = \"velocity\"\nstart = 1.0\nduration = 0.5\ntorque = 0.4\n",
    )
    .unwrap();
    let log = simulate(&s).unwrap();
    let at = |t: f64| log.rows.iter().find(|r| (r.t - t).abs() < 1e-9).unwrap();
    assert!((at(1.2).disturbance[1] - 0.9).abs() < 1e-12);
    assert!((at(1.6).disturbance[1] - 0.5).abs() < 1e-12);
    assert_eq!(at(1.2).disturbance[0], at(0.5).disturbance[0]);
}

fn corrected_with_model(edit: impl Fn(&mut spherebot_core::RobotParams<f64>)) -> Scenario {
    let mut s = Scenario::section4();
    s.controller.gains = spherebot_core::Preset::Corrected;
    let mut model = s.robot;
    edit(&mut model);
    s.controller.model = Some(model);
    s
}

/// A controller whose shell mass or radius is 20 % off still balances to
/// the corrected preset's bound (corrected gains, 20 s): those parameters
/// enter only a = (5Ms + 3mp)R²/3, and the UE absorbs the error into Ξ̂.
#[test]
fn uesmc_tolerates_a_20_percent_shell_mismatch() {
    for edit in [
        (|m: &mut spherebot_core::RobotParams<f64>| m.shell_mass *= 1.2) as fn(&mut _),
        |m| m.shell_mass *= 0.8,
        |m| m.shell_radius *= 1.2,
    ] {
        let (log, m) = simulate_with_metrics::<f64>(&corrected_with_model(edit)).unwrap();
        assert!(log.diverged.is_none(), "{:?}", log.diverged);
        assert!(m.x1_final.abs() < 5e-3, "x1(20) = {}", m.x1_final);
        let e6 = m.max_abs_e6_after_6s.expect("a 20 s run reaches 6 s");
        assert!(e6 < 0.5, "{e6}");
    }
}

/// Found here, pinned so that a change is noticed: a 5 % error in the
/// pendulum mass (the gravity term d = mp g L of (7)) is NOT absorbed. The UE
/// fits one constant to a state-dependent model error, the reference (16)
/// divides by the wrong d, and the shell drifts by more than 1 rad in 20 s
/// (docs/ROBUSTNESS.md).
#[test]
fn uesmc_does_not_absorb_a_pendulum_mass_error() {
    let (_, m) =
        simulate_with_metrics::<f64>(&corrected_with_model(|m| m.pendulum_mass *= 0.95)).unwrap();
    assert!(m.x1_final.abs() > 0.5, "x1(20) = {}", m.x1_final);
}

/// The section-5 scenario runs with every controller and reports the obstacle metrics.
#[test]
fn section5_scenario_runs_every_controller() {
    let base = common::shipped_scenario("paper-section-5.toml");
    assert_eq!(base.control_period, 5e-3);
    assert!(!base.sensor.is_perfect() && !base.pulses.is_empty());
    // The controllers section 5 compares (spherebot-lab's reproduce::CONTROLLERS).
    for kind in [
        ControllerKind::Uesmc,
        ControllerKind::Nnsmc,
        ControllerKind::Pid,
    ] {
        let mut s = base.clone();
        s.controller.kind = kind;
        let (log, m) = simulate_with_metrics::<f64>(&s).unwrap();
        assert!(log.diverged.is_none(), "{kind:?}: {:?}", log.diverged);
        let peak = m.obstacle_x1_peak.expect("pulses give obstacle metrics");
        assert!(peak != 0.0 && peak.abs() < 0.5, "{kind:?}: {peak}");
        assert!(
            m.obstacle_e6_min.unwrap() < 0.0,
            "{kind:?}: the rod slows the shell"
        );
    }
}
