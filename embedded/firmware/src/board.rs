//! The Nano's (ATmega328P) layer under spherebot-app: its TWI, encoder
//! interrupts, Timer1 servo PWM, Timer2 motor PWM, interrupt-driven UART
//! rings, the 1 kHz tick and the run LED as the application's
//! [`Board`](spherebot_app::Board).

use crate::{motor, run_led, servo, tick, twi, usart};
use avr_device::atmega328p::Peripherals;
use spherebot_app::{Board, BusError};

/// The board over the chip's peripherals.
pub struct Nano<'a> {
    dp: &'a Peripherals,
}

impl<'a> Nano<'a> {
    /// Over `dp`, initialised by `main`.
    pub fn new(dp: &'a Peripherals) -> Self {
        Self { dp }
    }
}

impl Board for Nano<'_> {
    const ID: spherebot_link::boot::BoardId = spherebot_link::boot::BoardId::Nano;
    /// The boot frame and the calibration report cost 1 710 B of flash
    /// here (67 120 B against 65 410 B), more than the 126 B this image
    /// (already twice the 328P's flash, docs/FIRMWARE.md) has left of the
    /// 64 KiB it is linked for; linked for more, its `.data` would be
    /// loaded from beyond what `lpm` reaches.
    const SENDS_REPORTS: bool = false;

    fn i2c_write(&mut self, address: u8, bytes: &[u8]) -> Result<(), BusError> {
        // The application writes one register at a time (the MPU6050's
        // configuration): [register, value].
        match *bytes {
            [reg, value] => {
                twi::write_register(&self.dp.TWI, address, reg, value).map_err(|_| BusError)
            }
            _ => Err(BusError),
        }
    }

    fn i2c_read(&mut self, address: u8, register: u8, buf: &mut [u8]) -> Result<(), BusError> {
        twi::read_registers(&self.dp.TWI, address, register, buf).map_err(|_| BusError)
    }

    fn encoder_count(&mut self) -> i32 {
        crate::encoder::count()
    }

    fn set_servo_half_us(&mut self, half_us: u16) {
        servo::set_half_us(&self.dp.TC1, half_us);
    }

    fn set_motor_duty(&mut self, duty: i16) {
        if duty == 0 {
            motor::off(&self.dp.TC2, &self.dp.PORTB);
        } else {
            motor::set_duty(&self.dp.TC2, &self.dp.PORTB, duty);
        }
    }

    fn read_byte(&mut self) -> Option<u8> {
        usart::read()
    }

    fn write(&mut self, bytes: &[u8]) -> bool {
        usart::write_all(&self.dp.USART0, bytes)
    }

    fn micros(&mut self) -> u32 {
        tick::micros(&self.dp.TC0)
    }

    fn run_led(&mut self, on: bool) {
        run_led(self.dp, on);
    }
}
