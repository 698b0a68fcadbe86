//! The balance servo on Timer1, OC1A (D9): fast PWM mode 14, TOP = ICR1 =
//! 39 999 at clk/8, so 50 Hz with the pulse width in 0.5 µs steps.

use avr_device::atmega328p::{PORTB, TC1};
use spherebot_link::board::{SERVO_NEUTRAL_US, SERVO_RANGE_US};

/// Starts the PWM at the neutral pulse.
pub fn init(tc1: &TC1, portb: &PORTB) {
    neutral(tc1);
    // 40 000 counts of 0.5 µs (clk/8): 20 ms.
    tc1.icr1().write(|w| w.set(39_999));
    // Mode 14 (fast PWM, TOP = ICR1): WGM13:12 = 0b11 in TCCR1B, WGM11:10 =
    // 0b10 in TCCR1A (datasheet §16.11); OC1A non-inverting.
    tc1.tccr1a()
        .write(|w| w.com1a().match_clear().wgm1().set(0b10));
    tc1.tccr1b()
        .write(|w| w.wgm1().set(0b11).cs1().prescale_8());
    portb.ddrb().modify(|_, w| crate::pins::servo!(w).set_bit());
}

/// Sets the pulse width in 0.5 µs steps, clamped to the servo's range;
/// returns what was set.
pub fn set_half_us(tc1: &TC1, half_us: u16) -> u16 {
    let half_us = half_us.clamp(2 * SERVO_RANGE_US.0, 2 * SERVO_RANGE_US.1);
    // Below ICR1 (the range's top is 2 500 µs): a pulse within the frame.
    tc1.ocr1a().write(|w| w.set(half_us));
    half_us
}

/// The neutral pulse (τx = 0); returns it in 0.5 µs steps.
pub fn neutral(tc1: &TC1) -> u16 {
    set_half_us(tc1, 2 * SERVO_NEUTRAL_US)
}
