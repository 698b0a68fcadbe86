//! What the timer registers the firmware wrote ask of the actuators, read
//! from the data space rather than from pin edges: torques through the
//! stand-in actuator of spherebot_link::board (duty proportional to
//! torque), or the servo's horn and the motor's duty ([`Models`]) for the
//! run loop's actuator models (spherebot_sim's `dc_motor` and `servo`, as
//! `[hardware]` in `spherebot simulate`).

use spherebot_core::hardware::HardwareParams;
use spherebot_link::board::{MOTOR_DUTY_MAX, MOTOR_DUTY_PER_NM, SERVO_NEUTRAL_US, SERVO_US_PER_NM};

const TCCR1A: usize = 0x80;
const OCR1AL: usize = 0x88;
const TCNT1L: usize = 0x84;
const TCCR2A: usize = 0xB0;
const OCR2A: usize = 0xB3;
const PORTB: usize = 0x25;
/// COM1A1 / COM2A1: the compare output drives the pin.
const COM_A1: u8 = 1 << 7;
/// PB0: motor direction.
const DIR: u8 = 1 << 0;

/// What the timers drive now.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Pwm {
    /// Servo pulse, 0.5 µs units; `None` when OC1A is disconnected (no pulses).
    pub servo_half_us: Option<u16>,
    /// Motor duty −255..255 (0 when OC2A is disconnected).
    pub motor_duty: i16,
}

/// Reads the registers.
pub fn read(data: &[u8]) -> Pwm {
    let servo =
        (data[TCCR1A] & COM_A1 != 0).then(|| u16::from_le_bytes([data[OCR1AL], data[OCR1AL + 1]]));
    let duty = if data[TCCR2A] & COM_A1 != 0 {
        i16::from(data[OCR2A])
    } else {
        0
    };
    Pwm {
        servo_half_us: servo,
        motor_duty: if data[PORTB] & DIR != 0 { duty } else { -duty },
    }
}

impl Pwm {
    /// (τx, τy), N·m: the servo's offset from neutral and the motor duty,
    /// each through the stand-in's scale; no pulses is no torque.
    pub fn torque(&self) -> [f64; 2] {
        let tau_x = self.servo_half_us.map_or(0.0, |h| {
            (f64::from(h) / 2.0 - f64::from(SERVO_NEUTRAL_US)) / f64::from(SERVO_US_PER_NM)
        });
        [
            tau_x,
            f64::from(self.motor_duty) / f64::from(MOTOR_DUTY_PER_NM),
        ]
    }

    /// True when the motor is off and the servo at neutral (or limp).
    pub fn is_safe(&self) -> bool {
        self.motor_duty == 0 && self.servo_half_us.is_none_or(|h| h == 2 * SERVO_NEUTRAL_US)
    }
}

/// What the servo and the motor are driven with, from the PWM registers:
/// the servo's horn angle from the pulse width (`HobbyServo::pulse`
/// inverted), taken at the start of each Timer1 frame (TCNT1 wrapping:
/// OCR1A is double-buffered, so a frame's pulse is the compare value at
/// its start), limp while OC1A sends no pulses; the motor's duty from
/// OCR2A/255 with the direction pin. The run loop's servo and DC-motor
/// models (spherebot_sim::run::Drive) turn them into torques.
pub struct Models {
    hardware: HardwareParams<f64>,
    /// The horn angle of the current frame; `None` when no pulse.
    horn: Option<f64>,
    last_tcnt1: u16,
    started: bool,
}

/// One step's drive and whether it saturated.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Commanded {
    /// The horn angle of the frame, rad from neutral (`None`: limp).
    pub horn: Option<f64>,
    /// The motor's duty, −1..1.
    pub duty: f64,
    /// The motor's duty was at ±1.
    pub motor_saturated: bool,
    /// The servo's pulse was at the end of its range.
    pub servo_saturated: bool,
}

impl Models {
    /// The drive of `hardware`'s servo and motor.
    pub fn new(hardware: &HardwareParams<f64>) -> Self {
        Self {
            hardware: *hardware,
            horn: None,
            last_tcnt1: 0,
            started: false,
        }
    }

    /// The drive the registers in `data` ask for now.
    pub fn drive(&mut self, data: &[u8]) -> Commanded {
        let pwm = read(data);
        let tcnt1 = u16::from_le_bytes([data[TCNT1L], data[TCNT1L + 1]]);
        let s = &self.hardware.servo;
        let horn = |half_us: u16| (f64::from(half_us) / 2.0 - s.centre_pulse) / s.pulse_per_radian;
        if !self.started || tcnt1 < self.last_tcnt1 || pwm.servo_half_us.is_none() {
            self.horn = pwm.servo_half_us.map(horn);
            self.started = true;
        }
        self.last_tcnt1 = tcnt1;
        Commanded {
            horn: self.horn,
            duty: f64::from(pwm.motor_duty) / f64::from(MOTOR_DUTY_MAX),
            motor_saturated: pwm.motor_duty.abs() == MOTOR_DUTY_MAX,
            servo_saturated: self.horn.is_some_and(|h| h.abs() >= s.range - 1e-9),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn registers_to_torque() {
        let mut d = vec![0u8; 0x900];
        d[TCCR1A] = COM_A1;
        d[OCR1AL..OCR1AL + 2].copy_from_slice(&3125u16.to_le_bytes()); // 1562.5 µs
        d[TCCR2A] = COM_A1 | 0b11;
        d[OCR2A] = 150;
        let p = read(&d);
        assert_eq!(p.torque(), [1.0, -1.5]);
        d[PORTB] = DIR;
        assert_eq!(read(&d).torque()[1], 1.5);
        d[TCCR2A] = 0b11;
        assert!(read(&d).motor_duty == 0);
    }
}
