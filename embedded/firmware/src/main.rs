//! spherebot's Arduino Nano (ATmega328P, 16 MHz) firmware.
//!
//! The board layer under spherebot-app (`board`): one loop at 100 Hz from
//! the 1 kHz tick, sleeping (the link drained at each wake-up) until the
//! period starts, then one period of the application (the MPU6050 burst,
//! the encoder, the state estimate, start-up, UESMC, the inverses, the
//! PWMs, one telemetry frame), the overrun check, the watchdog fed. This
//! image does not fit the ATmega328P (docs/FIRMWARE.md: build.rs links it
//! for 64 KiB of flash and 8 KiB of RAM, for the SITL's measurements);
//! the board a builder flashes is the Nano 33 BLE (embedded/nrf52840).
//! The loop is `chain`'s; with the test-only feature `test-stand-in` the
//! image is the SITL machinery's test image instead (`stand_in_loop`).
//! docs/FIRMWARE.md has the pin map, the frames, the failsafe rules and
//! the measured budgets.
#![no_std]
#![no_main]
#![feature(abi_avr_interrupt, asm_experimental_arch)]

#[cfg(all(feature = "chain", feature = "test-stand-in"))]
compile_error!("one of the features chain (the default) and test-stand-in");
#[cfg(not(any(feature = "chain", feature = "test-stand-in")))]
compile_error!("one of the features chain (the default) and test-stand-in");

// The drivers, both images'.
mod encoder;
mod motor;
mod pins;
mod servo;
mod tick;
mod twi;
mod usart;
mod watchdog;

// The one place a feature chooses the image; main and the loops carry no
// feature of their own. The image: spherebot-app's chain over this board.
#[cfg(feature = "chain")]
mod board;
#[cfg(feature = "chain")]
mod chain;
#[cfg(feature = "chain")]
use chain as image;
// The test image: its own loop and what only it uses.
#[cfg(feature = "test-stand-in")]
mod control;
#[cfg(feature = "test-stand-in")]
mod identity;
#[cfg(feature = "test-stand-in")]
mod inbox;
#[cfg(feature = "test-stand-in")]
mod mpu6050;
#[cfg(feature = "test-stand-in")]
mod stand_in;
#[cfg(feature = "test-stand-in")]
mod stand_in_loop;
// The supervisor is the board-independent application's (embedded/app),
// which the test image does not link (it would bring spherebot-core's
// two-component UE, ~7.7 KiB, past the 328P's flash).
#[cfg(feature = "test-stand-in")]
#[path = "../../app/src/supervisor.rs"]
mod supervisor;
#[cfg(feature = "test-stand-in")]
use stand_in_loop as image;

use avr_device::atmega328p::Peripherals;

// avr-libc's libm.a and libc.a ahead of compiler-builtins on the link line:
// its float arithmetic, sin, cos, asin, exp, sqrt, memcpy and memset.
#[link(name = "m")]
#[link(name = "c")]
extern "C" {}

/// Byte the free RAM is painted with at boot; the simulation finds the
/// deepest stack as the lowest byte that changed.
const PAINT: u8 = 0xA5;
extern "C" {
    /// First free RAM byte after .data and .bss (avr-libc's linker script).
    static __heap_start: u8;
}

/// Outputs off from anywhere: motor off, servo neutral.
fn outputs_off(dp: &Peripherals) {
    motor::off(&dp.TC2, &dp.PORTB);
    servo::neutral(&dp.TC1);
}

#[panic_handler]
fn panic(_: &core::panic::PanicInfo) -> ! {
    avr_device::interrupt::disable();
    // SAFETY: the program is over; nothing else touches the peripherals.
    let dp = unsafe { Peripherals::steal() };
    outputs_off(&dp);
    // Not fed: the watchdog resets the chip.
    loop {}
}

/// Paints [__heap_start, SP − 32) with PAINT.
#[inline(always)]
fn paint_free_ram(dp: &Peripherals) {
    let start = core::ptr::addr_of!(__heap_start) as u16;
    let _ = dp;
    // SAFETY: reading SPL and SPH (data-space 0x5D, 0x5E).
    let sp = unsafe {
        u16::from(core::ptr::read_volatile(0x5D as *const u8))
            | (u16::from(core::ptr::read_volatile(0x5E as *const u8)) << 8)
    };
    let mut a = start;
    while a < sp.saturating_sub(32) {
        // SAFETY: free RAM between the statics and the live stack.
        unsafe { core::ptr::write_volatile(a as *mut u8, PAINT) };
        a += 1;
    }
}

/// The timing probe (D12): high while the loop is awake.
fn awake(dp: &Peripherals, on: bool) {
    dp.PORTB.portb().modify(|_, w| pins::awake!(w).bit(on));
}

/// The run LED (D13): on while the loop is closed.
fn run_led(dp: &Peripherals, on: bool) {
    dp.PORTB.portb().modify(|_, w| pins::run_led!(w).bit(on));
}

#[avr_device::entry]
fn main() -> ! {
    // SAFETY: the only owner of the peripherals, taken once.
    let dp = unsafe { Peripherals::steal() };
    let by_watchdog = watchdog::init(&dp.CPU, &dp.WDT);
    image::keep_identity();
    paint_free_ram(&dp);
    servo::init(&dp.TC1, &dp.PORTB);
    motor::init(&dp.TC2, &dp.PORTB);
    dp.PORTB.ddrb().modify(|_, w| {
        pins::awake!(w).set_bit();
        pins::run_led!(w).set_bit()
    });
    dp.PORTC.portc().modify(|_, w| {
        pins::sda!(w).set_bit();
        pins::scl!(w).set_bit()
    });
    // Sleep enabled, idle mode (the timers and the USART keep running).
    dp.CPU.smcr().write(|w| w.sm().idle().se().set_bit());
    twi::init(&dp.TWI);
    usart::init(&dp.USART0);
    encoder::init(&dp.EXINT, &dp.PORTD);
    tick::init(&dp.TC0);
    // SAFETY: every interrupt's shared state is behind a Mutex.
    unsafe { avr_device::interrupt::enable() };
    image::start(&dp, by_watchdog)
}
