//! The calibration report, robot → PC: what the image measured while the
//! robot stood still after power-on (the gyro bias and the box's attitude
//! from the accelerometer, `spherebot_core::attitude`), sent once, in the
//! period its state estimate becomes ready (or the next, when that period
//! carries the boot frame).
//!
//! Payload (12 bytes): the gyro bias x, y, z in 10⁻⁴ rad/s, the box's lean
//! and pitch in 10⁻⁴ rad, each an i16 (saturated at ±3.2767), then the
//! number of times the calibration started again because the robot moved,
//! u16. The bias resolves 0.006 °/s, finer than the MPU6050's 0.0076 °/s
//! LSB at ±250 °/s. Frame: 18 bytes, which fits beside a telemetry frame in
//! one period (as the boot frame; never both in one period).

use crate::frame::{fixed_payload, FrameError, Message, Writer, FRAME_OVERHEAD, MAX_PAYLOAD};

/// Kind byte of a [`Calibration`] frame.
pub const KIND_CALIBRATION: u8 = 0x83;
/// Payload bytes of a [`Calibration`] frame.
pub const CALIBRATION_PAYLOAD: usize = 12;
/// Bytes of a whole [`Calibration`] frame.
pub const CALIBRATION_FRAME: usize = CALIBRATION_PAYLOAD + FRAME_OVERHEAD;

/// The wire's unit of every field: 10⁻⁴ (rad/s or rad).
const UNIT: f32 = 1e-4;

/// What the calibration measured.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Calibration {
    /// The gyro bias about the box's x, y, z, rad/s (the mean rate over the
    /// still second), to 10⁻⁴ rad/s.
    pub gyro_bias: [f32; 3],
    /// The box's lean λ (`spherebot_core::kinematics::BoxAttitude`) when
    /// the calibration completed, rad, to 10⁻⁴: the pose switched on in.
    pub lean: f32,
    /// The box's pitch γ_b then, rad, to 10⁻⁴.
    pub pitch: f32,
    /// Times the calibration started again because the robot moved.
    pub restarts: u16,
}

/// `v` in wire units, saturated (NaN as 0).
fn to_wire(v: f32) -> i16 {
    // Rounded half away from zero (`as` truncates, saturates and maps NaN
    // to 0; no_std has no `f32::round`).
    let x = v / UNIT;
    (if x >= 0.0 { x + 0.5 } else { x - 0.5 }) as i16
}

impl Message for Calibration {
    fn write_payload(&self, out: &mut [u8; MAX_PAYLOAD]) -> (u8, usize) {
        let mut w = Writer::new(out);
        for v in self.gyro_bias.iter().chain([&self.lean, &self.pitch]) {
            w.i16(to_wire(*v));
        }
        w.u16(self.restarts);
        debug_assert_eq!(w.len, CALIBRATION_PAYLOAD);
        (KIND_CALIBRATION, w.len)
    }

    fn read_payload(kind: u8, payload: &[u8]) -> Result<Self, FrameError> {
        let mut r = fixed_payload(kind, KIND_CALIBRATION, payload, CALIBRATION_PAYLOAD)?;
        let mut c = Calibration::default();
        for v in c.gyro_bias.iter_mut() {
            *v = f32::from(r.i16()) * UNIT;
        }
        c.lean = f32::from(r.i16()) * UNIT;
        c.pitch = f32::from(r.i16()) * UNIT;
        c.restarts = r.u16();
        Ok(c)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::telemetry::TELEMETRY_FRAME;

    #[test]
    fn fits_beside_a_telemetry_frame_in_one_period() {
        let bytes_per_period =
            crate::board::BAUD as usize / 10 * crate::board::PERIOD_MS as usize / 1000;
        assert!(TELEMETRY_FRAME + CALIBRATION_FRAME <= bytes_per_period);
    }

    #[test]
    fn round_trips_to_its_resolution_and_saturates() {
        let c = Calibration {
            gyro_bias: [0.012_34, -0.000_06, 0.0],
            lean: -0.4,
            pitch: -0.01,
            restarts: 3,
        };
        let mut buf = [0u8; MAX_PAYLOAD];
        let (kind, n) = c.write_payload(&mut buf);
        let back = Calibration::read_payload(kind, &buf[..n]).unwrap();
        for (a, b) in back
            .gyro_bias
            .iter()
            .chain([&back.lean, &back.pitch])
            .zip(c.gyro_bias.iter().chain([&c.lean, &c.pitch]))
        {
            assert!((a - b).abs() <= 0.5 * UNIT + 1e-7, "{a} vs {b}");
        }
        assert_eq!(back.restarts, 3);
        let wild = Calibration {
            gyro_bias: [f32::NAN, 1e9, -1e9],
            ..c
        };
        let (kind, n) = wild.write_payload(&mut buf);
        let back = Calibration::read_payload(kind, &buf[..n]).unwrap();
        assert_eq!(back.gyro_bias, [0.0, 32767.0 * UNIT, -32768.0 * UNIT]);
    }
}
