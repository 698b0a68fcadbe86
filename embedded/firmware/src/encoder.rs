//! The quadrature encoder on INT0 (A, D2) and INT1 (B, D3): both edges of
//! both channels counted (×4 decoding) in the interrupts.

use crate::pins::{encoder_a, encoder_b};
use avr_device::atmega328p::{EXINT, PORTD};
use avr_device::interrupt::{self, Mutex};
use core::cell::Cell;

static COUNT: Mutex<Cell<i32>> = Mutex::new(Cell::new(0));

/// Enables both interrupts on any edge, inputs with pull-ups.
pub fn init(exint: &EXINT, portd: &PORTD) {
    portd.portd().modify(|_, w| {
        encoder_a!(w).set_bit();
        encoder_b!(w).set_bit()
    });
    // ISCn = 0b01: any logical change (datasheet §13.2.1).
    exint
        .eicra()
        .write(|w| w.isc0().val_0x01().isc1().val_0x01());
    // INTF1:0 written 1: flags an earlier edge left are cleared.
    exint.eifr().write(|w| w.intf().set(0b11));
    exint.eimsk().write(|w| w.int0().set_bit().int1().set_bit());
}

/// The pins A and B now.
#[inline(always)]
fn levels() -> (bool, bool) {
    // SAFETY: reading the port input register has no side effect.
    let pind = unsafe { (*PORTD::ptr()).pind().read() };
    (encoder_a!(pind).bit_is_set(), encoder_b!(pind).bit_is_set())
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
