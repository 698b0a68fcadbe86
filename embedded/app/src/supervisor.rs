//! The failsafe state machine: from each period's faults and the commands,
//! the mode (idle, running, failsafe) and the fault bits reported.
//!
//! Any bit of `faults::FAILSAFE` forces the outputs off (motor off, servo
//! neutral). Sensor, controller and overrun faults clear by themselves when
//! the cause goes (the sensor is re-probed every period); a link timeout is
//! latched until the next Start; the watchdog-reset bit is reported until
//! the next Start or Stop.

use spherebot_link::board::{LINK_TIMEOUT_MS, PERIOD_MS};
use spherebot_link::{faults, Command, Mode};

/// Periods without a command frame before the link times out.
const LINK_TIMEOUT_PERIODS: u16 = LINK_TIMEOUT_MS / PERIOD_MS;

/// The supervisor's memory.
pub struct Supervisor {
    /// Start received and not stopped since.
    started: bool,
    /// Latched bits (LINK_TIMEOUT, WATCHDOG_RESET).
    latched: u16,
    /// Periods since the last command frame.
    silent: u16,
    /// The mode of the previous period.
    mode: Mode,
}

impl Supervisor {
    /// After a reset; `by_watchdog` when the watchdog caused it.
    pub fn new(by_watchdog: bool) -> Self {
        Self {
            started: false,
            latched: if by_watchdog {
                faults::WATCHDOG_RESET
            } else {
                0
            },
            silent: 0,
            mode: Mode::Idle,
        }
    }

    /// A valid command frame arrived.
    pub fn command(&mut self, c: &Command) {
        self.silent = 0;
        match c {
            Command::Start => {
                self.started = true;
                self.latched = 0;
            }
            Command::Stop => {
                self.started = false;
                self.latched = 0;
            }
            _ => {}
        }
    }

    /// The mode of this period, given the faults seen so far in it; returns
    /// it with every bit to report, and whether the loop (re)enters running
    /// now (the controller should start afresh).
    pub fn period(&mut self, seen: u16) -> (Mode, u16, bool) {
        self.silent = self.silent.saturating_add(1);
        if self.started && self.silent > LINK_TIMEOUT_PERIODS {
            self.latched |= faults::LINK_TIMEOUT;
        }
        let bits = seen | self.latched;
        let mode = if !self.started {
            Mode::Idle
        } else if bits & faults::FAILSAFE != 0 {
            Mode::Failsafe
        } else {
            Mode::Running
        };
        let entering = mode == Mode::Running && self.mode != Mode::Running;
        self.mode = mode;
        (mode, bits, entering)
    }

    /// Not started (idle, whatever the faults): bring-up commands may drive
    /// the outputs.
    pub fn idle(&self) -> bool {
        !self.started
    }

    /// The controller held its output this period: failsafe from now.
    pub fn held(&mut self) -> Mode {
        if self.mode == Mode::Running {
            self.mode = Mode::Failsafe;
        }
        self.mode
    }
}
