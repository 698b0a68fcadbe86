//! Telemetry, robot → PC: one frame per control period.

use crate::command::{read_setpoint, write_setpoint};
use crate::frame::{fixed_payload, FrameError, Message, Writer, FRAME_OVERHEAD, MAX_PAYLOAD};
use spherebot_core::controller::Setpoint;

/// Kind byte of a [`Telemetry`] frame.
pub const KIND_TELEMETRY: u8 = 0x81;
/// Payload bytes of a [`Telemetry`] frame.
pub const TELEMETRY_PAYLOAD: usize = 81;
/// Bytes of a whole [`Telemetry`] frame.
pub const TELEMETRY_FRAME: usize = TELEMETRY_PAYLOAD + FRAME_OVERHEAD;

/// What the firmware is doing.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
#[repr(u8)]
pub enum Mode {
    /// Waiting for [`crate::Command::Start`]: outputs off.
    #[default]
    Idle = 0,
    /// The loop is closed.
    Running = 1,
    /// A fault holds the outputs off (motor off, servo neutral); see the
    /// fault bits. Left automatically when the fault clears, except a link
    /// timeout, which needs a new Start.
    Failsafe = 2,
}

impl Mode {
    fn from_u8(v: u8) -> Option<Mode> {
        match v {
            0 => Some(Mode::Idle),
            1 => Some(Mode::Running),
            2 => Some(Mode::Failsafe),
            _ => None,
        }
    }
}

/// The fault bits of [`Telemetry::faults`].
pub mod faults {
    /// The MPU6050 read failed on the bus (NACK, arbitration loss, timeout).
    pub const IMU_BUS: u16 = 1 << 0;
    /// WHO_AM_I did not read 0x68 (wrong or absent chip).
    pub const IMU_IDENTITY: u16 = 1 << 1;
    /// The controller held its output (implausible or non-finite numbers).
    pub const CONTROLLER_HELD: u16 = 1 << 2;
    /// No valid command frame within the link timeout while running.
    pub const LINK_TIMEOUT: u16 = 1 << 3;
    /// The previous period's work did not finish before the next tick.
    pub const OVERRUN: u16 = 1 << 4;
    /// The last reset came from the watchdog (a hang), reported until Stop or Start.
    pub const WATCHDOG_RESET: u16 = 1 << 5;
    /// The IMU's data did not change between two periods (a frozen sensor).
    pub const IMU_FROZEN: u16 = 1 << 6;
    /// The reference angle of (16) was clamped (|Ξ̂| ≥ mp·g·L): not a failsafe.
    pub const ASIN_CLAMP: u16 = 1 << 7;
    /// The state estimate is not ready: the gyro calibration after power-on
    /// (the robot must be still), or the attitude filter rejected the reading.
    pub const ESTIMATE_NOT_READY: u16 = 1 << 8;
    /// A `SetGain` was applied this period (its effect starts with this
    /// period's update): an acknowledgement, not a fault.
    pub const GAIN_SET: u16 = 1 << 9;
    /// A `SetGain` was refused this period (no such gain, a value the
    /// configuration's validation refuses, or one fixed when the controller
    /// was built); the controller is unchanged: not a failsafe.
    pub const GAIN_REFUSED: u16 = 1 << 10;
    /// A `Setpoint` outside `crate::command::setpoint_in_range` (NaN,
    /// infinite, absurd) was refused since the last frame; the setpoint in
    /// force is unchanged: not a failsafe.
    pub const SETPOINT_REFUSED: u16 = 1 << 11;
    /// A bring-up command (`ServoJog`, `MotorDuty`) was refused since the
    /// last frame: out of its bounds, or the robot not idle: not a failsafe.
    pub const BRINGUP_REFUSED: u16 = 1 << 12;
    /// The bits that force the outputs off.
    pub const FAILSAFE: u16 = IMU_BUS
        | IMU_IDENTITY
        | CONTROLLER_HELD
        | LINK_TIMEOUT
        | OVERRUN
        | IMU_FROZEN
        | ESTIMATE_NOT_READY;
}

/// One period's report.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Telemetry {
    /// Control periods since reset (t = period · T).
    pub period: u32,
    /// What the firmware is doing.
    pub mode: Mode,
    /// [`faults`] bits of this period.
    pub faults: u16,
    /// The estimated state x1..x8 the controller was given (rad, rad/s).
    pub state: [f32; 8],
    /// (τx, τy) the controller asked for, N·m (0 when not running).
    pub torque: [f32; 2],
    /// The setpoint in force (on the wire θ̇d rad/s then x1d rad, as in
    /// [`crate::Command::Setpoint`]).
    pub setpoint: Setpoint<f32>,
    /// The controller's (Ξ̂x, Ξ̂y), N·m.
    pub estimate: [f32; 2],
    /// The controller's pendulum references (x3d, x7d) of (16), rad.
    pub reference: [f32; 2],
    /// Servo pulse width written to the timer (OCR1A), 0.5 µs units (3 000 = 1 500 µs, neutral).
    pub servo_half_us: u16,
    /// Motor duty written to the timer, −255..255 (sign = direction).
    pub motor_duty: i16,
    /// Time awake in the previous period (tick to sleep), µs.
    pub awake_us: u16,
    /// Longest awake time since reset, µs.
    pub max_awake_us: u16,
    /// Ticks at which the previous period's work had not finished, since reset.
    pub overruns: u16,
}

impl Message for Telemetry {
    fn write_payload(&self, out: &mut [u8; MAX_PAYLOAD]) -> (u8, usize) {
        let mut w = Writer::new(out);
        w.u32(self.period);
        w.u8(self.mode as u8);
        w.u16(self.faults);
        for v in self.state.iter().chain(&self.torque) {
            w.f32(*v);
        }
        write_setpoint(&mut w, &self.setpoint);
        for v in self.estimate.iter().chain(&self.reference) {
            w.f32(*v);
        }
        w.u16(self.servo_half_us);
        w.i16(self.motor_duty);
        w.u16(self.awake_us);
        w.u16(self.max_awake_us);
        w.u16(self.overruns);
        debug_assert_eq!(w.len, TELEMETRY_PAYLOAD);
        (KIND_TELEMETRY, w.len)
    }

    fn read_payload(kind: u8, payload: &[u8]) -> Result<Self, FrameError> {
        let mut r = fixed_payload(kind, KIND_TELEMETRY, payload, TELEMETRY_PAYLOAD)?;
        let period = r.u32();
        let mode = Mode::from_u8(r.u8()).ok_or(FrameError::BadField { kind })?;
        let faults = r.u16();
        let mut t = Telemetry {
            period,
            mode,
            faults,
            ..Telemetry::default()
        };
        for v in t.state.iter_mut() {
            *v = r.f32();
        }
        for v in t.torque.iter_mut() {
            *v = r.f32();
        }
        t.setpoint = read_setpoint(&mut r);
        for v in t.estimate.iter_mut().chain(t.reference.iter_mut()) {
            *v = r.f32();
        }
        t.servo_half_us = r.u16();
        t.motor_duty = r.i16();
        t.awake_us = r.u16();
        t.max_awake_us = r.u16();
        t.overruns = r.u16();
        Ok(t)
    }
}
