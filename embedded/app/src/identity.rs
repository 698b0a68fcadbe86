//! What an image is, said twice from one definition: one line of ASCII
//! that a board keeps in flash under the ELF symbol `SPHEREBOT_IDENTITY`
//! (zero-padded to [`LEN`]), read by a SITL to run the image as what it is,
//! and the boot frame (`spherebot_link::boot`) the image sends after a
//! reset and once a second, which a PC tool reads (docs/FIRMWARE.md):
//!
//! ```text
//! spherebot-firmware board=nano33ble controller=uesmc preset=robust period_ms=10 features=uesmc,estimation,startup,delay-compensation
//! ```

use spherebot_link::board::PERIOD_MS;
use spherebot_link::boot::{feature, BoardId, ControllerId, PresetId, ResetCause, LINK_VERSION};
use spherebot_link::Boot;

/// The length of the identity, bytes (zero-padded).
pub const LEN: usize = 160;

/// The controller this crate runs.
pub const CONTROLLER: ControllerId = ControllerId::Uesmc;
/// Its gains.
pub const PRESET: PresetId = PresetId::Robust;

/// This build's feature bits.
pub const FEATURES: u16 = feature::UESMC
    | feature::ESTIMATION
    | feature::STARTUP
    | feature::DELAY_COMPENSATION
    | if cfg!(feature = "test-hang") {
        feature::TEST_HANG
    } else {
        0
    };

/// The boot frame of this build on `board`, sent in control period
/// `period` after a reset of cause `reset`.
pub const fn boot(board: BoardId, reset: ResetCause, period: u32) -> Boot {
    Boot {
        link_version: LINK_VERSION,
        board,
        controller: CONTROLLER,
        preset: PRESET,
        period_ms: PERIOD_MS as u8,
        features: FEATURES,
        reset,
        period,
    }
}

/// Appends `text` to `out` at `k`; the new end.
const fn put(mut out: [u8; LEN], mut k: usize, text: &[u8]) -> ([u8; LEN], usize) {
    let mut j = 0;
    while j < text.len() {
        out[k] = text[j];
        k += 1;
        j += 1;
    }
    (out, k)
}

/// The identity line of this build on `board` (the boot frame's
/// `Display`, checked by this crate's tests).
pub const fn line(board: BoardId) -> [u8; LEN] {
    let period = [b'0' + (PERIOD_MS / 10) as u8, b'0' + (PERIOD_MS % 10) as u8];
    let out = [0u8; LEN];
    let (out, k) = put(out, 0, b"spherebot-firmware board=");
    let (out, k) = put(out, k, board.name().as_bytes());
    let (out, k) = put(out, k, b" controller=");
    let (out, k) = put(out, k, CONTROLLER.name().as_bytes());
    let (out, k) = put(out, k, b" preset=");
    let (out, k) = put(out, k, PRESET.name().as_bytes());
    let (out, k) = put(out, k, b" period_ms=");
    let (out, k) = put(out, k, &period);
    let (mut out, mut k) = put(out, k, b" features=");
    let mut i = 0;
    let mut first = true;
    while i < feature::NAMES.len() {
        let (bit, name) = feature::NAMES[i];
        if FEATURES & bit != 0 {
            if !first {
                (out, k) = put(out, k, b",");
            }
            (out, k) = put(out, k, name.as_bytes());
            first = false;
        }
        i += 1;
    }
    out
}
