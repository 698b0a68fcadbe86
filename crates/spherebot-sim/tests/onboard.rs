//! `[hardware]` and `[estimation]`: the keys, and the closed loop through the
//! simulated IMU, encoder, servo and motor (docs/HARDWARE.md has the numbers).

mod common;

use spherebot_sim::run::simulate;
use spherebot_sim::scenario::Scenario;

fn section5_at_100hz(extra: &str) -> Scenario {
    let text = common::read_repo_file("scenarios/paper-section-5.toml")
        .replace("control_period = 5e-3", "control_period = 0.01");
    Scenario::from_toml_str(&format!("{text}\n{extra}")).unwrap()
}

#[test]
fn an_empty_hardware_table_switches_the_default_parts_on() {
    let s = section5_at_100hz("[hardware]\n");
    assert_eq!(s.onboard.hardware, Some(Default::default()));
    assert!(s.onboard.estimation.is_none());
    let s = section5_at_100hz("[estimation]\nenabled = true\n");
    assert!(s.onboard.estimation.is_some() && s.onboard.hardware.is_none());
    let s = section5_at_100hz("[estimation]\nenabled = false\n");
    assert!(s.onboard.is_off());
    let s =
        section5_at_100hz("[hardware]\ncable_ratio = 3.0\n[hardware.servo]\nstall_torque = 3.43\n");
    let h = s.onboard.hardware.unwrap();
    assert_eq!((h.cable_ratio, h.servo.stall_torque), (3.0, 3.43));
}

#[test]
fn bad_keys_and_values_name_the_key() {
    let text = common::read_repo_file("scenarios/paper-section-5.toml");
    for (extra, key, needle) in [
        (
            "[hardware]\ncable_ration = 2.0\n",
            "hardware.cable_ration",
            "unknown key",
        ),
        (
            "[hardware.servo]\nstall_torque = -1.0\n",
            "hardware.servo.stall_torque",
            "must be in [0.01, 20] N·m",
        ),
        (
            "[hardware.motor]\nstall_torque = 100.0\n",
            "hardware.motor.stall_torque",
            "range",
        ),
        (
            "[estimation]\nenabled = true\nattitude_time_constant = 0.0\n",
            "estimation.attitude_time_constant",
            "positive",
        ),
        (
            "[estimation]\nenabled = \"yes\"\n",
            "estimation.enabled",
            "bool",
        ),
        ("hardware = 3\n", "hardware", "table"),
    ] {
        let doc = if extra.starts_with("hardware =") {
            format!("{extra}{text}")
        } else {
            format!("{text}\n{extra}")
        };
        let e = Scenario::from_toml_str(&doc).unwrap_err();
        assert_eq!(e.key(), Some(key), "{e}");
        assert!(e.to_string().contains(needle), "{e}");
    }
}

/// `[estimation] enabled = false` is the run without the table, bit for bit.
#[test]
fn switched_off_is_the_paper_run() {
    let plain = simulate(&section5_at_100hz("")).unwrap();
    let off = simulate(&section5_at_100hz("[estimation]\nenabled = false\n")).unwrap();
    assert_eq!(plain, off);
    assert!(plain.onboard.is_none());
}

/// The default MG996R cannot hold this robot: the eccentric torque Ξx =
/// 3.69 N·m needs more than ratio·τ_stall = 2 × 1.08 N·m. The run fails,
/// and says so rather than pretending.
#[test]
fn the_default_servo_is_too_weak_for_the_section4_robot() {
    let log = simulate(&section5_at_100hz("[hardware]\n")).unwrap();
    assert!(log.diverged.is_some());
    let r = log.onboard.unwrap();
    assert!(r.servo_saturated > 0);
}

/// Estimated states and actuator models, with a servo strong enough
/// (35 kg·cm class): the section-4 bound on x1 holds at 20 s and 28 s, the
/// estimator's angle errors stay within a few mrad and the servo delivers
/// the torque asked for to a few percent.
#[test]
fn estimated_states_through_the_actuator_models_balance_the_robot() {
    let log = simulate(&section5_at_100hz(
        "[hardware.servo]\nstall_torque = 3.43\nno_load_speed = 8.06\n[estimation]\nenabled = true\n",
    ))
    .unwrap();
    assert!(log.diverged.is_none(), "{:?}", log.diverged);
    let at = |t: f64| log.rows.iter().find(|r| (r.t - t).abs() < 1e-9).unwrap();
    assert!(at(20.0).x[0].abs() <= 5e-3, "x1(20) = {}", at(20.0).x[0]);
    assert!(at(28.0).x[0].abs() <= 5e-3, "x1(28) = {}", at(28.0).x[0]);
    let r = log.onboard.unwrap();
    let e = r.estimation_error.unwrap();
    // Angles x1, x3 within 1 cm of lean at R = 0.175 m (≈ 0.01 rad); x7
    // carried the box pitch's error from the shell's forward acceleration
    // (1.02e-2) until the attitude filter compensated it; the tighter
    // bounds from the sensor's floor are tests/estimator_accuracy.rs'.
    for (i, bound) in [(0, 0.01), (2, 0.01), (6, 0.011)] {
        assert!(e.p95[i] < bound, "x{} p95 {}", i + 1, e.p95[i]);
    }
    let t = r.torque_error.unwrap();
    assert!(t.p95[0] < 0.1 * 3.69, "τx error p95 {}", t.p95[0]);
    assert!(t.p95[1] < 0.05, "τy error p95 {}", t.p95[1]);
}

/// The same chain in f32 (estimator, inverses and controller), as the
/// firmware computes it: the x1 bound and the angle errors hold there too.
#[test]
fn the_f32_chain_balances_too() {
    let s = common::shipped_scenario("hardware-section-5.toml");
    let log = spherebot_sim::run::simulate_as::<f32>(&s).unwrap();
    assert!(log.diverged.is_none(), "{:?}", log.diverged);
    let last = log.rows.last().unwrap();
    assert!(last.x[0].abs() <= 5e-3, "x1(28) = {}", last.x[0]);
    let e = log.onboard.unwrap().estimation_error.unwrap();
    for (i, bound) in [(0, 0.01), (2, 0.01), (6, 0.011)] {
        assert!(e.p95[i] < bound, "x{} p95 {}", i + 1, e.p95[i]);
    }
}
