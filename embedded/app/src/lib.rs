//! spherebot's firmware logic, independent of the board: one control
//! period from the IMU's words to the PWM's pulse widths, the supervisor's
//! failsafes and the serial link, all from spherebot-core and
//! spherebot-link. A board implements [`Board`] (its bus, timers, PWM and
//! UART) and calls [`App::poll`] while it waits for the period's tick,
//! [`App::period`] at each tick and [`App::end_period`] after it
//! (docs/FIRMWARE.md).
//!
//! One period: the commands received; the MPU6050's 14-byte burst
//! (re-probed every period until it answers; a burst identical to the
//! last five is a frozen sensor); the encoder; the state estimate
//! (`spherebot_core::state_estimate`: gyro calibration over the first
//! second, attitude filter, encoder, servo model); the supervisor's mode;
//! while running the start-up sequence (`spherebot_core::startup`: the
//! loop closes at the pose the robot is in, with Ξ̂(0) that holds it, and
//! the setpoints ramp to the commanded ones), UESMC with the `robust`
//! preset from the state predicted over the computation delay
//! (`spherebot_core::predictor`), the actuator inverses
//! (`spherebot_core::servo_drive`, `motor_drive`); one telemetry frame,
//! and after a reset and once a second the boot frame ([`identity`]), once
//! the calibration report.
#![cfg_attr(not(test), no_std)]
#![deny(missing_docs)]

pub mod board;
pub mod drives;
pub mod identity;
pub mod inbox;
pub mod mpu6050;
pub mod robot;
pub mod supervisor;

pub use board::{Board, BusError};

use spherebot_core::attitude::ImuReading;
use spherebot_core::controller::{Controller, Measurement, Setpoint};
use spherebot_core::predictor::Predictor;
use spherebot_core::startup::{holding_estimate, Startup};
use spherebot_core::state_estimate::StateEstimator;
use spherebot_core::Channel;
use spherebot_link::boot::{ResetCause, BOOT_EVERY_PERIODS};
use spherebot_link::{
    faults, Calibration, Message, Mode, Telemetry, BOOT_FRAME, CALIBRATION_FRAME, TELEMETRY_FRAME,
};

/// The controller: UESMC (the `robust` preset, [`robot::CONFIG`]).
pub type Active = spherebot_core::Uesmc<f32>;

/// A burst identical to the previous one this many periods in a row is a
/// frozen sensor (a real MPU6050's noise changes the low bits every sample).
pub const FROZEN_PERIODS: u8 = 5;
/// m/s² per accelerometer LSB at ±2 g (AFS_SEL = 0).
const ACCEL_PER_LSB: f32 = robot::GRAVITY / 16384.0;
/// rad/s per gyro LSB at ±250 °/s (FS_SEL = 0).
const GYRO_PER_LSB: f32 = core::f32::consts::PI / 180.0 / 131.0;

/// The burst in SI units, box axes = sensor axes (docs/HARDWARE.md, IMU orientation).
fn reading(raw: &mpu6050::Raw) -> ImuReading<f32> {
    ImuReading {
        accel: raw.accel.map(|w| f32::from(w) * ACCEL_PER_LSB),
        gyro: raw.gyro.map(|w| f32::from(w) * GYRO_PER_LSB),
    }
}

/// The application's state across periods.
pub struct App {
    supervisor: supervisor::Supervisor,
    inbox: inbox::Inbox,
    estimator: StateEstimator<f32>,
    drives: drives::Drives,
    controller: Active,
    startup: Startup<f32>,
    predictor: Predictor<f32>,
    /// β the last servo command predicts at the next sample (the
    /// estimator's servo model input).
    servo_angle: f32,
    /// β the last servo command predicts at its frame's end.
    servo_frame_end: f32,
    /// The torque applied since the last update (the predictor's input).
    applied: [f32; 2],
    /// The state predicted over the computation delay at the last update
    /// (what the actuator inverses are given, as the host's chain).
    predicted: spherebot_core::State<f32>,
    /// (θ̇d, x1d) the PC commanded; section 4's 0.5 rad/s, upright, until it does.
    commanded: Setpoint<f32>,
    imu_ready: bool,
    last_raw: mpu6050::Raw,
    same: u8,
    report: Telemetry,
    overrun: bool,
    overruns: u16,
    awake_us: u16,
    max_awake_us: u16,
    /// Why the board last reset (the boot frame's).
    reset: ResetCause,
    /// The calibration report is owed (the estimate became ready) or sent.
    calibration: CalibrationReport,
    /// The clock at this period's start.
    t0: u32,
    period: u32,
}

impl App {
    /// After a reset; `by_watchdog` when the watchdog caused it.
    pub fn new(by_watchdog: bool) -> Self {
        Self {
            supervisor: supervisor::Supervisor::new(by_watchdog),
            inbox: inbox::Inbox::new(),
            estimator: StateEstimator::from_checked(robot::estimator(&robot::parts())),
            drives: drives::Drives::build(),
            controller: Active::from_validated(robot::CONFIG),
            startup: Startup::from_checked(robot::startup(), robot::PERIOD),
            predictor: Predictor::from_checked(&robot::MODEL, robot::COMPUTATION_DELAY)
                .rates_only_on_balance(),
            servo_angle: 0.0,
            servo_frame_end: 0.0,
            applied: [0.0; 2],
            predicted: [0.0; 8],
            commanded: Setpoint {
                velocity: 0.5,
                lean: 0.0,
            },
            imu_ready: false,
            last_raw: mpu6050::Raw::default(),
            same: 0,
            report: Telemetry::default(),
            overrun: false,
            overruns: 0,
            awake_us: 0,
            max_awake_us: 0,
            reset: if by_watchdog {
                ResetCause::Watchdog
            } else {
                ResetCause::PowerOn
            },
            calibration: CalibrationReport::Pending,
            t0: 0,
            period: 0,
        }
    }

    /// Decodes what the link received so far (call it while waiting for
    /// the tick, so that no burst of commands overflows the board's buffer).
    pub fn poll(&mut self, board: &mut impl Board) {
        self.inbox
            .drain(board, &mut self.supervisor, &mut self.controller);
    }

    /// The telemetry of the last period.
    pub fn report(&self) -> &Telemetry {
        &self.report
    }

    /// One control period, from the tick: sensor to PWM, then the telemetry frame.
    pub fn period<B: Board>(&mut self, board: &mut B) {
        self.t0 = board.micros();
        let mut seen = if self.overrun { faults::OVERRUN } else { 0 };

        // Commands first, so that a Start or a gain takes effect at this
        // period's sample.
        self.poll(board);
        let (new_setpoint, link_bits, bringup) = self.inbox.take();
        if let Some(s) = new_setpoint {
            self.commanded = s;
        }
        seen |= link_bits;

        if !self.imu_ready {
            match mpu6050::probe(board) {
                Ok(()) => self.imu_ready = true,
                Err(mpu6050::ImuError::Identity(_)) => seen |= faults::IMU_IDENTITY,
                Err(mpu6050::ImuError::Bus) => seen |= faults::IMU_BUS,
            }
        }
        let raw = if self.imu_ready {
            match mpu6050::read(board) {
                Ok(r) => Some(r),
                Err(_) => {
                    self.imu_ready = false;
                    seen |= faults::IMU_BUS;
                    None
                }
            }
        } else {
            None
        };
        let count = board.encoder_count();
        let mut ready = false;
        if let Some(r) = raw {
            self.same = if r == self.last_raw {
                self.same.saturating_add(1)
            } else {
                0
            };
            self.last_raw = r;
            if self.same >= FROZEN_PERIODS {
                seen |= faults::IMU_FROZEN;
            }
            let e = self.estimator.update(&reading(&r), count, self.servo_angle);
            self.report.state = e.x;
            ready = e.ready();
            if !ready {
                seen |= faults::ESTIMATE_NOT_READY;
            }
        }

        let (mut mode, mut bits, entering) = self.supervisor.period(seen);
        // The LED before the update: a simulation takes its edge as the
        // loop's t = 0 (this period's sensor burst).
        board.run_led(mode == Mode::Running);
        if entering {
            self.close_loop();
        }
        self.report.torque = [0.0; 2];
        self.report.setpoint = self.commanded;
        if mode == Mode::Running {
            match self
                .startup
                .update(ready, &self.report.state, &self.commanded)
            {
                Some(sp) => {
                    self.report.setpoint = sp;
                    let (held, clamped) = self.control_step(&sp);
                    if clamped {
                        bits |= faults::ASIN_CLAMP;
                    }
                    if held {
                        bits |= faults::CONTROLLER_HELD;
                        mode = self.supervisor.held();
                    }
                }
                // Not reachable (not ready is a failsafe bit): outputs off.
                None => mode = self.supervisor.held(),
            }
        }
        board.run_led(mode == Mode::Running);
        let r = &mut self.report;
        if mode == Mode::Running {
            if servo_latched(self.period) {
                let o = self
                    .drives
                    .command(&self.predicted, r.torque, r.estimate[0]);
                self.servo_angle = o.servo_angle;
                self.servo_frame_end = o.servo_frame_end;
                r.servo_half_us = o.servo_half_us;
                r.motor_duty = o.motor_duty;
            } else {
                // No frame starts before the next command: the servo keeps
                // its pulse, the estimator gets β at the frame's end next.
                self.servo_angle = self.servo_frame_end;
                r.motor_duty = self.drives.motor_duty(&self.predicted, r.torque[1]);
            }
            self.applied = r.torque;
        } else if mode == Mode::Idle
            && (bringup.servo_half_us().is_some() || bringup.motor_duty().is_some())
        {
            // Bring-up while idle: what was asked for, the rest off.
            r.servo_half_us = drives::clamp_servo(bringup.servo_half_us().unwrap_or(NEUTRAL));
            r.motor_duty = bringup.motor_duty().unwrap_or(0);
        } else {
            r.servo_half_us = NEUTRAL;
            r.motor_duty = 0;
            self.servo_angle = 0.0;
            self.servo_frame_end = 0.0;
            self.applied = [0.0; 2];
        }
        board.set_servo_half_us(r.servo_half_us);
        board.set_motor_duty(r.motor_duty);

        r.period = self.period;
        r.mode = mode;
        r.faults = bits;
        r.awake_us = self.awake_us;
        r.max_awake_us = self.max_awake_us;
        r.overruns = self.overruns;
        if !B::SENDS_REPORTS {
            let mut frame = [0u8; TELEMETRY_FRAME];
            if let Ok(n) = r.encode(&mut frame) {
                // A full buffer drops the frame whole; the PC sees the period gap.
                let _ = board.write(&frame[..n]);
            }
            return;
        }
        // One write: the telemetry frame, and behind it after a reset and
        // once a second the boot frame, or once the calibration report
        // (either fits beside it in the period at the link's rate:
        // spherebot_link::boot, calibration).
        if ready && self.calibration == CalibrationReport::Pending {
            self.calibration = CalibrationReport::Owed;
        }
        let mut frame = [0u8; TELEMETRY_FRAME + max(BOOT_FRAME, CALIBRATION_FRAME)];
        if let Ok(mut n) = r.encode(&mut frame) {
            if self.period.is_multiple_of(BOOT_EVERY_PERIODS) {
                let boot = identity::boot(B::ID, self.reset, self.period);
                n += boot.encode(&mut frame[n..]).unwrap_or(0);
            } else if self.calibration == CalibrationReport::Owed {
                let f = self.estimator.attitude_filter();
                let pose = f.attitude();
                let report = Calibration {
                    gyro_bias: f.bias(),
                    lean: pose.lean,
                    pitch: pose.pitch,
                    restarts: f.restarts(),
                };
                n += report.encode(&mut frame[n..]).unwrap_or(0);
                self.calibration = CalibrationReport::Sent;
            }
            // A full buffer drops the write whole; the PC sees the period gap.
            let _ = board.write(&frame[..n]);
        }
    }

    /// After [`App::period`]: `overran` when the next period's tick had
    /// already come (the next period then fails safe).
    pub fn end_period(&mut self, board: &mut impl Board, overran: bool) {
        let elapsed = board.micros().wrapping_sub(self.t0);
        self.awake_us = elapsed.min(u32::from(u16::MAX)) as u16;
        self.max_awake_us = self.max_awake_us.max(self.awake_us);
        self.overrun = overran;
        if overran {
            self.overruns = self.overruns.saturating_add(1);
        }
        self.period = self.period.wrapping_add(1);
    }

    /// The loop (re)closes: a fresh controller whose first output holds
    /// the pose measured now (`holding_estimate`), with the gains it has
    /// now; the start-up ramp from that pose.
    fn close_loop(&mut self) {
        let hold = holding_estimate(&robot::MODEL, &self.report.state);
        let mut config = *self.controller.config();
        config.initial_estimate = hold;
        self.controller = match config.validate() {
            Ok(c) => Active::from_validated(c),
            // A non-finite estimate: from Ξ̂(0) = 0 (the guard then holds).
            Err(_) => {
                config.initial_estimate = [0.0; 2];
                let mut c = Active::from_validated(robot::CONFIG);
                // The gains set over the link are kept either way.
                if let Ok(v) = config.validate() {
                    c = Active::from_validated(v);
                }
                c
            }
        };
        self.startup = Startup::from_checked(robot::startup(), robot::PERIOD);
        // Outputs were off: nothing applied yet (as the host's chain).
        self.applied = [0.0; 2];
    }

    /// One controller update from the state predicted over the computation
    /// delay; fills the report's torque, estimate and references; returns
    /// (output held, reference clamped).
    fn control_step(&mut self, sp: &Setpoint<f32>) -> (bool, bool) {
        let c = &self.controller;
        let lumped = c
            .lumped_estimator(Channel::Balance)
            .zip(c.lumped_estimator(Channel::Velocity));
        let x = &self.report.state;
        let predicted = match lumped {
            Some((bx, vy)) => {
                self.predictor
                    .predict_lumped(x, self.applied, [bx.estimate(), vy.estimate()])
            }
            None => self
                .predictor
                .predict(x, self.applied, self.report.estimate),
        };
        self.predicted = predicted;
        let t = self.period as f32 * robot::PERIOD + robot::COMPUTATION_DELAY;
        let out = self.controller.update(&Measurement { t, x: predicted }, sp);
        let d = &out.diagnostics;
        let r = &mut self.report;
        r.estimate = d.estimate.unwrap_or([0.0; 2]);
        r.reference = d.pendulum_reference;
        let held = d.faults.held();
        r.torque = if held { [0.0; 2] } else { out.torque };
        (held, d.faults.asin_clamp[0] || d.faults.asin_clamp[1])
    }
}

/// Where the calibration report stands.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum CalibrationReport {
    /// The calibration is not complete.
    Pending,
    /// Complete: the report goes in the next period without a boot frame.
    Owed,
    /// Sent (once per reset).
    Sent,
}

/// The larger of two sizes (for a buffer's length).
const fn max(a: usize, b: usize) -> usize {
    if a > b {
        a
    } else {
        b
    }
}

/// Whether the servo latches period `period`'s command. The boards start
/// the servo's 20 ms PWM frames with their clock, one period before the
/// first tick, so a frame begins at each odd period's tick and takes the
/// command of the even period before it, written ~1 ms after that tick.
/// The host's chain (`spherebot_sim::onboard`) runs one inverse per frame
/// for the command its servo latches in the same phase: the SITL's
/// host-agreement test pins it (the other phase is 20 ms stale).
pub fn servo_latched(period: u32) -> bool {
    period.is_multiple_of(SERVO_FRAME_PERIODS)
}

/// Control periods per servo frame: [`robot::parts`]' 20 ms frame over the
/// 10 ms period (checked by this crate's tests).
pub const SERVO_FRAME_PERIODS: u32 = 2;

/// The servo's neutral pulse, 0.5 µs units.
pub const NEUTRAL: u16 = 2 * spherebot_link::board::SERVO_NEUTRAL_US;

#[cfg(test)]
mod tests;
