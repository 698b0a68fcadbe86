//! The actuator inverses in the closed loop: the nominal robot of
//! `scenarios/robustness-chain.toml` with the servo and motor models, true
//! states and no computation delay, from switch-on and from the operating
//! point (docs/HARDWARE.md, "The models (simulation) and their inverses").

mod common;

use spherebot_core::hardware::HardwareParams;
use spherebot_core::motor_drive::MotorDrive;
use spherebot_sim::run::simulate;
use spherebot_sim::scenario::Scenario;

/// Section 4's held Ξx, N·m.
const XI_X: f64 = 3.69;

fn servo_and_motor(from_rest: bool) -> Scenario {
    let text = common::read_repo_file("scenarios/robustness-chain.toml");
    // Without the [estimation] table (its lines up to the blank line).
    let start = text.find("[estimation]\n").unwrap();
    let end = start + text[start..].find("\n\n").unwrap();
    let text = format!("{}{}", &text[..start], &text[end..]);
    let mut text = text
        .replace("computation_delay = 0.0095", "computation_delay = 0.0")
        .replace("delay_compensation = true", "delay_compensation = false");
    text.truncate(text.find("[sweep]").unwrap());
    if !from_rest {
        text = text
            .replace("rest = true", "x1 = 0.0\nx3 = 0.525\nx6 = 0.5\nx7 = 0.078")
            .replace("[startup]\nlean_rate = 0.182\nacceleration = 0.25\n", "");
    }
    Scenario::from_toml_str(&text).unwrap()
}

/// τx arrives within 5 % of Ξx (p95 over every period of the run, the first
/// second included), and τy to the 8-bit PWM's resolution: the p95 of a
/// rounding error uniform over ±half a step is 0.95 of half a step, so a
/// τy error p95 above half a step is something the inverse misses. The
/// robot ends within section 4's x1 bound.
#[test]
fn the_inverses_deliver_the_torques_from_switch_on_and_from_the_operating_point() {
    for from_rest in [true, false] {
        let s = servo_and_motor(from_rest);
        let hw = s.onboard.hardware.unwrap();
        assert_eq!(hw.servo.stall_torque, 3.43);
        let log = simulate(&s).unwrap();
        assert!(log.diverged.is_none(), "{:?}", log.diverged);
        let last = log.rows.last().unwrap();
        assert!(
            last.x[0].abs() <= 5e-3,
            "rest {from_rest}: x1(20) = {}",
            last.x[0]
        );
        let r = log.onboard.unwrap();
        let t = r.torque_error.unwrap();
        assert!(
            t.p95[0] <= 0.05 * XI_X,
            "rest {from_rest}: τx p95 {}",
            t.p95[0]
        );
        let at_full = MotorDrive::new(&HardwareParams { ..hw })
            .unwrap()
            .torque_range(0.0)
            .1;
        let half_step = 0.5 * at_full / 255.0;
        assert!(
            t.p95[1] <= half_step,
            "rest {from_rest}: τy p95 {} of {half_step}",
            t.p95[1]
        );
        assert_eq!(r.servo_saturated, 0);
    }
}
