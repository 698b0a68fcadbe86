//! The boot frame, robot → PC: what the image is, sent after every reset
//! and once a second after that, beside the period's telemetry.
//!
//! It carries the fields of the identity line that an image keeps in flash
//! (the ELF symbol `SPHEREBOT_IDENTITY`, docs/FIRMWARE.md), so a PC tool
//! that never saw the ELF knows what it talks to, and [`Boot`]'s
//! [`Display`](core::fmt::Display) writes that very line:
//!
//! ```
//! use spherebot_link::boot::{Boot, BoardId, ControllerId, PresetId, feature};
//! let boot = Boot {
//!     board: BoardId::Nano33Ble,
//!     controller: ControllerId::Uesmc,
//!     preset: PresetId::Robust,
//!     features: feature::UESMC | feature::ESTIMATION,
//!     ..Boot::default()
//! };
//! assert_eq!(
//!     format!("{boot}"),
//!     "spherebot-firmware board=nano33ble controller=uesmc preset=robust period_ms=10 features=uesmc,estimation"
//! );
//! assert!(boot.compatible().is_ok());
//! ```
//!
//! Payload (12 bytes): link version u8, board u8, controller u8, preset u8,
//! period ms u8, feature bits u16, reset cause u8, the period the frame was
//! sent in u32. Frame: 18 bytes, so that it fits beside a telemetry frame
//! in one 10 ms period at 115 200 baud (87 + 18 = 105 of the 115 bytes).

use crate::board::PERIOD_MS;
use crate::frame::{fixed_payload, FrameError, Message, Writer, FRAME_OVERHEAD, MAX_PAYLOAD};

/// Kind byte of a [`Boot`] frame.
pub const KIND_BOOT: u8 = 0x82;
/// Payload bytes of a [`Boot`] frame.
pub const BOOT_PAYLOAD: usize = 12;
/// Bytes of a whole [`Boot`] frame.
pub const BOOT_FRAME: usize = BOOT_PAYLOAD + FRAME_OVERHEAD;

/// The version of the frames this crate reads and writes: a PC tool talks
/// only to an image of the same version. Raised whenever a frame's layout
/// or a kind's meaning changes.
pub const LINK_VERSION: u8 = 1;

/// Control periods between two boot frames after the first (1 s at 100 Hz).
pub const BOOT_EVERY_PERIODS: u32 = 100;

/// Defines a `#[repr(u8)]` code with its wire value and its name in the
/// identity line.
macro_rules! code {
    ($(#[$doc:meta])* $name:ident { $($(#[$vdoc:meta])* $variant:ident = $value:literal, $text:literal;)+ }) => {
        $(#[$doc])*
        #[derive(Clone, Copy, Debug, PartialEq, Eq)]
        #[repr(u8)]
        pub enum $name {
            $($(#[$vdoc])* $variant = $value,)+
        }

        impl $name {
            /// Its name in the identity line.
            pub const fn name(self) -> &'static str {
                match self {
                    $($name::$variant => $text,)+
                }
            }

            fn from_u8(v: u8) -> Option<Self> {
                match v {
                    $($value => Some($name::$variant),)+
                    _ => None,
                }
            }
        }
    };
}

code! {
    /// The board an image is built for (its name in
    /// `embedded/target/firmware-<board>.elf`).
    BoardId {
        /// Arduino Nano 33 BLE (nRF52840): the default image.
        Nano33Ble = 1, "nano33ble";
        /// Arduino Nano (ATmega328P): the paper's board.
        Nano = 2, "nano";
    }
}

code! {
    /// The controller an image runs, as a scenario's `[controller] kind`.
    ControllerId {
        /// UESMC, the paper's controller.
        Uesmc = 1, "uesmc";
        /// NNSMC, the paper's baseline.
        Nnsmc = 2, "nnsmc";
        /// PID.
        Pid = 3, "pid";
        /// LQI.
        Lqi = 4, "lqi";
    }
}

code! {
    /// The gain preset an image runs, as a scenario's `[controller] gains`.
    PresetId {
        /// The gains printed in the paper.
        Paper = 1, "paper";
        /// The paper's gains with the errata's corrections.
        Corrected = 2, "corrected";
        /// spherebot's robust preset.
        Robust = 3, "robust";
    }
}

/// The feature bits of [`Boot::features`]: an image's cargo features.
pub mod feature {
    /// UESMC is linked.
    pub const UESMC: u16 = 1 << 0;
    /// NNSMC is linked.
    pub const NNSMC: u16 = 1 << 1;
    /// PID is linked.
    pub const PID: u16 = 1 << 2;
    /// The on-board state estimate from the IMU and encoder.
    pub const ESTIMATION: u16 = 1 << 3;
    /// The start-up sequence (calibrate, close the loop, ramp the setpoints).
    pub const STARTUP: u16 = 1 << 4;
    /// The controller computes from the state predicted over its delay.
    pub const DELAY_COMPENSATION: u16 = 1 << 5;
    /// A test image that hangs on purpose (the watchdog's test).
    pub const TEST_HANG: u16 = 1 << 6;
    /// A test image with stand-in sensors and actuators.
    pub const TEST_STAND_IN: u16 = 1 << 7;

    /// Every bit with its name, in the order the identity line lists them.
    pub const NAMES: [(u16, &str); 8] = [
        (UESMC, "uesmc"),
        (NNSMC, "nnsmc"),
        (PID, "pid"),
        (ESTIMATION, "estimation"),
        (STARTUP, "startup"),
        (DELAY_COMPENSATION, "delay-compensation"),
        (TEST_HANG, "test-hang"),
        (TEST_STAND_IN, "test-stand-in"),
    ];
}

/// Why the last reset happened.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
#[repr(u8)]
pub enum ResetCause {
    /// Power-on, the reset pin or a flash.
    #[default]
    PowerOn = 0,
    /// The watchdog: the previous run hung.
    Watchdog = 1,
}

impl ResetCause {
    /// Its name: `power-on` or `watchdog`.
    pub const fn name(self) -> &'static str {
        match self {
            ResetCause::PowerOn => "power-on",
            ResetCause::Watchdog => "watchdog",
        }
    }
}

/// What an image is.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Boot {
    /// The version of the frames the image speaks ([`LINK_VERSION`] when
    /// it was built with this crate).
    pub link_version: u8,
    /// The board it is built for.
    pub board: BoardId,
    /// The controller it runs.
    pub controller: ControllerId,
    /// Its gains.
    pub preset: PresetId,
    /// Its control period, ms.
    pub period_ms: u8,
    /// Its [`feature`] bits.
    pub features: u16,
    /// Why it last reset.
    pub reset: ResetCause,
    /// The control period this frame was sent in (0 right after a reset).
    pub period: u32,
}

impl Default for Boot {
    /// The default image: the Nano 33 BLE's, UESMC with the robust preset
    /// at this crate's period and version, no features.
    fn default() -> Self {
        Boot {
            link_version: LINK_VERSION,
            board: BoardId::Nano33Ble,
            controller: ControllerId::Uesmc,
            preset: PresetId::Robust,
            period_ms: PERIOD_MS as u8,
            features: 0,
            reset: ResetCause::PowerOn,
            period: 0,
        }
    }
}

/// Why a PC tool of this crate cannot talk to an image.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Incompatible {
    /// The image speaks another version of the frames.
    LinkVersion {
        /// The image's.
        image: u8,
    },
    /// The image's control period is not the one the PC side's timing
    /// (heartbeats, timeouts, the recording's clock) assumes.
    Period {
        /// The image's, ms.
        image: u8,
    },
}

impl core::fmt::Display for Incompatible {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match *self {
            Incompatible::LinkVersion { image } => write!(
                f,
                "the robot's image speaks link version {image}, this tool version {LINK_VERSION}: flash an image built from the same spherebot"
            ),
            Incompatible::Period { image } => write!(
                f,
                "the robot's image runs at a {image} ms period, this tool expects {PERIOD_MS} ms: flash an image built from the same spherebot"
            ),
        }
    }
}

impl Boot {
    /// Whether a PC tool built with this crate can talk to the image.
    pub fn compatible(&self) -> Result<(), Incompatible> {
        if self.link_version != LINK_VERSION {
            return Err(Incompatible::LinkVersion {
                image: self.link_version,
            });
        }
        if u16::from(self.period_ms) != PERIOD_MS {
            return Err(Incompatible::Period {
                image: self.period_ms,
            });
        }
        Ok(())
    }

    /// The names of the feature bits set, in the identity line's order
    /// (bits without a name are left out).
    pub fn feature_names(&self) -> impl Iterator<Item = &'static str> {
        let bits = self.features;
        feature::NAMES
            .iter()
            .filter(move |(bit, _)| bits & bit != 0)
            .map(|(_, name)| *name)
    }
}

impl core::fmt::Display for Boot {
    /// The identity line an image keeps in flash.
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        write!(
            f,
            "spherebot-firmware board={} controller={} preset={} period_ms={} features=",
            self.board.name(),
            self.controller.name(),
            self.preset.name(),
            self.period_ms
        )?;
        for (i, name) in self.feature_names().enumerate() {
            if i > 0 {
                f.write_str(",")?;
            }
            f.write_str(name)?;
        }
        Ok(())
    }
}

impl Message for Boot {
    fn write_payload(&self, out: &mut [u8; MAX_PAYLOAD]) -> (u8, usize) {
        let mut w = Writer::new(out);
        w.u8(self.link_version);
        w.u8(self.board as u8);
        w.u8(self.controller as u8);
        w.u8(self.preset as u8);
        w.u8(self.period_ms);
        w.u16(self.features);
        w.u8(self.reset as u8);
        w.u32(self.period);
        debug_assert_eq!(w.len, BOOT_PAYLOAD);
        (KIND_BOOT, w.len)
    }

    fn read_payload(kind: u8, payload: &[u8]) -> Result<Self, FrameError> {
        let bad = FrameError::BadField { kind };
        let mut r = fixed_payload(kind, KIND_BOOT, payload, BOOT_PAYLOAD)?;
        let link_version = r.u8();
        let board = BoardId::from_u8(r.u8()).ok_or(bad)?;
        let controller = ControllerId::from_u8(r.u8()).ok_or(bad)?;
        let preset = PresetId::from_u8(r.u8()).ok_or(bad)?;
        let period_ms = r.u8();
        let features = r.u16();
        let reset = match r.u8() {
            0 => ResetCause::PowerOn,
            1 => ResetCause::Watchdog,
            _ => return Err(bad),
        };
        let period = r.u32();
        Ok(Boot {
            link_version,
            board,
            controller,
            preset,
            period_ms,
            features,
            reset,
            period,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::telemetry::TELEMETRY_FRAME;
    use crate::Decoder;

    #[test]
    fn fits_beside_a_telemetry_frame_in_one_period() {
        // 10 bits a byte on the wire (8N1).
        let bytes_per_period =
            crate::board::BAUD as usize / 10 * usize::from(PERIOD_MS as u8) / 1000;
        assert!(TELEMETRY_FRAME + BOOT_FRAME <= bytes_per_period);
    }

    #[test]
    fn round_trips_through_the_decoder() {
        let boot = Boot {
            board: BoardId::Nano,
            controller: ControllerId::Pid,
            preset: PresetId::Corrected,
            features: feature::PID | feature::TEST_HANG,
            reset: ResetCause::Watchdog,
            period: 0xDEAD_BEEF,
            ..Boot::default()
        };
        let mut buf = [0u8; BOOT_FRAME];
        assert_eq!(boot.encode(&mut buf), Ok(BOOT_FRAME));
        let mut d = Decoder::<Boot, BOOT_FRAME>::new();
        let mut got = None;
        for &b in &buf {
            d.push(b);
            if let Some(m) = d.next_message() {
                got = Some(m);
            }
        }
        assert_eq!(got, Some(boot));
    }

    #[test]
    fn unknown_codes_are_refused() {
        let mut buf = [0u8; MAX_PAYLOAD];
        let (_, n) = Boot::default().write_payload(&mut buf);
        for at in [1, 2, 3, 7] {
            let mut p = buf;
            p[at] = 0xEE;
            assert_eq!(
                Boot::read_payload(KIND_BOOT, &p[..n]),
                Err(FrameError::BadField { kind: KIND_BOOT }),
                "byte {at}"
            );
        }
        assert!(matches!(
            Boot::read_payload(KIND_BOOT, &buf[..n - 1]),
            Err(FrameError::BadLength { .. })
        ));
    }

    #[test]
    fn another_version_or_period_is_incompatible() {
        let v = Boot {
            link_version: LINK_VERSION + 1,
            ..Boot::default()
        };
        assert_eq!(
            v.compatible(),
            Err(Incompatible::LinkVersion {
                image: LINK_VERSION + 1
            })
        );
        let p = Boot {
            period_ms: 20,
            ..Boot::default()
        };
        assert_eq!(p.compatible(), Err(Incompatible::Period { image: 20 }));
    }
}
