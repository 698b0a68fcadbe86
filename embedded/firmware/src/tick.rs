//! The 1 kHz tick on Timer0 (CTC, /64, OCR0A = 249): a millisecond counter
//! the loop sleeps on, and a microsecond clock for the loop timing.

use avr_device::atmega328p::TC0;
use avr_device::interrupt::{self, Mutex};
use core::cell::Cell;

static MILLIS: Mutex<Cell<u32>> = Mutex::new(Cell::new(0));

/// Starts the tick.
pub fn init(tc0: &TC0) {
    tc0.tccr0a().write(|w| w.wgm0().ctc());
    // 250 counts of 4 µs: 1 ms.
    tc0.ocr0a().write(|w| w.set(249));
    tc0.tcnt0().write(|w| w.set(0));
    tc0.tccr0b().write(|w| w.cs0().prescale_64()); // 4 µs per count
    tc0.timsk0().write(|w| w.ocie0a().set_bit());
}

#[avr_device::interrupt(atmega328p)]
fn TIMER0_COMPA() {
    interrupt::free(|cs| {
        let m = MILLIS.borrow(cs);
        m.set(m.get().wrapping_add(1));
    });
}

/// Milliseconds since the tick started.
pub fn millis() -> u32 {
    interrupt::free(|cs| MILLIS.borrow(cs).get())
}

/// Microseconds since the tick started (4 µs resolution), wrapping.
pub fn micros(tc0: &TC0) -> u32 {
    interrupt::free(|cs| {
        let mut ms = MILLIS.borrow(cs).get();
        let mut count = tc0.tcnt0().read().bits();
        // A compare match pending but not yet serviced: the counter wrapped.
        if tc0.tifr0().read().ocf0a().bit_is_set() {
            count = tc0.tcnt0().read().bits();
            ms = ms.wrapping_add(1);
        }
        ms.wrapping_mul(1000).wrapping_add(u32::from(count) * 4)
    })
}

/// Sleeps (idle mode) until `millis() >= deadline` (wrapping compare),
/// calling `on_wake` after every wake-up before it (a tick or a received
/// byte), with interrupts on.
pub fn sleep_until(deadline: u32, mut on_wake: impl FnMut()) {
    loop {
        interrupt::disable();
        let now = interrupt::free(|cs| MILLIS.borrow(cs).get());
        if (now.wrapping_sub(deadline) as i32) >= 0 {
            // SAFETY: interrupts were on before (the loop runs with them on).
            unsafe { interrupt::enable() };
            return;
        }
        // `sei` takes effect after the next instruction: no tick is lost
        // between the check and the sleep. SMCR has SE set (idle mode).
        // SAFETY: re-enabling interrupts and sleeping until the next one.
        unsafe { core::arch::asm!("sei", "sleep") };
        on_wake();
    }
}
