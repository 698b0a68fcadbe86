//! The robot's hardware constants that the firmware, the PC tools and the
//! firmware's simulation (embedded/sitl) must agree on besides the frames:
//! the control period, the link timeout, the serial rate, and the scalings
//! of the sensors and actuators.
//!
//! The sensor and actuator scalings marked "stand-in" below are the test
//! images' only (feature `test-stand-in`, docs/FIRMWARE.md): there the
//! MPU6050's accelerometer words carry angles and its gyro words rates,
//! mapped straight to states, and the PWM duty is proportional to the
//! torque. The images a builder flashes run the state estimate and the
//! actuator inverses of spherebot-core instead.

/// Control period T of the firmware's loop, ms (100 Hz: UESMC's update
/// takes up to 4 ms on the ATmega328P, docs/EMBEDDED.md).
pub const PERIOD_MS: u16 = 10;
/// Without a valid command frame for this long while running, the firmware
/// fails safe (latched until the next Start), ms.
pub const LINK_TIMEOUT_MS: u16 = 500;
/// Serial rate, baud (UBRR0 = 16 with U2X0: 117 647 baud, +2.1 %).
pub const BAUD: u32 = 115_200;

/// 7-bit I²C address of the MPU6050 (AD0 low).
pub const MPU6050_ADDRESS: u8 = 0x68;
/// What the MPU6050's WHO_AM_I register (0x75) reads.
pub const MPU6050_WHO_AM_I: u8 = 0x68;

/// Stand-in: an accelerometer word is an angle, rad per LSB (±4 rad range).
/// ACCEL_X, _Y, _Z carry x1 (φ), x3 (ζ), x7 (γ).
pub const ANGLE_RAD_PER_LSB: f32 = 1.0 / 8192.0;
/// A gyro word at the ±500 °/s range (65.5 LSB per °/s), rad/s per LSB.
/// GYRO_X, _Y, _Z carry x2 (φ̇), x4 (ζ̇), x8 (γ̇).
pub const RATE_RAD_S_PER_LSB: f32 = core::f32::consts::PI / 180.0 / 65.5;

/// Quadrature counts per revolution of the encoder (4 × 4096 lines). The
/// stand-in reads its angle as x5 (θ) and x6 (θ̇) as its change over one
/// period divided by T.
pub const ENCODER_COUNTS_PER_REV: i32 = 16_384;

/// Servo pulse with τx = 0, µs.
pub const SERVO_NEUTRAL_US: u16 = 1_500;
/// Shortest and longest servo pulse, µs (±90° at 1 000 µs per 90°:
/// spherebot_core::hardware::HobbyServo's default range).
pub const SERVO_RANGE_US: (u16, u16) = (500, 2_500);
/// Stand-in actuator: servo pulse offset per N·m of τx, µs (±8 N·m full scale).
pub const SERVO_US_PER_NM: f32 = 62.5;
/// Stand-in actuator: motor duty steps per N·m of τy (±255 = ±2.55 N·m).
pub const MOTOR_DUTY_PER_NM: f32 = 100.0;
/// The largest motor duty (8-bit timer).
pub const MOTOR_DUTY_MAX: i16 = 255;
