//! The velocity-pendulum motor: PWM on Timer2, OC2A (D11), fast PWM at
//! clk/8 (7.8 kHz), and the direction on D8.

use crate::pins::{motor_dir, motor_pwm};
use avr_device::atmega328p::{PORTB, TC2};
use spherebot_link::board::MOTOR_DUTY_MAX;

/// Starts the timer with the output disconnected (motor off).
pub fn init(tc2: &TC2, portb: &PORTB) {
    off(tc2, portb);
    tc2.tccr2b().write(|w| w.cs2().prescale_8());
    portb.ddrb().modify(|_, w| {
        motor_dir!(w).set_bit();
        motor_pwm!(w).set_bit()
    });
}

/// Motor off: OC2A disconnected and low (fast PWM with OCR2A = 0 still
/// gives a one-count pulse), direction low.
pub fn off(tc2: &TC2, portb: &PORTB) {
    tc2.tccr2a()
        .write(|w| w.wgm2().pwm_fast().com2a().disconnected());
    tc2.ocr2a().write(|w| w.set(0));
    portb.portb().modify(|_, w| {
        motor_dir!(w).clear_bit();
        motor_pwm!(w).clear_bit()
    });
}

/// Drives the motor at `duty` (−255..255, clamped; the sign is the
/// direction); returns the duty set.
pub fn set_duty(tc2: &TC2, portb: &PORTB, duty: i16) -> i16 {
    let duty = duty.clamp(-MOTOR_DUTY_MAX, MOTOR_DUTY_MAX);
    if duty == 0 {
        off(tc2, portb);
        return 0;
    }
    let forward = duty > 0;
    portb.portb().modify(|_, w| motor_dir!(w).bit(forward));
    tc2.ocr2a().write(|w| w.set(duty.unsigned_abs() as u8));
    // OC2A non-inverting: high from BOTTOM to the compare match.
    tc2.tccr2a()
        .write(|w| w.wgm2().pwm_fast().com2a().match_clear());
    duty
}
