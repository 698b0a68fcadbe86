//! # spherebot-link
//!
//! The serial link between a spherebot robot's firmware and a PC: commands
//! (PC → robot) and, robot → PC, telemetry, the boot frame (what the
//! image is: [`boot`]) and the calibration report ([`calibration`]), each a frame
//!
//! ```text
//! 0xA5 0x5A | kind u8 | len u8 | payload (len bytes) | CRC-16 (LE)
//! ```
//!
//! with the CRC-16/IBM-3740 ("CCITT-FALSE") of `kind`, `len` and the payload,
//! every number little-endian (docs/FIRMWARE.md has the byte layout). The
//! firmware and the PC tools both use this crate, so the format has one
//! definition. `no_std`, no allocation; the [`Decoder`] finds frames in a
//! byte stream and resynchronises after garbage or a corrupted frame.
//!
//! ```
//! use spherebot_link::{Command, Decoder, Message, Setpoint, COMMAND_FRAME_MAX};
//!
//! let mut bytes = [0u8; COMMAND_FRAME_MAX];
//! let cmd = Command::Setpoint(Setpoint { velocity: 0.5, lean: 0.0 });
//! let n = cmd.encode(&mut bytes).unwrap();
//!
//! let mut decoder = Decoder::<Command, COMMAND_FRAME_MAX>::new();
//! let mut got = None;
//! for &b in [0x00, 0xA5, 0x13].iter().chain(&bytes[..n]) {
//!     decoder.push(b);
//!     while let Some(m) = decoder.next_message() {
//!         got = Some(m);
//!     }
//! }
//! assert_eq!(got, Some(cmd));
//! ```
#![no_std]
#![deny(missing_docs)]

pub mod board;
pub mod boot;
pub mod calibration;
pub mod command;
pub mod decoder;
pub mod frame;
pub mod health;
pub mod session;
pub mod telemetry;
pub mod uplink;

pub use boot::{Boot, Incompatible, BOOT_FRAME, LINK_VERSION};
pub use calibration::{Calibration, CALIBRATION_FRAME};
pub use command::{
    setpoint_in_range, Command, BRINGUP_DUTY_MAX, COMMAND_FRAME_MAX, JOG_HALF_US,
    MAX_SETPOINT_LEAN, MAX_SETPOINT_VELOCITY,
};
pub use decoder::{Decoder, DecoderStats};
pub use frame::{EncodeError, FrameError, Message, FRAME_OVERHEAD, MAX_PAYLOAD, SYNC};
pub use health::{fault_names, LinkHealth};
pub use session::{Poll, Session};
pub use spherebot_core::controller::Setpoint;
pub use telemetry::{faults, Mode, Telemetry, TELEMETRY_FRAME, TELEMETRY_PAYLOAD};
pub use uplink::{Uplink, UPLINK_FRAME_MAX};
