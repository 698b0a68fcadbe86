//! The commands from the PC: the receive ring drained into the link's
//! decoder, each command handed on as it comes, what the next period needs
//! kept until it starts.
//!
//! Draining at every wake-up of the sleep as well as at each period's start
//! keeps the receive ring from filling (`usart`): no command is lost to a
//! burst. Start, Stop and the sign of life go to the supervisor at once
//! (it decides the mode at the next period); a gain is applied at once
//! (always between two updates, so before the next one); a setpoint is
//! checked (`spherebot_link::setpoint_in_range`) and kept for the next
//! period, or refused with `faults::SETPOINT_REFUSED` and never stored; a
//! bring-up command (servo jog, open-loop motor duty) is taken only while
//! idle and within its bounds, and holds for the link timeout (refused
//! otherwise, `faults::BRINGUP_REFUSED`); Start and Stop end it.

use crate::control;
use crate::supervisor::Supervisor;
use crate::usart;
use spherebot_core::controller::Setpoint;
use spherebot_link::board::{LINK_TIMEOUT_MS, PERIOD_MS};
use spherebot_link::{faults, setpoint_in_range, Command, Decoder, COMMAND_FRAME_MAX};

/// Periods a bring-up command holds the outputs (the link timeout).
const BRINGUP_PERIODS: u8 = (LINK_TIMEOUT_MS / PERIOD_MS) as u8;

/// The outputs asked for by the bring-up commands while idle: the servo
/// pulse (0.5 µs units) and the motor duty, each with the periods it still
/// holds.
#[derive(Clone, Copy, Default)]
pub struct Bringup {
    servo: Option<(u16, u8)>,
    motor: Option<(i16, u8)>,
}

impl Bringup {
    /// The servo pulse to hold now, if any.
    pub fn servo_half_us(&self) -> Option<u16> {
        self.servo.map(|(v, _)| v)
    }
    /// The motor duty to hold now, if any.
    pub fn motor_duty(&self) -> Option<i16> {
        self.motor.map(|(v, _)| v)
    }
    /// One period passed: what has held its time is dropped.
    fn tick(&mut self) {
        fn age<T>(slot: &mut Option<(T, u8)>) {
            if let Some((_, left)) = slot {
                *left -= 1;
                if *left == 0 {
                    *slot = None;
                }
            }
        }
        age(&mut self.servo);
        age(&mut self.motor);
    }
}

/// The decoder and what the next period takes.
pub struct Inbox {
    decoder: Decoder<Command, COMMAND_FRAME_MAX>,
    setpoint: Option<Setpoint<f32>>,
    bits: u16,
    bringup: Bringup,
}

impl Inbox {
    /// Nothing received yet.
    pub const fn new() -> Self {
        Self {
            decoder: Decoder::new(),
            setpoint: None,
            bits: 0,
            bringup: Bringup {
                servo: None,
                motor: None,
            },
        }
    }

    /// Decodes every byte received so far and hands the commands on.
    #[inline(never)]
    pub fn drain(&mut self, supervisor: &mut Supervisor, ctrl: &mut control::Active) {
        while let Some(b) = usart::read() {
            self.decoder.push(b);
            while let Some(c) = self.decoder.next_message() {
                supervisor.command(&c);
                if matches!(c, Command::Start | Command::Stop) {
                    self.bringup = Bringup::default();
                }
                let bringup_ok = supervisor.idle() && c.bringup_in_range();
                match c {
                    Command::ServoJog { half_us } if bringup_ok => {
                        self.bringup.servo = Some((half_us, BRINGUP_PERIODS));
                    }
                    Command::MotorDuty { duty } if bringup_ok => {
                        self.bringup.motor = Some((duty, BRINGUP_PERIODS));
                    }
                    Command::ServoJog { .. } | Command::MotorDuty { .. } => {
                        self.bits |= faults::BRINGUP_REFUSED;
                    }
                    Command::Setpoint(s) => {
                        if setpoint_in_range(&s) {
                            self.setpoint = Some(s);
                        } else {
                            self.bits |= faults::SETPOINT_REFUSED;
                        }
                    }
                    #[cfg(feature = "test-hang")]
                    Command::SetGain { index: 255, .. } => loop {
                        core::sync::atomic::compiler_fence(core::sync::atomic::Ordering::SeqCst);
                    },
                    #[cfg(feature = "test-hang")]
                    Command::SetGain { index: 254, .. } => panic!(),
                    Command::SetGain { index, value } => {
                        self.bits |= if control::set_gain(ctrl, index, value) {
                            faults::GAIN_SET
                        } else {
                            faults::GAIN_REFUSED
                        };
                    }
                    _ => {}
                }
            }
        }
    }

    /// What came since the last call, once per period: the newest good
    /// setpoint, the GAIN_SET, GAIN_REFUSED, SETPOINT_REFUSED and
    /// BRINGUP_REFUSED bits, and the bring-up outputs to hold this period.
    pub fn take(&mut self) -> (Option<Setpoint<f32>>, u16, Bringup) {
        let bits = core::mem::take(&mut self.bits);
        let bringup = self.bringup;
        self.bringup.tick();
        (self.setpoint.take(), bits, bringup)
    }
}
