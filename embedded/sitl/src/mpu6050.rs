//! A virtual MPU6050 on the TWI bus: the register file, WHO_AM_I, the
//! configuration writes, and the data registers filled at the start of each
//! burst: from a measured state (the simulator's `[sensor]` model) through
//! the firmware's stand-in scaling (spherebot_link::board), or the raw words
//! of spherebot_sim::imu's MPU6050 model for the Nano image (the chain). Faults: NACK (the
//! chip does not answer its address) and frozen data (the data registers
//! stop changing).

use crate::simavr::twi;
use spherebot_link::board::{
    ANGLE_RAD_PER_LSB, MPU6050_ADDRESS, MPU6050_WHO_AM_I, RATE_RAD_S_PER_LSB,
};

/// ACCEL_XOUT_H, the first data register.
pub const ACCEL_XOUT_H: u8 = 0x3B;
const WHO_AM_I: u8 = 0x75;
const PWR_MGMT_1: u8 = 0x6B;

/// What the device does on the bus.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Health {
    /// Answers and samples.
    Ok,
    /// Does not acknowledge its address (absent or dead chip).
    Nack,
    /// Answers, but its data registers keep the last sample.
    Frozen,
}

/// The register model and the bus state of one transfer.
pub struct Mpu6050 {
    regs: [u8; 128],
    pointer: u8,
    selected: bool,
    /// The next written byte sets the register pointer.
    expect_pointer: bool,
    /// Current behaviour.
    pub health: Health,
    /// Register writes seen (address, value), for the configuration check.
    pub writes: Vec<(u8, u8)>,
    /// Reads of WHO_AM_I seen.
    pub identity_reads: u32,
    /// Bursts started (a read pointer set to ACCEL_XOUT_H).
    pub bursts: u64,
}

/// One word in the big-endian register pair at `at`.
fn put(regs: &mut [u8; 128], at: usize, value: f64, lsb: f32) {
    let w = (value / f64::from(lsb)).round().clamp(-32768.0, 32767.0) as i16;
    regs[at..at + 2].copy_from_slice(&w.to_be_bytes());
}

impl Default for Mpu6050 {
    fn default() -> Self {
        Self::new()
    }
}

impl Mpu6050 {
    /// At power-on: asleep (PWR_MGMT_1 = 0x40), data zero.
    pub fn new() -> Self {
        let mut regs = [0u8; 128];
        regs[usize::from(WHO_AM_I)] = MPU6050_WHO_AM_I;
        regs[usize::from(PWR_MGMT_1)] = 0x40;
        Self {
            regs,
            pointer: 0,
            selected: false,
            expect_pointer: false,
            health: Health::Ok,
            writes: Vec::new(),
            identity_reads: 0,
            bursts: 0,
        }
    }

    /// The register `reg`.
    pub fn register(&self, reg: u8) -> u8 {
        self.regs[usize::from(reg & 0x7F)]
    }

    /// Fills the data registers from a measured state x1..x8 (stand-in:
    /// accel X, Y, Z ← x1, x3, x7; gyro X, Y, Z ← x2, x4, x8; temperature
    /// 25 °C), unless the data are frozen.
    pub fn sample(&mut self, y: &[f64; 8]) {
        if self.health == Health::Frozen {
            return;
        }
        let r = &mut self.regs;
        let at = usize::from(ACCEL_XOUT_H);
        put(r, at, y[0], ANGLE_RAD_PER_LSB);
        put(r, at + 2, y[2], ANGLE_RAD_PER_LSB);
        put(r, at + 4, y[6], ANGLE_RAD_PER_LSB);
        // TEMP_OUT = (T − 36.53) · 340
        r[at + 6..at + 8].copy_from_slice(&(((25.0 - 36.53) * 340.0) as i16).to_be_bytes());
        put(r, at + 8, y[1], RATE_RAD_S_PER_LSB);
        put(r, at + 10, y[3], RATE_RAD_S_PER_LSB);
        put(r, at + 12, y[7], RATE_RAD_S_PER_LSB);
    }

    /// Fills the data registers with the seven words of a burst (accel x,
    /// y, z, temperature, gyro x, y, z: spherebot_sim::imu's sensor model),
    /// unless the data are frozen.
    pub fn sample_raw(&mut self, words: &[i16; 7]) {
        if self.health == Health::Frozen {
            return;
        }
        let at = usize::from(ACCEL_XOUT_H);
        for (i, w) in words.iter().enumerate() {
            self.regs[at + 2 * i..at + 2 * i + 2].copy_from_slice(&w.to_be_bytes());
        }
    }

    /// One TWI message from the master; returns the reply to raise, if
    /// any, and whether a burst from ACCEL_XOUT_H starts now (the caller
    /// then samples the plant, before any data byte leaves).
    pub fn on_message(&mut self, msg: u8, addr: u8, data: u8) -> (Option<u32>, bool) {
        if msg & twi::STOP != 0 {
            self.selected = false;
        }
        if msg & twi::START != 0 {
            self.selected = addr >> 1 == MPU6050_ADDRESS && self.health != Health::Nack;
            self.expect_pointer = addr & 1 == 0;
            if self.selected {
                return (Some(twi::pack(twi::ACK, addr, 1)), false);
            }
            return (None, false);
        }
        if !self.selected {
            return (None, false);
        }
        if msg & twi::WRITE != 0 {
            let mut burst = false;
            if self.expect_pointer {
                self.pointer = data & 0x7F;
                self.expect_pointer = false;
                if self.pointer == ACCEL_XOUT_H {
                    self.bursts += 1;
                    burst = true;
                }
            } else {
                self.writes.push((self.pointer, data));
                if !(ACCEL_XOUT_H..ACCEL_XOUT_H + 14).contains(&self.pointer)
                    && self.pointer != WHO_AM_I
                {
                    self.regs[usize::from(self.pointer)] = data;
                }
                self.pointer = (self.pointer + 1) & 0x7F;
            }
            return (Some(twi::pack(twi::ACK, addr, 1)), burst);
        }
        if msg & twi::READ != 0 {
            if self.pointer == WHO_AM_I {
                self.identity_reads += 1;
            }
            let v = self.regs[usize::from(self.pointer)];
            self.pointer = (self.pointer + 1) & 0x7F;
            return (Some(twi::pack(twi::READ, addr, v)), false);
        }
        (None, false)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The scaling inverts the firmware's: a rate of 1 rad/s is 65.5·180/π ≈ 3753 LSB.
    #[test]
    fn words_follow_the_stand_in_scaling() {
        let mut m = Mpu6050::new();
        m.sample(&[0.1, 1.0, 0.0, 0.0, 0.0, 0.0, -0.2, 0.0]);
        let w = |r: u8| i16::from_be_bytes([m.register(r), m.register(r + 1)]);
        assert_eq!(w(0x3B), 819); // 0.1 · 8192
        assert_eq!(w(0x3F), -1638);
        assert_eq!(
            w(0x43),
            (65.5f64 * 180.0 / std::f64::consts::PI).round() as i16
        );
    }

    #[test]
    fn a_nacking_chip_does_not_answer_its_address() {
        let mut m = Mpu6050::new();
        assert!(m.on_message(twi::START, 0xD0, 0).0.is_some());
        m.health = Health::Nack;
        assert!(m.on_message(twi::START, 0xD0, 0).0.is_none());
    }
}
