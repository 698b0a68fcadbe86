//! The test image's controller (feature `uesmc`, default; `pid` or
//! `nnsmc`), built from a configuration checked when the image is compiled:
//! the robot of section 4, the corrected gains (docs/REPRODUCTION.md), T =
//! the loop period. The image carries no validation code or messages.

use spherebot_core::controller::{ControllerConfig, ValidatedConfig};
use spherebot_core::{GainSet, RobotParams};

#[cfg(feature = "nnsmc")]
pub use spherebot_core::Nnsmc as Law;
#[cfg(all(feature = "pid", not(feature = "nnsmc")))]
pub use spherebot_core::Pid as Law;
#[cfg(not(any(feature = "pid", feature = "nnsmc")))]
pub use spherebot_core::Uesmc as Law;

/// The active controller type.
pub type Active = Law<f32>;

/// T, s: the loop's period.
pub const PERIOD: f32 = spherebot_link::board::PERIOD_MS as f32 / 1000.0;

/// The configuration the firmware runs; a bad value is a compile error.
pub const CONFIG: ValidatedConfig<f32> = match ValidatedConfig::<f32>::checked(ControllerConfig {
    params: RobotParams::<f32>::SECTION4,
    gains: GainSet::<f32>::CORRECTED,
    period: PERIOD,
    initial_estimate: [0.0; 2],
}) {
    Ok(c) => c,
    Err(_) => panic!("invalid controller configuration"),
};

/// [`CONFIG`] in flash: as a plain constant LLVM keeps it in RAM (.data,
/// 154 B) to copy it from; the controller holds its own copy anyway.
#[link_section = ".progmem.data"]
static CONFIG_IN_FLASH: ValidatedConfig<f32> = CONFIG;

/// The controller, fresh, built from [`CONFIG_IN_FLASH`] read with `lpm`.
#[inline(never)]
pub fn build() -> Active {
    let mut config = core::mem::MaybeUninit::<ValidatedConfig<f32>>::uninit();
    let to = config.as_mut_ptr() as *mut u8;
    let from = core::ptr::addr_of!(CONFIG_IN_FLASH) as u16;
    for i in 0..core::mem::size_of::<ValidatedConfig<f32>>() {
        let byte: u8;
        // SAFETY: `lpm` reads program memory at Z, here inside the static
        // (a flash address: the static is in .progmem.data); `to` has room
        // for every byte written.
        unsafe {
            core::arch::asm!("lpm {0}, Z", out(reg) byte, in("Z") from + i as u16,
                options(pure, readonly, nostack, preserves_flags));
            to.add(i).write(byte);
        }
    }
    // SAFETY: every byte of a valid `ValidatedConfig` (the static's, same type and target) was copied.
    Active::from_validated(unsafe { config.assume_init() })
}

/// Back to the initial state, in a frame of its own (reset rebuilds the
/// controller from its configuration, with temporaries of its size); the
/// position reference x5d starts again at the next measured x5.
#[inline(never)]
pub fn restart(ctrl: &mut Active) {
    use spherebot_core::controller::Controller;
    ctrl.reset();
}

/// The origin of the x5 measurement moved by `delta` rad
/// (`Guarded::shift_position_origin`), in a frame of its own.
#[inline(never)]
pub fn shift_origin(ctrl: &mut Active, delta: f32) {
    ctrl.shift_position_origin(delta);
}

/// Sets the gain at `index` of `GAIN_NAMES` to `value`
/// (`Guarded::set_gain`: checked, the state kept), in a frame of its own;
/// false when refused (no such gain, a bad value), the controller unchanged.
#[inline(never)]
pub fn set_gain(ctrl: &mut Active, index: u8, value: f32) -> bool {
    match spherebot_core::Gain::from_index(index) {
        Some(gain) => ctrl.set_gain(gain, value).is_ok(),
        None => false,
    }
}
