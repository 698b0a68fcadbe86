//! The image's loop: spherebot-app over [`board::Nano`] at 100 Hz from the
//! 1 kHz tick (the default feature `chain`).

use crate::{awake, board, tick, watchdog};
use avr_device::atmega328p::Peripherals;
use spherebot_link::board::PERIOD_MS;

/// What this image is (spherebot_app::identity), in flash only
/// (`.progmem.data`: no RAM).
#[used]
#[no_mangle]
#[link_section = ".progmem.data"]
pub static SPHEREBOT_IDENTITY: [u8; spherebot_app::identity::LEN] =
    spherebot_app::identity::line(<board::Nano as spherebot_app::Board>::ID);

/// Keeps the identity in the image (the linker drops what nothing uses).
#[inline(always)]
pub fn keep_identity() {
    core::hint::black_box(core::ptr::addr_of!(SPHEREBOT_IDENTITY));
}

/// Builds the application in the caller's frame and runs the loop.
#[inline(always)]
pub fn start(dp: &Peripherals, by_watchdog: bool) -> ! {
    let mut app = spherebot_app::App::new(by_watchdog);
    run(dp, &mut app)
}

/// The loop; never returns.
#[inline(never)]
fn run(dp: &Peripherals, app: &mut spherebot_app::App) -> ! {
    let mut board = board::Nano::new(dp);
    let mut next = tick::millis().wrapping_add(u32::from(PERIOD_MS));
    loop {
        tick::sleep_until(next, || app.poll(&mut board));
        awake(dp, true);
        app.period(&mut board);
        // An overrun when the next period's tick has already passed.
        next = next.wrapping_add(u32::from(PERIOD_MS));
        let now = tick::millis();
        let overran = (now.wrapping_sub(next) as i32) >= 0;
        if overran {
            next = now.wrapping_add(1);
        }
        app.end_period(&mut board, overran);
        watchdog::feed();
        awake(dp, false);
    }
}
