//! What this image is, in flash under the ELF symbol `SPHEREBOT_IDENTITY`:
//! one line of ASCII, zero-padded, that the SITL reads from the ELF to run
//! the image as what it is (docs/FIRMWARE.md):
//!
//! ```text
//! spherebot-firmware board=nano controller=uesmc preset=corrected period_ms=10 features=uesmc,estimation
//! ```
//!
//! `board` is the image's name in `embedded/target/firmware-<board>.elf`,
//! `controller` the scenario's `[controller] kind` name, `preset` its
//! `gains`, `period_ms` the loop's period, `features` the image's cargo
//! features.

use spherebot_link::board::PERIOD_MS;

/// The controller's name in a scenario.
const CONTROLLER: &str = if cfg!(feature = "nnsmc") {
    "nnsmc"
} else if cfg!(feature = "pid") {
    "pid"
} else {
    "uesmc"
};
/// The feature list beyond the controller's: `estimation` for the chain
/// (spherebot-core's estimator and inverses), `test-stand-in` for the
/// test image's stand-ins.
const ESTIMATION: &str = if cfg!(feature = "test-stand-in") {
    ",test-stand-in"
} else {
    ",estimation"
};
const TEST_HANG: &str = if cfg!(feature = "test-hang") {
    ",test-hang"
} else {
    ""
};

/// The length of the identity, bytes (zero-padded).
const LEN: usize = 160;

/// `PERIOD_MS` in decimal (two digits: 10..99 ms).
const PERIOD: [u8; 2] = [b'0' + (PERIOD_MS / 10) as u8, b'0' + (PERIOD_MS % 10) as u8];

/// The parts of the identity, concatenated at compile time.
const fn join(parts: &[&[u8]]) -> [u8; LEN] {
    let mut out = [0u8; LEN];
    let (mut k, mut i) = (0, 0);
    while i < parts.len() {
        let mut j = 0;
        while j < parts[i].len() {
            out[k] = parts[i][j];
            k += 1;
            j += 1;
        }
        i += 1;
    }
    out
}

/// The identity line, in flash only (`.progmem.data`: no RAM).
#[used]
#[no_mangle]
#[link_section = ".progmem.data"]
pub static SPHEREBOT_IDENTITY: [u8; LEN] = join(&[
    b"spherebot-firmware board=nano controller=",
    CONTROLLER.as_bytes(),
    b" preset=corrected period_ms=",
    &PERIOD,
    b" features=",
    CONTROLLER.as_bytes(),
    ESTIMATION.as_bytes(),
    TEST_HANG.as_bytes(),
]);

/// Keeps the identity in the image (the linker drops what nothing uses).
#[inline(always)]
pub fn keep() {
    core::hint::black_box(core::ptr::addr_of!(SPHEREBOT_IDENTITY));
}
