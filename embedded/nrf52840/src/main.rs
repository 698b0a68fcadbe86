//! spherebot's Arduino Nano 33 BLE (nRF52840, Cortex-M4F at 64 MHz)
//! firmware: the board layer under spherebot-app.
//!
//! A polled loop at 100 Hz on TIMER0's compare: wait (draining the
//! link), then one period of the application (MPU6050 burst over TWIM0,
//! QDEC, estimate, start-up, UESMC, inverses, PWM, one telemetry frame
//! on UARTE0), the overrun check, the watchdog fed. docs/FIRMWARE.md has
//! the pin map, the flashing and the measured budgets.
#![no_std]
#![no_main]

mod board;
mod pins;

use board::{Dma, Nano33Ble, RX_RING, TX_BUFFER};
use cortex_m_rt::entry;
use nrf52840_hal::clocks::Clocks;
use nrf52840_hal::gpio::{p0, p1, Level};
use nrf52840_hal::pac;
use nrf52840_hal::ppi;
use nrf52840_hal::qdec::{self, Qdec, SamplePeriod};
use nrf52840_hal::twim::{self, Twim};
use nrf52840_hal::wdt::{count, Watchdog};
use spherebot_app::App;
use spherebot_link::board::PERIOD_MS;

/// The period, µs of TIMER0.
const PERIOD_US: u32 = PERIOD_MS as u32 * 1000;
/// The watchdog's timeout, LFCLK ticks (32 768 Hz): 64 ms, six periods
/// (the ATmega328P image's).
const WATCHDOG_TICKS: u32 = 64 * 32_768 / 1000;
/// Byte the free RAM is painted with at boot; a simulation finds the
/// deepest stack as the lowest byte that changed.
const PAINT: u8 = 0xA5;

/// What this image is (spherebot_app::identity), in flash.
#[used]
#[no_mangle]
pub static SPHEREBOT_IDENTITY: [u8; spherebot_app::identity::LEN] =
    spherebot_app::identity::line(<Nano33Ble as spherebot_app::Board>::ID);

/// The peripherals' EasyDMA buffers (RAM: EasyDMA cannot read flash).
static mut DMA: Dma = Dma {
    rx: [0; RX_RING],
    tx: [0; TX_BUFFER],
    servo: [board::FALLING_EDGE],
    motor: [board::FALLING_EDGE],
};

/// Called while the loop waits for its tick: a simulation skips its time
/// to the next event here.
#[no_mangle]
#[inline(never)]
pub extern "C" fn spherebot_idle() {
    cortex_m::asm::nop();
}

extern "C" {
    /// The first RAM byte after .data, .bss and .uninit (cortex-m-rt).
    static mut __sheap: u8;
}

#[panic_handler]
fn panic(_: &core::panic::PanicInfo) -> ! {
    cortex_m::interrupt::disable();
    // SAFETY: the program is over; the loop's borrow of DMA is never used again.
    board::outputs_off(unsafe { &mut *core::ptr::addr_of_mut!(DMA) });
    // Not fed: the watchdog resets the chip.
    loop {
        cortex_m::asm::nop();
    }
}

/// Paints [__sheap, SP − 64) with PAINT, a word at a time (__sheap is
/// word-aligned: cortex-m-rt aligns the sections to 4).
fn paint_free_ram() {
    let start = core::ptr::addr_of_mut!(__sheap) as usize;
    let sp = cortex_m::register::msp::read() as usize;
    let word = u32::from_ne_bytes([PAINT; 4]);
    let mut a = start;
    while a + 4 <= sp.saturating_sub(64) {
        // SAFETY: free RAM between the statics and the live stack, aligned.
        unsafe { core::ptr::write_volatile(a as *mut u32, word) };
        a += 4;
    }
}

#[entry]
fn main() -> ! {
    paint_free_ram();
    let p = pac::Peripherals::take().unwrap();
    // The reset's cause (DOG: the watchdog), cleared for the next one.
    let by_watchdog = p.POWER.resetreas.read().dog().is_detected();
    p.POWER.resetreas.write(|w| {
        w.resetpin().detected().dog().detected().sreq().detected();
        w.lockup().detected().off().detected().lpcomp().detected();
        w.dif().detected().nfc().detected().vbus().detected()
    });
    let _clocks = Clocks::new(p.CLOCK).enable_ext_hfosc().start_lfclk();
    let mut watchdog = match Watchdog::try_new(p.WDT) {
        Ok(mut w) => {
            w.set_lfosc_ticks(WATCHDOG_TICKS);
            w.activate::<count::One>()
        }
        // Still running from before a soft reset: take it over.
        Err(wdt) => match Watchdog::try_recover::<count::One>(wdt) {
            Ok(parts) => parts,
            Err(_) => panic!(),
        },
    }
    .handles
    .0;

    let port0 = p0::Parts::new(p.P0);
    let port1 = p1::Parts::new(p.P1);
    let twim = Twim::new(
        p.TWIM0,
        twim::Pins {
            sda: port0.p0_31.into_floating_input().degrade(),
            scl: port0.p0_02.into_floating_input().degrade(),
        },
        twim::Frequency::K400,
    );
    let motor_dir = port0.p0_21.into_push_pull_output(Level::Low).degrade();
    let led = port0.p0_13.into_push_pull_output(Level::Low).degrade();
    let awake = port1.p1_08.into_push_pull_output(Level::Low).degrade();
    // The UART's pins: TX driven high (idle), RX an input.
    let _tx = port1.p1_03.into_push_pull_output(Level::High);
    let _rx = port1.p1_10.into_floating_input();
    // The encoder on QDEC (D2, D3), sampled every 128 µs.
    let qdec = Qdec::new(
        p.QDEC,
        qdec::Pins {
            a: port1.p1_11.into_pullup_input().degrade(),
            b: port1.p1_12.into_pullup_input().degrade(),
            led: None,
        },
        SamplePeriod::_128us,
    );
    // SAFETY: the only reference to DMA outside the panic handler.
    let dma = unsafe { &mut *core::ptr::addr_of_mut!(DMA) };
    let mut board = Nano33Ble::new(
        twim,
        qdec,
        p.PWM0,
        p.PWM1,
        p.UARTE0,
        p.TIMER0,
        p.TIMER1,
        ppi::Parts::new(p.PPI).ppi0,
        motor_dir,
        led,
        awake,
        dma,
    );
    let mut app = App::new(by_watchdog);
    run(&mut board, &mut app, &mut watchdog)
}

/// The loop; never returns.
#[inline(never)]
fn run(
    board: &mut Nano33Ble,
    app: &mut App,
    watchdog: &mut nrf52840_hal::wdt::WatchdogHandle<nrf52840_hal::wdt::handles::Hdl0>,
) -> ! {
    use spherebot_app::Board;
    let mut next = board.micros().wrapping_add(PERIOD_US);
    board.set_tick(next);
    loop {
        while !board.tick_passed() {
            app.poll(board);
            spherebot_idle();
        }
        board.awake(true);
        app.period(board);
        next = next.wrapping_add(PERIOD_US);
        board.set_tick(next);
        // An overrun when the next period's tick has already passed.
        let now = board.micros();
        let overran = (now.wrapping_sub(next) as i32) >= 0;
        if overran {
            next = now.wrapping_add(1000);
            board.set_tick(next);
        }
        app.end_period(board, overran);
        watchdog.pet();
        board.awake(false);
    }
}
