//! The quadrature encoder on INT0 (A, D2) and INT1 (B, D3): both edges of
//! both channels counted (×4 decoding) in the interrupts.

use crate::pins::{ENCODER_A, ENCODER_B};
use avr_device::atmega328p::{EXINT, PORTD};
use avr_device::interrupt::{self, Mutex};
use core::cell::Cell;

static COUNT: Mutex<Cell<i32>> = Mutex::new(Cell::new(0));

/// Enables both interrupts on any edge, inputs with pull-ups.
pub fn init(exint: &EXINT, portd: &PORTD) {
    // SAFETY (all writes): datasheet §13.2: ISC00 and ISC10 = any change.
    portd
        .portd()
        .modify(|r, w| unsafe { w.bits(r.bits() | ENCODER_A | ENCODER_B) });
    exint.eicra().write(|w| unsafe { w.bits(0b0101) });
    exint.eifr().write(|w| unsafe { w.bits(0b11) });
    exint.eimsk().write(|w| unsafe { w.bits(0b11) });
}

/// The pins A and B now.
#[inline(always)]
fn levels() -> (bool, bool) {
    // SAFETY: reading the port input register has no side effect.
    let pind = unsafe { (*PORTD::ptr()).pind().read().bits() };
    (pind & ENCODER_A != 0, pind & ENCODER_B != 0)
}

// A changed: forward when A and B now differ (A leads B).
#[avr_device::interrupt(atmega328p)]
fn INT0() {
    let (a, b) = levels();
    step(if a != b { 1 } else { -1 });
}

// B changed: forward when A and B are now equal.
#[avr_device::interrupt(atmega328p)]
fn INT1() {
    let (a, b) = levels();
    step(if a == b { 1 } else { -1 });
}

#[inline(always)]
fn step(d: i32) {
    interrupt::free(|cs| {
        let c = COUNT.borrow(cs);
        c.set(c.get().wrapping_add(d));
    });
}

/// Moves the count's origin: the count drops by `counts` (the edges keep
/// counting from there).
#[cfg_attr(feature = "chain", allow(dead_code))]
pub fn shift(counts: i32) {
    interrupt::free(|cs| {
        let c = COUNT.borrow(cs);
        c.set(c.get().wrapping_sub(counts));
    });
}

/// The count now (counts since reset, less the shifts).
pub fn count() -> i32 {
    interrupt::free(|cs| COUNT.borrow(cs).get())
}
