//! Torque to PWM through spherebot-core's inverses of the actuator models
//! (docs/HARDWARE.md): τx → the servo position whose 20 ms frame delivers
//! τx on average ([`ServoDrive`], one inverse per frame) → its pulse
//! (`HobbyServo::pulse`); τy → the duty that makes τy at the encoder's
//! speed ([`MotorDrive`]). The same code `spherebot simulate` runs with
//! `[hardware]`.

use crate::robot;
use spherebot_core::motor_drive::MotorDrive;
use spherebot_core::servo_drive::ServoDrive;
use spherebot_core::State;
use spherebot_link::board::{MOTOR_DUTY_MAX, SERVO_RANGE_US};

/// The two inverses.
pub struct Drives {
    servo: ServoDrive<f32>,
    motor: MotorDrive<f32>,
}

/// What one period commands.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Outputs {
    /// Servo pulse, 0.5 µs steps.
    pub servo_half_us: u16,
    /// Motor duty −255..255.
    pub motor_duty: i16,
    /// β predicted one period after the command (the estimator's servo
    /// model input at the next sample), rad.
    pub servo_angle: f32,
    /// β predicted at the end of the servo's frame (its input at the
    /// sample after that), rad.
    pub servo_frame_end: f32,
}

/// Rounds half away from zero, saturating (`as` saturates).
fn round(v: f32) -> i32 {
    if v >= 0.0 {
        (v + 0.5) as i32
    } else {
        (v - 0.5) as i32
    }
}

/// `half_us` within the servo's range.
pub fn clamp_servo(half_us: u16) -> u16 {
    half_us.clamp(2 * SERVO_RANGE_US.0, 2 * SERVO_RANGE_US.1)
}

impl Drives {
    /// The inverses for [`robot::parts`] and the controller's model
    /// (checked by this crate's tests).
    pub fn build() -> Self {
        let hw = robot::parts();
        Self {
            servo: ServoDrive::from_checked(&hw, &robot::MODEL, robot::PERIOD),
            motor: MotorDrive::from_checked(&hw),
        }
    }

    /// The commands for torques `torque` = (τx, τy) at the estimate `x`
    /// with the controller's Ξ̂x `disturbance`; a bad input centres the
    /// servo and stops the motor (the core reports it as such).
    pub fn command(&self, x: &State<f32>, torque: [f32; 2], disturbance: f32) -> Outputs {
        let s = self.servo.command(x, torque[0], disturbance);
        let pulse_us = self.servo.servo().pulse(s.angle);
        Outputs {
            servo_half_us: clamp_servo(round(2.0 * pulse_us).clamp(0, i32::from(u16::MAX)) as u16),
            motor_duty: self.motor_duty(x, torque[1]),
            servo_angle: s.pendulum_angle,
            servo_frame_end: s.frame_end_angle,
        }
    }

    /// The motor's duty alone (the periods whose servo command no frame
    /// would latch), −255..255.
    pub fn motor_duty(&self, x: &State<f32>, torque: f32) -> i16 {
        // α̇ = γ̇_b + θ̇ ≈ x8 + x6 (exact at zero lean), as the host's chain.
        let d = self.motor.duty(torque, x[5] + x[7]);
        let m = i32::from(MOTOR_DUTY_MAX);
        round(d.duty * m as f32).clamp(-m, m) as i16
    }
}
