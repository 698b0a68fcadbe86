//! The robot and controller this application is built for, as constants:
//! section 4's robot, the `robust` preset at T = 10 ms, the parts (a 35
//! kg·cm class servo, as `scenarios/switch-on.toml`), the state
//! estimator's and the start-up sequence's configurations, and the
//! computation delay the controller compensates (the host's
//! `controller.delay_compensation` over `controller.computation_delay`).

use spherebot_core::attitude::AttitudeConfig;
use spherebot_core::controller::{ControllerConfig, ValidatedConfig};
use spherebot_core::hardware::HardwareParams;
use spherebot_core::startup::StartupConfig;
use spherebot_core::state_estimate::{EncoderConfig, EstimatorConfig, ServoModelConfig};
use spherebot_core::{GainSet, RobotParams};
use spherebot_link::board::PERIOD_MS;

/// T, s.
pub const PERIOD: f32 = PERIOD_MS as f32 / 1000.0;

/// g, m/s² (the section-4 robot's).
pub const GRAVITY: f32 = 9.81;

/// δ, s: from the sensor burst's end to the PWM registers' write, as the
/// nRF52840 SITL measures it (docs/FIRMWARE.md); the controller computes
/// from the state predicted over δ (`spherebot_core::predictor`).
pub const COMPUTATION_DELAY: f32 = 0.001;

/// The controller's model: section 4's robot.
pub const MODEL: RobotParams<f32> = RobotParams::<f32>::SECTION4;

/// The controller's configuration with Ξ̂(0) = `initial_estimate`.
pub const fn controller_config(initial_estimate: [f32; 2]) -> ControllerConfig<f32> {
    ControllerConfig {
        params: MODEL,
        gains: GainSet::<f32>::ROBUST,
        period: PERIOD,
        initial_estimate,
    }
}

/// The configuration with Ξ̂(0) = 0, checked when the image is compiled.
pub const CONFIG: ValidatedConfig<f32> =
    match ValidatedConfig::<f32>::checked(controller_config([0.0; 2])) {
        Ok(c) => c,
        Err(_) => panic!("invalid controller configuration"),
    };

/// The start-up ramp's rates (the core's defaults: 0.25 rad/s, 0.25 rad/s²).
pub fn startup() -> StartupConfig<f32> {
    StartupConfig::default()
}

/// The parts: spherebot-core's default set (37D 70:1 gear motor with a
/// 4 480-count encoder, 11.1 V battery, cable ratio 2) with a 35 kg·cm
/// class servo (3.43 N·m, 60° in 0.13 s): an MG996R cannot hold section
/// 4's eccentric torque (docs/HARDWARE.md).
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
            ..AttitudeConfig::new(PERIOD)
        },
        encoder: EncoderConfig {
            counts_per_revolution: hw.motor.counts_per_revolution,
            direction: 1.0,
            rate_time_constant: 0.03,
        },
        servo: ServoModelConfig {
            // 0: β is where the servo's inverse predicts its loop puts it
            // (a lag on top lags it twice; docs/HARDWARE.md), as the robust
            // chain's scenario files (switch-on-nano33ble.toml).
            time_constant: 0.0,
            max_rate: hw.servo.no_load_speed / hw.cable_ratio,
        },
        initial_shell_angle: 0.0,
        initial_servo_angle: 0.0,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use spherebot_core::state_estimate::StateEstimator;

    /// Every constant passes the core's validation (the image carries
    /// none of it at run time).
    #[test]
    fn the_constants_are_valid() {
        controller_config([0.0; 2]).validate().unwrap();
        startup().validate().unwrap();
        let hw = parts();
        hw.validate().unwrap();
        StateEstimator::new(estimator(&hw)).unwrap();
        spherebot_core::servo_drive::ServoDrive::new(&hw, &MODEL, PERIOD).unwrap();
        const { assert!(COMPUTATION_DELAY >= 0.0 && COMPUTATION_DELAY < PERIOD) };
    }
}
