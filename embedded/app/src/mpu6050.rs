//! The MPU6050 over the board's I²C: identity check, configuration, the
//! 14-byte burst of accelerometer, temperature and gyro words.

use crate::board::{Board, BusError};
use spherebot_link::board::{MPU6050_ADDRESS, MPU6050_WHO_AM_I};

const SMPLRT_DIV: u8 = 0x19;
const CONFIG: u8 = 0x1A;
const GYRO_CONFIG: u8 = 0x1B;
const ACCEL_CONFIG: u8 = 0x1C;
/// The first of the 14 data registers.
pub const ACCEL_XOUT_H: u8 = 0x3B;
const PWR_MGMT_1: u8 = 0x6B;
/// WHO_AM_I's register.
pub const WHO_AM_I: u8 = 0x75;

/// Why the sensor cannot be used.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ImuError {
    /// The bus transfer failed.
    Bus,
    /// WHO_AM_I read this instead of 0x68.
    Identity(u8),
}

impl From<BusError> for ImuError {
    fn from(_: BusError) -> Self {
        ImuError::Bus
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

impl Raw {
    /// The words of a 14-byte burst.
    pub fn from_bytes(b: &[u8; 14]) -> Self {
        let word = |i: usize| i16::from_be_bytes([b[2 * i], b[2 * i + 1]]);
        Raw {
            accel: [word(0), word(1), word(2)],
            temperature: word(3),
            gyro: [word(4), word(5), word(6)],
        }
    }
}

/// Checks WHO_AM_I and configures: awake on the X-gyro clock, 1 kHz
/// sampling, 44 Hz low-pass, gyro ±250 °/s and accelerometer ±2 g (the
/// ranges of `spherebot_core::attitude::Mpu6050::default_ranges`).
pub fn probe(board: &mut impl Board) -> Result<(), ImuError> {
    let mut id = [0u8];
    board.i2c_read(MPU6050_ADDRESS, WHO_AM_I, &mut id)?;
    if id[0] != MPU6050_WHO_AM_I {
        return Err(ImuError::Identity(id[0]));
    }
    for (reg, value) in [
        (PWR_MGMT_1, 0x01),
        (SMPLRT_DIV, 0x00),
        (CONFIG, 0x03),
        (GYRO_CONFIG, 0x00),
        (ACCEL_CONFIG, 0x00),
    ] {
        board.i2c_write(MPU6050_ADDRESS, &[reg, value])?;
    }
    Ok(())
}

/// Reads the 14 data registers from ACCEL_XOUT_H in one burst.
pub fn read(board: &mut impl Board) -> Result<Raw, ImuError> {
    let mut b = [0u8; 14];
    board.i2c_read(MPU6050_ADDRESS, ACCEL_XOUT_H, &mut b)?;
    Ok(Raw::from_bytes(&b))
}
