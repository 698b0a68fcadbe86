//! The watchdog: resets the chip when the loop stops feeding it (a hang).

use avr_device::atmega328p::{CPU, WDT};

/// Reads and clears the reset cause, then arms the watchdog (64 ms).
/// Returns true when the last reset came from the watchdog.
pub fn init(cpu: &CPU, wdt: &WDT) -> bool {
    let by_watchdog = cpu.mcusr().read().wdrf().bit_is_set();
    avr_device::interrupt::free(|_| {
        feed();
        // WDRF must be cleared before WDE can change (datasheet §10.9.2).
        cpu.mcusr().write(|w| {
            w.porf().clear_bit().extrf().clear_bit();
            w.borf().clear_bit().wdrf().clear_bit()
        });
        // The timed sequence: WDCE and WDE, then the new value within 4
        // cycles: reset on timeout, WDP3..0 = 0010, 8 K cycles of the
        // 128 kHz oscillator: 64 ms, six periods.
        wdt.wdtcsr().write(|w| w.wdce().set_bit().wde().set_bit());
        wdt.wdtcsr()
            .write(|w| w.wde().set_bit().wdph().clear_bit().wdpl().cycles_8k());
    });
    by_watchdog
}

/// Restarts the watchdog's count.
#[inline(always)]
pub fn feed() {
    avr_device::asm::wdr();
}
