//! The test image's loop (feature `test-stand-in`, tests only): the
//! stand-ins (`stand_in`) in the chain's place, the `corrected` UESMC
//! (`control`), the link (`inbox`) and spherebot-app's supervisor, at
//! 100 Hz from the 1 kHz tick. It fits the ATmega328P and keeps its
//! period, so that the SITL's machinery can be tested on the chip as it is
//! (docs/FIRMWARE.md); it cannot balance a real robot.

use crate::{
    awake, control, encoder, inbox, motor, mpu6050, run_led, servo, stand_in, supervisor, tick,
};
use crate::{identity, outputs_off, usart, watchdog};
use avr_device::atmega328p::Peripherals;
use spherebot_core::controller::{Controller, Measurement, Setpoint};
use spherebot_link::board::PERIOD_MS;
use spherebot_link::{faults, Message, Mode, Telemetry, TELEMETRY_FRAME};

/// A burst identical to the previous one this many periods in a row is a
/// frozen sensor (a real MPU6050's noise changes the low bits every sample).
/// (spherebot-app's, which the test image does not link.)
const FROZEN_PERIODS: u8 = 5;

/// Keeps the identity in the image (the linker drops what nothing uses).
#[inline(always)]
pub fn keep_identity() {
    identity::keep();
}

/// Builds the controller in the caller's frame, so that the loop's frame
/// does not hold the construction's temporaries as well, and runs the loop.
#[inline(always)]
pub fn start(dp: &Peripherals, by_watchdog: bool) -> ! {
    let mut controller = control::build();
    run(dp, by_watchdog, &mut controller)
}

/// One period's controller update, in a frame of its own: fills the
/// report's torque, estimate and references from its state and setpoint;
/// returns (output held, reference clamped).
#[inline(never)]
fn control_step(ctrl: &mut control::Active, t: f32, report: &mut Telemetry) -> (bool, bool) {
    let m = Measurement { t, x: report.state };
    let out = ctrl.update(&m, &report.setpoint);
    let d = &out.diagnostics;
    report.estimate = d.estimate.unwrap_or([0.0; 2]);
    report.reference = d.pendulum_reference;
    let held = d.faults.held();
    report.torque = if held { [0.0; 2] } else { out.torque };
    (held, d.faults.asin_clamp[0] || d.faults.asin_clamp[1])
}

/// Encodes and queues one telemetry frame, in a frame of its own.
#[inline(never)]
fn send_report(dp: &Peripherals, report: &Telemetry) {
    let mut frame = [0u8; TELEMETRY_FRAME];
    if let Ok(n) = report.encode(&mut frame) {
        // A full ring drops this frame whole; the PC sees the period gap.
        let _ = usart::write_all(&dp.USART0, &frame[..n]);
    }
}

/// The loop; never returns.
#[inline(never)]
fn run(dp: &Peripherals, by_watchdog: bool, controller: &mut control::Active) -> ! {
    let mut supervisor = supervisor::Supervisor::new(by_watchdog);
    let mut inbox = inbox::Inbox::new();
    let mut estimator = stand_in::Estimator::new(encoder::count());
    // Whole encoder turns moved out of the count (see below).
    let mut turns = 0i16;
    // (θ̇d, x1d) until the PC sends its own: section 4's 0.5 rad/s, upright.
    let mut setpoint = Setpoint {
        velocity: 0.5f32,
        lean: 0.0,
    };
    let mut imu_ready = false;
    let (mut last_raw, mut same) = (mpu6050::Raw::default(), 0u8);
    let mut report = Telemetry::default();
    let (mut overrun, mut overruns) = (false, 0u16);
    let (mut awake_us, mut max_awake_us) = (0u16, 0u16);
    let mut next = tick::millis().wrapping_add(u32::from(PERIOD_MS));
    let mut period = 0u32;

    loop {
        tick::sleep_until(next, || inbox.drain(&mut supervisor, controller));
        let t0 = tick::micros(&dp.TC0);
        awake(dp, true);
        let mut seen = if overrun { faults::OVERRUN } else { 0 };

        // Commands first, so that a Start or a gain takes effect at this
        // period's sample.
        inbox.drain(&mut supervisor, controller);
        let (new_setpoint, link_bits, bringup) = inbox.take();
        if let Some(s) = new_setpoint {
            setpoint = s;
        }
        seen |= link_bits;

        // The sensor: re-probed every period until it answers.
        if !imu_ready {
            match mpu6050::probe(&dp.TWI) {
                Ok(()) => imu_ready = true,
                Err(mpu6050::ImuError::Identity(_)) => seen |= faults::IMU_IDENTITY,
                Err(mpu6050::ImuError::Bus(_)) => seen |= faults::IMU_BUS,
            }
        }
        let raw = if imu_ready {
            match mpu6050::read(&dp.TWI) {
                Ok(r) => Some(r),
                Err(_) => {
                    imu_ready = false;
                    seen |= faults::IMU_BUS;
                    None
                }
            }
        } else {
            None
        };
        let count = encoder::count();
        // Whole turns move to `turns`, so that the x5 the controller sees
        // stays within one turn, where f32 resolves it finely (2⁻²⁴·|x5|);
        // the controller's x5d moves with it (e5 unchanged) and the
        // telemetry reports the whole angle.
        let count = if count.unsigned_abs() >= stand_in::COUNTS_PER_TURN as u32 {
            let turn = stand_in::COUNTS_PER_TURN * count.signum();
            encoder::shift(turn);
            estimator.shift(turn);
            turns = turns.wrapping_add(count.signum() as i16);
            control::shift_origin(controller, count.signum() as f32 * core::f32::consts::TAU);
            count - turn
        } else {
            count
        };
        if let Some(r) = raw {
            same = if r == last_raw {
                same.saturating_add(1)
            } else {
                0
            };
            last_raw = r;
            if same >= FROZEN_PERIODS {
                seen |= faults::IMU_FROZEN;
            }
            {
                report.state = estimator.update(&r, count);
            }
        } else {
            // No burst: the bus fault above holds the outputs off.
            estimator.skip(count);
        }

        let (mut mode, mut bits, entering) = supervisor.period(seen);
        // The LED before the update: the simulation takes its edge as the
        // loop's t = 0 (this period's sensor burst).
        run_led(dp, mode == Mode::Running);
        if entering {
            // A fresh controller each time the loop closes: its estimates
            // are stale after a stop or a fault; its position reference
            // starts at the shell angle measured now.
            control::restart(controller);
        }
        report.torque = [0.0; 2];
        report.setpoint = setpoint;
        if mode == Mode::Running {
            // The time stamp: only its differences are used.
            let t = period as f32 * control::PERIOD;
            let (held, clamped) = control_step(controller, t, &mut report);
            if clamped {
                bits |= faults::ASIN_CLAMP;
            }
            if held {
                bits |= faults::CONTROLLER_HELD;
                mode = supervisor.held();
            }
        }
        run_led(dp, mode == Mode::Running);
        if mode == Mode::Running {
            let (half_us, duty) = (
                stand_in::servo_half_us(report.torque[0]),
                stand_in::motor_duty(report.torque[1]),
            );
            report.servo_half_us = servo::set_half_us(&dp.TC1, half_us);
            report.motor_duty = motor::set_duty(&dp.TC2, &dp.PORTB, duty);
        } else if mode == Mode::Idle
            && (bringup.servo_half_us().is_some() || bringup.motor_duty().is_some())
        {
            // Bring-up while idle: what was asked for, the rest off.
            report.servo_half_us = match bringup.servo_half_us() {
                Some(half_us) => servo::set_half_us(&dp.TC1, half_us),
                None => servo::neutral(&dp.TC1),
            };
            report.motor_duty = match bringup.motor_duty() {
                Some(duty) => motor::set_duty(&dp.TC2, &dp.PORTB, duty),
                None => {
                    motor::off(&dp.TC2, &dp.PORTB);
                    0
                }
            };
        } else {
            outputs_off(dp);
            report.servo_half_us = servo::neutral(&dp.TC1);
            report.motor_duty = 0;
        }

        let x5 = report.state[4];
        {
            report.state[4] = x5 + f32::from(turns) * core::f32::consts::TAU;
        }
        report.period = period;
        report.mode = mode;
        report.faults = bits;
        report.awake_us = awake_us;
        report.max_awake_us = max_awake_us;
        report.overruns = overruns;
        send_report(dp, &report);
        {
            report.state[4] = x5;
        }

        // Timing: an overrun when the next period's tick has already passed.
        let elapsed = tick::micros(&dp.TC0).wrapping_sub(t0);
        awake_us = elapsed.min(u32::from(u16::MAX)) as u16;
        max_awake_us = max_awake_us.max(awake_us);
        next = next.wrapping_add(u32::from(PERIOD_MS));
        let now = tick::millis();
        overrun = (now.wrapping_sub(next) as i32) >= 0;
        if overrun {
            overruns = overruns.saturating_add(1);
            next = now.wrapping_add(1);
        }
        period = period.wrapping_add(1);
        watchdog::feed();
        awake(dp, false);
    }
}
