//! Everything the robot sends the PC, for a decoder that hears it all.

use crate::boot::{Boot, KIND_BOOT};
use crate::calibration::{Calibration, KIND_CALIBRATION};
use crate::frame::{FrameError, Message, MAX_PAYLOAD};
use crate::telemetry::{Telemetry, KIND_TELEMETRY, TELEMETRY_FRAME};

/// The longest frame the robot sends (a telemetry frame), bytes.
pub const UPLINK_FRAME_MAX: usize = TELEMETRY_FRAME;

/// One frame from the robot.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Uplink {
    /// A control period's report.
    Telemetry(Telemetry),
    /// What the image is (after a reset, then once a second).
    Boot(Boot),
    /// What the calibration measured (once, when it completes).
    Calibration(Calibration),
}

impl Message for Uplink {
    fn write_payload(&self, out: &mut [u8; MAX_PAYLOAD]) -> (u8, usize) {
        match self {
            Uplink::Telemetry(t) => t.write_payload(out),
            Uplink::Boot(b) => b.write_payload(out),
            Uplink::Calibration(c) => c.write_payload(out),
        }
    }

    fn read_payload(kind: u8, payload: &[u8]) -> Result<Self, FrameError> {
        match kind {
            KIND_TELEMETRY => Telemetry::read_payload(kind, payload).map(Uplink::Telemetry),
            KIND_BOOT => Boot::read_payload(kind, payload).map(Uplink::Boot),
            KIND_CALIBRATION => Calibration::read_payload(kind, payload).map(Uplink::Calibration),
            _ => Err(FrameError::UnknownKind(kind)),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::boot::BOOT_FRAME;
    use crate::Decoder;

    /// A telemetry frame and a boot frame back to back, as the firmware
    /// writes them in one period, come out in order.
    #[test]
    fn hears_both_kinds_in_one_stream() {
        let t = Telemetry {
            period: 7,
            ..Telemetry::default()
        };
        let b = Boot {
            period: 7,
            ..Boot::default()
        };
        let mut bytes = [0u8; UPLINK_FRAME_MAX + BOOT_FRAME];
        let n = t.encode(&mut bytes).unwrap();
        let m = b.encode(&mut bytes[n..]).unwrap();
        let mut d = Decoder::<Uplink, UPLINK_FRAME_MAX>::new();
        let mut got = [None; 3];
        let mut k = 0;
        for &byte in &bytes[..n + m] {
            d.push(byte);
            while let Some(u) = d.next_message() {
                got[k] = Some(u);
                k += 1;
            }
        }
        assert_eq!(
            got,
            [Some(Uplink::Telemetry(t)), Some(Uplink::Boot(b)), None]
        );
        assert_eq!(d.stats().malformed, 0);
    }
}
