//! The robot this image is built for, as constants: the parts (motor,
//! servo, battery, cable) and the state estimator's configuration. The
//! image carries no validation code (on AVR its messages would take RAM):
//! the SITL's tests include this file on the host and check every value
//! with spherebot-core's validation and against the SITL scenarios'
//! `[hardware]` (embedded/sitl/tests/firmware.rs).

use spherebot_core::attitude::AttitudeConfig;
use spherebot_core::hardware::HardwareParams;
use spherebot_core::state_estimate::{EncoderConfig, EstimatorConfig, ServoModelConfig};
use spherebot_link::board::PERIOD_MS;

/// T, s.
pub const PERIOD: f32 = PERIOD_MS as f32 / 1000.0;

/// g, m/s² (the section-4 robot's).
pub const GRAVITY: f32 = 9.81;

/// The parts: spherebot-core's default set (37D 70:1 gear motor with a
/// 4 480-count encoder, 11.1 V battery, cable ratio 2) with a 35 kg·cm
/// class servo (3.43 N·m, 60° in 0.13 s) for the section-4 robot, as in
/// scenarios/hardware-section-5.toml: an MG996R cannot hold its eccentric
/// torque (docs/HARDWARE.md).
pub fn parts() -> HardwareParams<f32> {
    let mut hw = HardwareParams::<f32>::default();
    hw.servo.stall_torque = 3.43;
    hw.servo.no_load_speed = 8.06;
    hw
}

/// The estimator: docs/HARDWARE.md's `[estimation]` defaults (τ = 0.5 s
/// attitude filter, 1 s of gyro calibration, 30 ms encoder-rate low-pass
/// and servo model), x5 = 0 when the calibration ends; `hw` is [`parts`].
pub fn estimator(hw: &HardwareParams<f32>) -> EstimatorConfig<f32> {
    EstimatorConfig {
        attitude: AttitudeConfig {
            gravity: GRAVITY,
            // The rolling and turning accelerations are taken out of the accelerometer.
            shell_radius: spherebot_core::RobotParams::<f32>::SECTION4.shell_radius,
            ..AttitudeConfig::new(PERIOD)
        },
        encoder: EncoderConfig {
            counts_per_revolution: hw.motor.counts_per_revolution,
            direction: 1.0,
            rate_time_constant: 0.03,
        },
        servo: ServoModelConfig {
            time_constant: 0.03,
            max_rate: hw.servo.no_load_speed / hw.cable_ratio,
        },
        initial_shell_angle: 0.0,
        initial_servo_angle: 0.0,
    }
}
