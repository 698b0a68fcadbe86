//! The stand-ins of the test image (feature `test-stand-in`, tests only:
//! this image cannot balance a real robot), the simplest that close the
//! loop in the SITL (docs/FIRMWARE.md): the MPU6050's words and the encoder mapped
//! straight to the states (spherebot_link::board): accelerometer X, Y, Z →
//! x1, x3, x7; gyro X, Y, Z → x2, x4, x8; encoder → x5, and x6 its change
//! over one period divided by T; duty proportional to torque: the servo
//! pulse is 1 500 µs + τx · 62.5 µs/N·m, the motor duty τy · 100 per N·m,
//! both clamped. Without the feature the image runs spherebot-core's
//! estimator and actuator inverses (`estimate`, `actuation`).

use crate::mpu6050::Raw;
use spherebot_link::board::{
    ANGLE_RAD_PER_LSB, ENCODER_COUNTS_PER_REV, MOTOR_DUTY_MAX, MOTOR_DUTY_PER_NM, PERIOD_MS,
    RATE_RAD_S_PER_LSB, SERVO_NEUTRAL_US, SERVO_US_PER_NM,
};
/// Counts per turn of the encoder (spherebot_link::board).
pub const COUNTS_PER_TURN: i32 = ENCODER_COUNTS_PER_REV;
/// Encoder radians per count.
const RAD_PER_COUNT: f32 = 2.0 * core::f32::consts::PI / ENCODER_COUNTS_PER_REV as f32;
/// 1 / T, 1/s.
const RATE: f32 = 1000.0 / PERIOD_MS as f32;

/// The encoder count of the previous period, for x6.
pub struct Estimator {
    last_count: i32,
}

impl Estimator {
    /// Starts from the count now.
    pub fn new(count: i32) -> Self {
        Self { last_count: count }
    }

    /// x1..x8 from one burst and the encoder count; called once per period.
    pub fn update(&mut self, raw: &Raw, count: i32) -> [f32; 8] {
        let angle = |w: i16| f32::from(w) * ANGLE_RAD_PER_LSB;
        let rate = |w: i16| f32::from(w) * RATE_RAD_S_PER_LSB;
        let delta = count.wrapping_sub(self.last_count);
        self.last_count = count;
        [
            angle(raw.accel[0]),
            rate(raw.gyro[0]),
            angle(raw.accel[1]),
            rate(raw.gyro[1]),
            count as f32 * RAD_PER_COUNT,
            delta as f32 * RAD_PER_COUNT * RATE,
            angle(raw.accel[2]),
            rate(raw.gyro[2]),
        ]
    }

    /// The encoder's origin moved by `counts` (see [`encoder::shift`](crate::encoder::shift)).
    pub fn shift(&mut self, counts: i32) {
        self.last_count = self.last_count.wrapping_sub(counts);
    }

    /// Follows the encoder without a burst (a period without a sensor).
    pub fn skip(&mut self, count: i32) {
        self.last_count = count;
    }
}

/// Rounds half away from zero, saturating (`as` saturates).
fn round(v: f32) -> i32 {
    if v >= 0.0 {
        (v + 0.5) as i32
    } else {
        (v - 0.5) as i32
    }
}

/// Servo pulse for τx, in 0.5 µs steps (the servo driver clamps it).
pub fn servo_half_us(tau_x: f32) -> u16 {
    let half_us = round(2.0 * (f32::from(SERVO_NEUTRAL_US) + tau_x * SERVO_US_PER_NM));
    half_us.clamp(0, i32::from(u16::MAX)) as u16
}

/// Motor duty for τy, −255..255.
pub fn motor_duty(tau_y: f32) -> i16 {
    let m = i32::from(MOTOR_DUTY_MAX);
    round(tau_y * MOTOR_DUTY_PER_NM).clamp(-m, m) as i16
}
