//! spherebot's Arduino Nano (ATmega328P, 16 MHz) firmware.
//!
//! One loop at 100 Hz from the 1 kHz tick: sleep until the period starts,
//! read the commands, read the MPU6050 (one 14-byte burst at 400 kHz),
//! snapshot the encoder, estimate the state, update the controller, drive
//! the servo and the motor, queue one telemetry frame; an overrun is counted
//! and fails safe for a period. docs/FIRMWARE.md has the pin map, the frames,
//! the failsafe rules and the measured budgets.
#![no_std]
#![no_main]
#![feature(abi_avr_interrupt, asm_experimental_arch)]

#[cfg(not(feature = "test-stand-in"))]
mod actuation;
mod control;
mod encoder;
#[cfg(not(feature = "test-stand-in"))]
mod estimate;
mod identity;
mod inbox;
mod motor;
mod mpu6050;
mod pins;
// The parts and estimator constants are the chain's; the test image's
// stand-ins use only the period.
#[cfg_attr(feature = "test-stand-in", allow(dead_code))]
mod robot;
mod servo;
#[cfg(feature = "test-stand-in")]
mod stand_in;
// The supervisor is the board-independent application's (embedded/app),
// one file for both boards.
#[path = "../../app/src/supervisor.rs"]
mod supervisor;
mod tick;
mod twi;
mod usart;
mod watchdog;

use avr_device::atmega328p::Peripherals;
use spherebot_core::controller::{Controller, Measurement, Setpoint};
use spherebot_link::board::PERIOD_MS;
use spherebot_link::{faults, Message, Mode, Telemetry, TELEMETRY_FRAME};

// avr-libc's libm.a and libc.a ahead of compiler-builtins on the link line:
// its float arithmetic, sin, cos, asin, exp, sqrt, memcpy and memset.
#[link(name = "m")]
#[link(name = "c")]
extern "C" {}

/// Byte the free RAM is painted with at boot; the simulation finds the
/// deepest stack as the lowest byte that changed.
const PAINT: u8 = 0xA5;
/// A burst identical to the previous one this many periods in a row is a
/// frozen sensor (a real MPU6050's noise changes the low bits every sample).
const FROZEN_PERIODS: u8 = 5;

extern "C" {
    /// First free RAM byte after .data and .bss (avr-libc's linker script).
    static __heap_start: u8;
}

/// Outputs off from anywhere: motor off, servo neutral.
fn outputs_off(dp: &Peripherals) {
    motor::off(&dp.TC2, &dp.PORTB);
    servo::neutral(&dp.TC1);
}

#[panic_handler]
fn panic(_: &core::panic::PanicInfo) -> ! {
    avr_device::interrupt::disable();
    // SAFETY: the program is over; nothing else touches the peripherals.
    let dp = unsafe { Peripherals::steal() };
    outputs_off(&dp);
    // Not fed: the watchdog resets the chip.
    loop {}
}

/// Paints [__heap_start, SP − 32) with PAINT.
#[inline(always)]
fn paint_free_ram(dp: &Peripherals) {
    let start = core::ptr::addr_of!(__heap_start) as u16;
    let _ = dp;
    // SAFETY: reading SPL and SPH (data-space 0x5D, 0x5E).
    let sp = unsafe {
        u16::from(core::ptr::read_volatile(0x5D as *const u8))
            | (u16::from(core::ptr::read_volatile(0x5E as *const u8)) << 8)
    };
    let mut a = start;
    while a < sp.saturating_sub(32) {
        // SAFETY: free RAM between the statics and the live stack.
        unsafe { core::ptr::write_volatile(a as *mut u8, PAINT) };
        a += 1;
    }
}

/// Sets or clears PORTB bits `mask` (outputs of their own).
fn pin(dp: &Peripherals, mask: u8, on: bool) {
    // SAFETY: only the bits of `mask` change.
    dp.PORTB.portb().modify(|r, w| unsafe {
        w.bits(if on {
            r.bits() | mask
        } else {
            r.bits() & !mask
        })
    });
}

#[avr_device::entry]
fn main() -> ! {
    // SAFETY: the only owner of the peripherals, taken once.
    let dp = unsafe { Peripherals::steal() };
    let by_watchdog = watchdog::init(&dp.CPU, &dp.WDT);
    identity::keep();
    paint_free_ram(&dp);
    servo::init(&dp.TC1, &dp.PORTB);
    motor::init(&dp.TC2, &dp.PORTB);
    // SAFETY: PB4, PB5 outputs; PC4/PC5 pull-ups; idle sleep mode enabled (SE).
    dp.PORTB
        .ddrb()
        .modify(|r, w| unsafe { w.bits(r.bits() | pins::AWAKE | pins::RUN_LED) });
    dp.PORTC
        .portc()
        .modify(|r, w| unsafe { w.bits(r.bits() | pins::TWI_PINS) });
    dp.CPU.smcr().write(|w| unsafe { w.bits(1) });
    twi::init(&dp.TWI);
    usart::init(&dp.USART0);
    encoder::init(&dp.EXINT, &dp.PORTD);
    tick::init(&dp.TC0);
    // SAFETY: every interrupt's shared state is behind a Mutex.
    unsafe { avr_device::interrupt::enable() };
    // Built here, in main's frame, so that the loop's frame does not hold
    // the construction's temporaries as well.
    let mut controller = control::build();
    run(&dp, by_watchdog, &mut controller)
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
    #[cfg(not(feature = "test-stand-in"))]
    let (mut estimator, drives) = (estimate::build(), actuation::Drives::build());
    #[cfg(feature = "test-stand-in")]
    let mut estimator = stand_in::Estimator::new(encoder::count());
    // Whole encoder turns moved out of the count (see below).
    #[cfg(feature = "test-stand-in")]
    let mut turns = 0i16;
    // β* told to the servo last period (the estimator's servo model input).
    #[cfg(not(feature = "test-stand-in"))]
    let mut servo_angle = 0.0f32;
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
        pin(dp, pins::AWAKE, true);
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
        #[cfg(feature = "test-stand-in")]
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
            #[cfg(not(feature = "test-stand-in"))]
            {
                let e = estimate::update(&mut estimator, &r, count, servo_angle);
                report.state = e.x;
                if !e.ready() {
                    seen |= faults::ESTIMATE_NOT_READY;
                }
            }
            #[cfg(feature = "test-stand-in")]
            {
                report.state = estimator.update(&r, count);
            }
        } else {
            // No burst: the bus fault above holds the outputs off.
            #[cfg(feature = "test-stand-in")]
            estimator.skip(count);
        }

        let (mut mode, mut bits, entering) = supervisor.period(seen);
        // The LED before the update: the simulation takes its edge as the
        // loop's t = 0 (this period's sensor burst).
        pin(dp, pins::RUN_LED, mode == Mode::Running);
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
        pin(dp, pins::RUN_LED, mode == Mode::Running);
        if mode == Mode::Running {
            #[cfg(not(feature = "test-stand-in"))]
            let (half_us, duty) = {
                let o = drives.command(&report.state, report.torque, report.estimate[0]);
                servo_angle = o.servo_angle;
                (o.servo_half_us, o.motor_duty)
            };
            #[cfg(feature = "test-stand-in")]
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
            #[cfg(not(feature = "test-stand-in"))]
            {
                servo_angle = 0.0;
            }
        }

        #[cfg(feature = "test-stand-in")]
        let x5 = report.state[4];
        #[cfg(feature = "test-stand-in")]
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
        #[cfg(feature = "test-stand-in")]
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
        pin(dp, pins::AWAKE, false);
    }
}
