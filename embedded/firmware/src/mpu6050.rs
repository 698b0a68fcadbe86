//! The MPU6050 on the TWI bus: identity check, configuration, the 14-byte
//! burst of accelerometer, temperature and gyro words.

use crate::twi::{self, TwiError};
use avr_device::atmega328p::TWI;
use spherebot_link::board::{MPU6050_ADDRESS, MPU6050_WHO_AM_I};

const SMPLRT_DIV: u8 = 0x19;
const CONFIG: u8 = 0x1A;
const GYRO_CONFIG: u8 = 0x1B;
const ACCEL_CONFIG: u8 = 0x1C;
const ACCEL_XOUT_H: u8 = 0x3B;
const PWR_MGMT_1: u8 = 0x6B;
const WHO_AM_I: u8 = 0x75;

/// Why the sensor cannot be used.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ImuError {
    /// The bus transfer failed.
    Bus(TwiError),
    /// WHO_AM_I read this instead of 0x68.
    Identity(u8),
}

impl From<TwiError> for ImuError {
    fn from(e: TwiError) -> Self {
        ImuError::Bus(e)
    }
}

/// One burst: the raw words, big-endian on the wire.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Raw {
    /// ACCEL_XOUT, _YOUT, _ZOUT.
    pub accel: [i16; 3],
    /// TEMP_OUT.
    pub temperature: i16,
    /// GYRO_XOUT, _YOUT, _ZOUT.
    pub gyro: [i16; 3],
}

/// GYRO_CONFIG: ±250 °/s with the estimator (the range of
/// spherebot_core::attitude::Mpu6050::default_ranges), ±500 °/s for the
/// test image's stand-in rate words (spherebot_link::board).
const GYRO_RANGE: u8 = if cfg!(feature = "test-stand-in") {
    0x08
} else {
    0x00
};

/// Checks WHO_AM_I and configures: awake on the X-gyro clock, 1 kHz
/// sampling, 44 Hz low-pass, the gyro range above, accelerometer ±2 g.
pub fn probe(twi: &TWI) -> Result<(), ImuError> {
    let mut id = [0u8];
    twi::read_registers(twi, MPU6050_ADDRESS, WHO_AM_I, &mut id)?;
    if id[0] != MPU6050_WHO_AM_I {
        return Err(ImuError::Identity(id[0]));
    }
    for (reg, value) in [
        (PWR_MGMT_1, 0x01),
        (SMPLRT_DIV, 0x00),
        (CONFIG, 0x03),
        (GYRO_CONFIG, GYRO_RANGE),
        (ACCEL_CONFIG, 0x00),
    ] {
        twi::write_register(twi, MPU6050_ADDRESS, reg, value)?;
    }
    Ok(())
}

/// Reads the 14 data registers from ACCEL_XOUT_H in one burst.
pub fn read(twi: &TWI) -> Result<Raw, ImuError> {
    let mut b = [0u8; 14];
    twi::read_registers(twi, MPU6050_ADDRESS, ACCEL_XOUT_H, &mut b)?;
    let word = |i: usize| i16::from_be_bytes([b[2 * i], b[2 * i + 1]]);
    Ok(Raw {
        accel: [word(0), word(1), word(2)],
        temperature: word(3),
        gyro: [word(4), word(5), word(6)],
    })
}
