//! A bare Cortex-M4F image (thumbv7em-none-eabihf) that runs UESMC, NNSMC
//! and PID updates over the recorded measurements, to prove that the core
//! builds and links without std, alloc or a runtime crate, and to measure
//! its code size. It is linked, not flashed: `_start` is the entry, there
//! is no vector table or memory map.
#![no_std]
#![no_main]

use core::hint::black_box;
use core::panic::PanicInfo;
use spherebot_core::controller::{Controller, ControllerConfig, Measurement};
use spherebot_core::{GainSet, Nnsmc, ParamError, Pid, Preset};

include!("../../avr-bench/src/recorded.rs");

#[panic_handler]
fn panic(_: &PanicInfo) -> ! {
    loop {
        core::hint::spin_loop();
    }
}

fn measurement(s: &[f32; 11]) -> Measurement<f32> {
    Measurement {
        t: s[0],
        x: [s[1], s[2], s[3], s[4], s[5], s[6], s[7], s[8]],
        true_disturbance: [s[9], s[10]],
    }
}

/// Replays the recorded samples through one controller; the sum of the
/// torques is kept alive through `black_box`.
#[inline(never)]
fn replay<C: Controller<f32>>(build: fn(ControllerConfig<f32>) -> Result<C, ParamError>) -> f32 {
    let config = ControllerConfig::section4(GainSet::preset(Preset::Paper), RECORDED_PERIOD);
    let Ok(mut ctrl) = build(config) else {
        return f32::NAN;
    };
    let mut sum = 0.0;
    for s in black_box(&RECORDED) {
        let out = ctrl.update(&measurement(s));
        sum += out.torque[0] + out.torque[1];
    }
    sum
}

/// The entry point.
#[no_mangle]
pub extern "C" fn _start() -> ! {
    black_box(replay(spherebot_core::Uesmc::new));
    black_box(replay(Nnsmc::new));
    black_box(replay(Pid::new));
    loop {
        core::hint::spin_loop();
    }
}
