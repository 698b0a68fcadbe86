//! What the application needs of a board: the bus to the MPU6050, the
//! encoder count, the servo pulse and the motor bridge, the serial link's
//! bytes, a microsecond clock and the run LED. Each board (the Nano 33
//! BLE's nRF52840, a host fake in the tests) implements it as a thin layer
//! over its peripherals; the logic stays in this crate.

/// A bus transfer failed (no acknowledge, arbitration lost, a timeout).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct BusError;

/// The board's peripherals as the application drives them.
pub trait Board {
    /// Which board this is (the boot frame's and the identity line's `board`).
    const ID: spherebot_link::boot::BoardId;
    /// Whether the image sends the boot frame and the calibration report
    /// beside its telemetry (`spherebot_link::boot`, `calibration`). A board
    /// without the flash for them says false; the PC tools then warn that
    /// the image's identity is unchecked.
    const SENDS_REPORTS: bool = true;
    /// Writes `bytes` to the I²C device at 7-bit `address`.
    fn i2c_write(&mut self, address: u8, bytes: &[u8]) -> Result<(), BusError>;
    /// Writes `register` to the device at `address`, then reads `buf.len()`
    /// bytes from it (a repeated start: the MPU6050's burst read).
    fn i2c_read(&mut self, address: u8, register: u8, buf: &mut [u8]) -> Result<(), BusError>;
    /// The encoder's count since power-on (quadrature, ×4), wrapping.
    fn encoder_count(&mut self) -> i32;
    /// The servo's pulse width from the next 20 ms frame on, 0.5 µs units
    /// (already within `spherebot_link::board::SERVO_RANGE_US`).
    fn set_servo_half_us(&mut self, half_us: u16);
    /// The motor's duty, −255..=255 (sign = direction; 0 = coasting, off).
    fn set_motor_duty(&mut self, duty: i16);
    /// The next byte received on the serial link, if any.
    fn read_byte(&mut self) -> Option<u8>;
    /// Queues `bytes` for the serial link; false (nothing queued) when they
    /// do not fit: the frame is dropped whole.
    fn write(&mut self, bytes: &[u8]) -> bool;
    /// A free-running microsecond clock, wrapping.
    fn micros(&mut self) -> u32;
    /// The run LED (on while the loop is closed).
    fn run_led(&mut self, on: bool);
}
