//! The frame around every message: sync bytes, kind, length, payload, CRC-16.

use crc::{Crc, NoTable, CRC_16_IBM_3740};

/// The two bytes that open every frame.
pub const SYNC: [u8; 2] = [0xA5, 0x5A];
/// The longest payload any frame may carry, bytes.
pub const MAX_PAYLOAD: usize = 96;
/// Bytes of a frame around its payload: sync (2), kind, length, CRC (2).
pub const FRAME_OVERHEAD: usize = 6;

/// CRC-16/IBM-3740 (poly 0x1021, init 0xFFFF, no reflection; check value
/// 0x29B1), computed bit by bit: a 512-byte table would sit in the AVR's RAM.
const CRC16: Crc<u16, NoTable> = Crc::<u16, NoTable>::new(&CRC_16_IBM_3740);

/// The CRC of a frame's `kind`, `len` and payload.
pub fn checksum(kind: u8, payload: &[u8]) -> u16 {
    let mut d = CRC16.digest();
    d.update(&[kind, payload.len() as u8]);
    d.update(payload);
    d.finalize()
}

/// Why a frame could not be written.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum EncodeError {
    /// The output buffer holds fewer bytes than the frame needs.
    BufferTooSmall {
        /// Bytes the frame needs.
        needed: usize,
    },
}

/// Why a frame with a good checksum is not a message of the expected type.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum FrameError {
    /// The kind byte names no message of this direction.
    UnknownKind(u8),
    /// The payload length does not match the kind.
    BadLength {
        /// The frame's kind byte.
        kind: u8,
        /// Its payload length.
        len: usize,
    },
    /// A field holds a value outside its range (e.g. a mode byte).
    BadField {
        /// The frame's kind byte.
        kind: u8,
    },
}

impl core::fmt::Display for FrameError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match *self {
            FrameError::UnknownKind(k) => write!(f, "unknown frame kind 0x{k:02X}"),
            FrameError::BadLength { kind, len } => {
                write!(f, "frame kind 0x{kind:02X}: wrong payload length {len}")
            }
            FrameError::BadField { kind } => {
                write!(f, "frame kind 0x{kind:02X}: field out of range")
            }
        }
    }
}

impl core::fmt::Display for EncodeError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match *self {
            EncodeError::BufferTooSmall { needed } => {
                write!(f, "output buffer too small: the frame needs {needed} bytes")
            }
        }
    }
}

/// A message that travels in one frame.
pub trait Message: Sized {
    /// Writes the payload into `out` (at least [`MAX_PAYLOAD`] bytes) and
    /// returns its kind byte and length.
    fn write_payload(&self, out: &mut [u8; MAX_PAYLOAD]) -> (u8, usize);
    /// Reads a message from a frame's kind and payload.
    fn read_payload(kind: u8, payload: &[u8]) -> Result<Self, FrameError>;

    /// Writes the whole frame into `out`, returning its length.
    fn encode(&self, out: &mut [u8]) -> Result<usize, EncodeError> {
        let mut payload = [0u8; MAX_PAYLOAD];
        let (kind, len) = self.write_payload(&mut payload);
        let needed = len + FRAME_OVERHEAD;
        let Some(out) = out.get_mut(..needed) else {
            return Err(EncodeError::BufferTooSmall { needed });
        };
        out[..2].copy_from_slice(&SYNC);
        out[2] = kind;
        out[3] = len as u8;
        out[4..4 + len].copy_from_slice(&payload[..len]);
        let crc = checksum(kind, &payload[..len]);
        out[4 + len..].copy_from_slice(&crc.to_le_bytes());
        Ok(needed)
    }
}

/// Little-endian field writer over a payload buffer.
pub(crate) struct Writer<'a> {
    buf: &'a mut [u8; MAX_PAYLOAD],
    pub(crate) len: usize,
}

impl<'a> Writer<'a> {
    pub(crate) fn new(buf: &'a mut [u8; MAX_PAYLOAD]) -> Self {
        Self { buf, len: 0 }
    }
    pub(crate) fn bytes(&mut self, b: &[u8]) {
        self.buf[self.len..self.len + b.len()].copy_from_slice(b);
        self.len += b.len();
    }
    pub(crate) fn u8(&mut self, v: u8) {
        self.bytes(&[v]);
    }
    pub(crate) fn u16(&mut self, v: u16) {
        self.bytes(&v.to_le_bytes());
    }
    pub(crate) fn i16(&mut self, v: i16) {
        self.bytes(&v.to_le_bytes());
    }
    pub(crate) fn u32(&mut self, v: u32) {
        self.bytes(&v.to_le_bytes());
    }
    pub(crate) fn f32(&mut self, v: f32) {
        self.bytes(&v.to_le_bytes());
    }
}

/// A reader over `payload` if the frame is of kind `want` with `len`
/// bytes: a message of one kind and a fixed length.
pub(crate) fn fixed_payload(
    kind: u8,
    want: u8,
    payload: &[u8],
    len: usize,
) -> Result<Reader<'_>, FrameError> {
    if kind != want {
        return Err(FrameError::UnknownKind(kind));
    }
    if payload.len() != len {
        return Err(FrameError::BadLength {
            kind,
            len: payload.len(),
        });
    }
    Ok(Reader::new(payload))
}

/// Little-endian field reader over a payload whose length was checked.
pub(crate) struct Reader<'a> {
    buf: &'a [u8],
    at: usize,
}

impl<'a> Reader<'a> {
    pub(crate) fn new(buf: &'a [u8]) -> Self {
        Self { buf, at: 0 }
    }
    fn take<const N: usize>(&mut self) -> [u8; N] {
        let mut b = [0u8; N];
        b.copy_from_slice(&self.buf[self.at..self.at + N]);
        self.at += N;
        b
    }
    pub(crate) fn u8(&mut self) -> u8 {
        self.take::<1>()[0]
    }
    pub(crate) fn u16(&mut self) -> u16 {
        u16::from_le_bytes(self.take())
    }
    pub(crate) fn i16(&mut self) -> i16 {
        i16::from_le_bytes(self.take())
    }
    pub(crate) fn u32(&mut self) -> u32 {
        u32::from_le_bytes(self.take())
    }
    pub(crate) fn f32(&mut self) -> f32 {
        f32::from_le_bytes(self.take())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The catalogue's check value of CRC-16/IBM-3740 over "123456789".
    #[test]
    fn crc_is_ibm_3740() {
        assert_eq!(CRC16.checksum(b"123456789"), 0x29B1);
    }
}
