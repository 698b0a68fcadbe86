//! What an image is: one line of ASCII that a board keeps in flash under
//! the ELF symbol `SPHEREBOT_IDENTITY` (zero-padded to [`LEN`]), read by a
//! SITL to run the image as what it is (docs/FIRMWARE.md):
//!
//! ```text
//! spherebot-firmware board=nano33ble controller=uesmc preset=robust period_ms=10 features=uesmc,estimation,startup,delay-compensation
//! ```

use spherebot_link::board::PERIOD_MS;

/// The length of the identity, bytes (zero-padded).
pub const LEN: usize = 160;

/// `PERIOD_MS` in decimal (two digits: 10..99 ms).
const PERIOD: [u8; 2] = [b'0' + (PERIOD_MS / 10) as u8, b'0' + (PERIOD_MS % 10) as u8];

/// The parts concatenated, zero-padded.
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

/// The identity of an image for `board` (its name in
/// `embedded/target/firmware-<board>.elf`).
pub const fn line(board: &[u8]) -> [u8; LEN] {
    join(&[
        b"spherebot-firmware board=",
        board,
        b" controller=uesmc preset=robust period_ms=",
        &PERIOD,
        b" features=uesmc,estimation,startup,delay-compensation",
        if cfg!(feature = "test-hang") {
            b",test-hang"
        } else {
            b""
        },
    ])
}
