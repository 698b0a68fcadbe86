//! The TWI (I²C) master at 400 kHz, polled, with every wait bounded so that
//! a dead bus is an error, never a hang.

use avr_device::atmega328p::TWI;

/// Why a transfer failed.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum TwiError {
    /// A status other than the expected one (NACK, arbitration lost, bus error): TWSR's status.
    Status(u8),
    /// TWINT did not rise within the bound.
    Timeout,
}

/// What a TWCR command does besides clearing TWINT.
#[derive(Clone, Copy)]
enum Next {
    /// A (repeated) START condition (TWSTA).
    Start,
    /// Receive a byte and ACK it (TWEA).
    Ack,
    /// Send TWDR, or receive a byte and NACK it.
    Byte,
}

// Status codes (datasheet tables 21-3, 21-4).
const START: u8 = 0x08;
const REPEATED_START: u8 = 0x10;
const SLA_W_ACK: u8 = 0x18;
const DATA_W_ACK: u8 = 0x28;
const SLA_R_ACK: u8 = 0x40;
const DATA_R_ACK: u8 = 0x50;
const DATA_R_NACK: u8 = 0x58;

/// Polls of TWINT before giving up: one byte at 400 kHz is ~360 cycles,
/// a poll ~8, so 1 000 polls is over 20 byte times.
const POLLS: u16 = 1_000;

/// SCL = 16 MHz / (16 + 2·TWBR·1) = 400 kHz.
pub fn init(twi: &TWI) {
    twi.twsr().write(|w| w.twps().prescaler_1());
    twi.twbr().write(|w| w.set(12));
    twi.twcr().write(|w| w.twen().set_bit());
}

fn command(twi: &TWI, next: Next, expect: u8) -> Result<(), TwiError> {
    twi.twcr().write(|w| {
        w.twint().set_bit().twen().set_bit();
        match next {
            Next::Start => w.twsta().set_bit(),
            Next::Ack => w.twea().set_bit(),
            Next::Byte => w,
        }
    });
    let mut polls = POLLS;
    while twi.twcr().read().twint().bit_is_clear() {
        polls -= 1;
        if polls == 0 {
            return Err(TwiError::Timeout);
        }
    }
    // TWS is bits 7..3: the status codes as the datasheet lists them.
    let status = twi.twsr().read().tws().bits() << 3;
    if status == expect {
        Ok(())
    } else {
        Err(TwiError::Status(status))
    }
}

fn send(twi: &TWI, byte: u8, expect: u8) -> Result<(), TwiError> {
    twi.twdr().write(|w| w.set(byte));
    command(twi, Next::Byte, expect)
}

fn stop(twi: &TWI) {
    twi.twcr()
        .write(|w| w.twint().set_bit().twen().set_bit().twsto().set_bit());
}

/// Writes `value` to register `reg` of device `addr`.
pub fn write_register(twi: &TWI, addr: u8, reg: u8, value: u8) -> Result<(), TwiError> {
    let r = (|| {
        command(twi, Next::Start, START)?;
        send(twi, addr << 1, SLA_W_ACK)?;
        send(twi, reg, DATA_W_ACK)?;
        send(twi, value, DATA_W_ACK)
    })();
    stop(twi);
    r
}

/// Reads `out.len()` registers of device `addr` from `reg` on (repeated start).
pub fn read_registers(twi: &TWI, addr: u8, reg: u8, out: &mut [u8]) -> Result<(), TwiError> {
    let r = (|| {
        command(twi, Next::Start, START)?;
        send(twi, addr << 1, SLA_W_ACK)?;
        send(twi, reg, DATA_W_ACK)?;
        command(twi, Next::Start, REPEATED_START)?;
        send(twi, (addr << 1) | 1, SLA_R_ACK)?;
        let last = out.len().saturating_sub(1);
        for (i, b) in out.iter_mut().enumerate() {
            if i < last {
                command(twi, Next::Ack, DATA_R_ACK)?;
            } else {
                command(twi, Next::Byte, DATA_R_NACK)?;
            }
            *b = twi.twdr().read().bits();
        }
        Ok(())
    })();
    stop(twi);
    r
}
