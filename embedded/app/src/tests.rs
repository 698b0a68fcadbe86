//! The application against a fake board: an MPU6050 at rest (noisy words,
//! or failing on demand), an encoder, the outputs recorded, the link's
//! bytes both ways, a clock.

use super::*;
use spherebot_link::board::MPU6050_ADDRESS;
use spherebot_link::{Boot, Command, Decoder, Message, Uplink, UPLINK_FRAME_MAX};
use std::collections::VecDeque;
use std::vec::Vec;

/// The fake board.
struct Fake {
    /// The IMU answers (false: every transfer is not acknowledged).
    imu_present: bool,
    /// The burst repeats the same words (a frozen sensor).
    frozen: bool,
    /// The box's tilt the accelerometer sees, rad (about the sensor's x).
    tilt: f32,
    rng: u32,
    register: u8,
    count: i32,
    servo: u16,
    duty: i16,
    rx: VecDeque<u8>,
    tx: Vec<u8>,
    us: u32,
    led: bool,
}

impl Fake {
    fn new() -> Self {
        Self {
            imu_present: true,
            frozen: false,
            tilt: 0.0,
            rng: 12345,
            register: 0,
            count: 0,
            servo: 0,
            duty: 99,
            rx: VecDeque::new(),
            tx: Vec::new(),
            us: 0,
            led: false,
        }
    }
    /// Noise of ±4 LSB (xorshift).
    fn noise(&mut self) -> i16 {
        self.rng ^= self.rng << 13;
        self.rng ^= self.rng >> 17;
        self.rng ^= self.rng << 5;
        (self.rng % 9) as i16 - 4
    }
    fn send(&mut self, c: Command) {
        let mut b = [0u8; 32];
        let n = c.encode(&mut b).unwrap();
        self.rx.extend(&b[..n]);
    }
}

impl Board for Fake {
    const ID: spherebot_link::boot::BoardId = spherebot_link::boot::BoardId::Nano33Ble;

    fn i2c_write(&mut self, address: u8, bytes: &[u8]) -> Result<(), BusError> {
        if !self.imu_present || address != MPU6050_ADDRESS {
            return Err(BusError);
        }
        self.register = bytes[0];
        Ok(())
    }
    fn i2c_read(&mut self, address: u8, register: u8, buf: &mut [u8]) -> Result<(), BusError> {
        if !self.imu_present || address != MPU6050_ADDRESS {
            return Err(BusError);
        }
        if register == mpu6050::WHO_AM_I {
            buf[0] = 0x68;
            return Ok(());
        }
        assert_eq!((register, buf.len()), (mpu6050::ACCEL_XOUT_H, 14));
        let g = 16384.0;
        let (s, c) = (libm_sin(self.tilt), libm_cos(self.tilt));
        let mut words = [0.0, g * s, g * c, 0.0, 0.0, 0.0, 0.0].map(|w: f32| w as i16);
        if !self.frozen {
            for w in words.iter_mut() {
                *w += self.noise();
            }
        }
        for (i, w) in words.iter().enumerate() {
            buf[2 * i..2 * i + 2].copy_from_slice(&w.to_be_bytes());
        }
        Ok(())
    }
    fn encoder_count(&mut self) -> i32 {
        self.count
    }
    fn set_servo_half_us(&mut self, half_us: u16) {
        self.servo = half_us;
    }
    fn set_motor_duty(&mut self, duty: i16) {
        self.duty = duty;
    }
    fn read_byte(&mut self) -> Option<u8> {
        self.rx.pop_front()
    }
    fn write(&mut self, bytes: &[u8]) -> bool {
        self.tx.extend_from_slice(bytes);
        true
    }
    fn micros(&mut self) -> u32 {
        self.us = self.us.wrapping_add(100);
        self.us
    }
    fn run_led(&mut self, on: bool) {
        self.led = on;
    }
}

fn libm_sin(x: f32) -> f32 {
    (x as f64).sin() as f32
}
fn libm_cos(x: f32) -> f32 {
    (x as f64).cos() as f32
}

/// Runs `n` periods with a heartbeat every `beat` periods (0: none);
/// returns every frame sent.
fn run_uplink(app: &mut App, b: &mut Fake, n: usize, beat: usize) -> Vec<Uplink> {
    let mut d = Decoder::<Uplink, UPLINK_FRAME_MAX>::new();
    let mut out = Vec::new();
    for k in 0..n {
        if beat > 0 && k % beat == 0 {
            b.send(Command::Heartbeat);
        }
        app.period(b);
        app.end_period(b, false);
        for byte in b.tx.drain(..) {
            d.push(byte);
            while let Some(m) = d.next_message() {
                out.push(m);
            }
        }
    }
    assert_eq!(d.stats().malformed + d.stats().crc_errors, 0);
    out
}

/// Runs `n` periods with a heartbeat every `beat` periods (0: none);
/// returns every telemetry frame sent.
fn run(app: &mut App, b: &mut Fake, n: usize, beat: usize) -> Vec<Telemetry> {
    run_uplink(app, b, n, beat)
        .into_iter()
        .filter_map(|m| match m {
            Uplink::Telemetry(t) => Some(t),
            Uplink::Boot(_) | Uplink::Calibration(_) => None,
        })
        .collect()
}

/// The calibration report comes once, behind the telemetry of the period
/// whose estimate became ready (not a boot frame's period), with the box's
/// tilt at rest and the gyro's bias (the fake's noise is zero-mean).
#[test]
fn calibration_report_once_when_ready() {
    let mut app = App::new(false);
    let mut b = Fake::new();
    b.tilt = 0.2;
    let frames = run_uplink(&mut app, &mut b, 400, 10);
    let mut reports = Vec::new();
    for (k, m) in frames.iter().enumerate() {
        if let Uplink::Calibration(c) = m {
            let Uplink::Telemetry(t) = frames[k - 1] else {
                panic!("a calibration report not behind a telemetry frame");
            };
            reports.push((t, *c));
        }
    }
    assert_eq!(reports.len(), 1, "{reports:?}");
    let (t, c) = reports[0];
    assert_eq!(t.faults & faults::ESTIMATE_NOT_READY, 0, "{t:?}");
    // 100 samples (1 s at 100 Hz): periods 0..=99.
    assert!(t.period >= 99 && t.period < 110, "period {}", t.period);
    assert_ne!(t.period % 100, 0);
    // The fake tilts the box about the sensor's x: a lean (x1, λ) of 0.2 rad.
    assert!((c.lean.abs() - 0.2).abs() < 2e-3, "{c:?}");
    assert!(c.pitch.abs() < 2e-3, "{c:?}");
    // ±4 LSB uniform noise averaged over 100 samples: a mean within
    // 4·GYRO_PER_LSB/√100·3 of zero (and the wire's 1e-4 rad/s).
    for v in c.gyro_bias {
        assert!(v.abs() <= 3.0 * 4.0 * GYRO_PER_LSB / 10.0 + 1e-4, "{c:?}");
    }
    assert_eq!(c.restarts, 0);
}

/// The boot frame comes after a reset and once a second, behind that
/// period's telemetry, and says what the identity line in flash says.
#[test]
fn boot_frame_after_reset_and_every_second() {
    use spherebot_link::boot::ResetCause;
    for (watchdog, cause) in [(false, ResetCause::PowerOn), (true, ResetCause::Watchdog)] {
        let mut app = App::new(watchdog);
        let mut b = Fake::new();
        let frames = run_uplink(&mut app, &mut b, 250, 10);
        let boots: Vec<(usize, Boot)> = frames
            .iter()
            .enumerate()
            .filter_map(|(k, m)| match m {
                Uplink::Boot(boot) => Some((k, *boot)),
                Uplink::Telemetry(_) | Uplink::Calibration(_) => None,
            })
            .collect();
        let periods: Vec<u32> = boots.iter().map(|(_, boot)| boot.period).collect();
        assert_eq!(periods, [0, 100, 200]);
        for (k, boot) in &boots {
            // Right behind the telemetry frame of its own period.
            match frames[k - 1] {
                Uplink::Telemetry(t) => assert_eq!(t.period, boot.period),
                _ => panic!("a boot frame not behind a telemetry frame"),
            }
            assert_eq!(boot.reset, cause);
            assert!(boot.compatible().is_ok());
        }
        let flash = identity::line(<Fake as Board>::ID);
        let end = flash.iter().position(|&c| c == 0).unwrap();
        assert_eq!(
            format!("{}", boots[0].1),
            std::str::from_utf8(&flash[..end]).unwrap()
        );
    }
}

fn off(t: &Telemetry) -> bool {
    t.servo_half_us == NEUTRAL && t.motor_duty == 0
}

/// Calibrated (1 s of samples) and started: the loop closes.
fn running() -> (App, Fake) {
    let mut app = App::new(false);
    let mut b = Fake::new();
    b.tilt = 0.3;
    run(&mut app, &mut b, 110, 10);
    b.send(Command::Start);
    let t = run(&mut app, &mut b, 5, 2);
    assert_eq!(t.last().unwrap().mode, Mode::Running, "{:?}", t.last());
    (app, b)
}

/// Every period sends one frame; idle with the outputs off; the estimate
/// is not ready over the gyro calibration's first second and ready after.
#[test]
fn boots_idle_and_calibrates_in_one_second() {
    let mut app = App::new(false);
    let mut b = Fake::new();
    let t = run(&mut app, &mut b, 150, 10);
    assert_eq!(t.len(), 150);
    for (k, f) in t.iter().enumerate() {
        assert_eq!(f.period, k as u32);
        assert_eq!(f.mode, Mode::Idle);
        assert!(off(f), "{f:?}");
    }
    assert!(t[50].faults & faults::ESTIMATE_NOT_READY != 0);
    assert!(
        t[149].faults & faults::ESTIMATE_NOT_READY == 0,
        "{:?}",
        t[149]
    );
    assert_eq!(b.duty, 0);
    assert_eq!(b.servo, NEUTRAL);
}

/// Start before the calibration ends: failsafe (not ready) until it does,
/// then the loop closes from the pose with the ramp's setpoint at the
/// measured lean, and the servo and motor are driven.
#[test]
fn a_start_during_calibration_closes_the_loop_when_ready() {
    let mut app = App::new(false);
    let mut b = Fake::new();
    b.tilt = 0.3;
    b.send(Command::Start);
    let t = run(&mut app, &mut b, 130, 10);
    assert_eq!(t[10].mode, Mode::Failsafe);
    assert!(off(&t[10]));
    let first = t.iter().position(|f| f.mode == Mode::Running).unwrap();
    assert!((95..=110).contains(&first), "{first}");
    let f = &t[first];
    // The ramp starts at the pose: x1d = x̂1, θ̇d = x̂6.
    assert_eq!(f.setpoint.lean, f.state[0]);
    assert_eq!(f.setpoint.velocity, f.state[5]);
    assert!(t[first + 10].servo_half_us != NEUTRAL);
    assert!(t.last().unwrap().torque.iter().all(|v| v.is_finite()));
    assert!(b.led);
}

/// No command frame for more than the link timeout: failsafe, outputs
/// off, latched until the next Start, which closes the loop again.
#[test]
fn link_loss_fails_safe_until_the_next_start() {
    let (mut app, mut b) = running();
    let t = run(&mut app, &mut b, 60, 0);
    let last = t.last().unwrap();
    assert_eq!(last.mode, Mode::Failsafe);
    assert!(last.faults & faults::LINK_TIMEOUT != 0);
    assert!(off(last));
    assert!(!b.led);
    let t = run(&mut app, &mut b, 10, 5);
    assert!(
        t.last().unwrap().faults & faults::LINK_TIMEOUT != 0,
        "still latched"
    );
    b.send(Command::Start);
    let t = run(&mut app, &mut b, 3, 2);
    assert_eq!(t.last().unwrap().mode, Mode::Running);
}

/// The IMU stops acknowledging: IMU_BUS, failsafe, outputs off; it is
/// re-probed every period and the loop closes again when it answers.
#[test]
fn imu_nack_fails_safe_and_recovers() {
    let (mut app, mut b) = running();
    b.imu_present = false;
    let t = run(&mut app, &mut b, 5, 2);
    for f in &t {
        assert!(f.faults & faults::IMU_BUS != 0);
        assert_eq!(f.mode, Mode::Failsafe);
        assert!(off(f));
    }
    b.imu_present = true;
    let t = run(&mut app, &mut b, 3, 2);
    assert_eq!(t.last().unwrap().mode, Mode::Running);
}

/// Identical bursts five periods in a row: IMU_FROZEN, failsafe.
#[test]
fn a_frozen_imu_fails_safe() {
    let (mut app, mut b) = running();
    b.frozen = true;
    let t = run(&mut app, &mut b, 8, 2);
    let first = t
        .iter()
        .position(|f| f.faults & faults::IMU_FROZEN != 0)
        .unwrap();
    assert_eq!(first, FROZEN_PERIODS as usize);
    assert_eq!(t[first].mode, Mode::Failsafe);
    assert!(off(&t[first]));
}

/// A period that ends after the next tick: the next one reports OVERRUN
/// and keeps the outputs off; the count goes up.
#[test]
fn an_overrun_fails_safe_for_a_period() {
    let (mut app, mut b) = running();
    app.period(&mut b);
    app.end_period(&mut b, true);
    b.tx.clear();
    app.period(&mut b);
    let r = app.report();
    assert!(r.faults & faults::OVERRUN != 0);
    assert_eq!(r.mode, Mode::Failsafe);
    assert_eq!(r.overruns, 1);
    assert!(off(r));
    app.end_period(&mut b, false);
    let t = run(&mut app, &mut b, 2, 1);
    assert_eq!(t.last().unwrap().mode, Mode::Running);
}

/// Start and Setpoint in one burst: both taken; a NaN, infinite or 1e30
/// setpoint is refused with SETPOINT_REFUSED and never stored.
#[test]
fn setpoints_in_a_burst_are_kept_and_bad_ones_refused() {
    let mut app = App::new(false);
    let mut b = Fake::new();
    let good = Setpoint {
        velocity: 0.3,
        lean: 0.1,
    };
    b.send(Command::Start);
    b.send(Command::Setpoint(good));
    let t = run(&mut app, &mut b, 1, 0);
    assert_eq!(t[0].setpoint, good);
    for v in [f32::NAN, f32::INFINITY, 1e30] {
        b.send(Command::Setpoint(Setpoint {
            velocity: v,
            lean: 0.0,
        }));
        let t = run(&mut app, &mut b, 1, 0);
        assert!(t[0].faults & faults::SETPOINT_REFUSED != 0, "{v}");
        assert_eq!(t[0].setpoint, good, "{v}");
    }
}

/// A servo jog and a motor duty are applied while idle, refused while
/// running (BRINGUP_REFUSED, the controller's outputs kept).
#[test]
fn bringup_only_while_idle() {
    let mut app = App::new(false);
    let mut b = Fake::new();
    b.send(Command::ServoJog { half_us: 3400 });
    b.send(Command::MotorDuty { duty: 20 });
    let t = run(&mut app, &mut b, 2, 0);
    assert_eq!((t[1].servo_half_us, t[1].motor_duty), (3400, 20));
    assert_eq!((b.servo, b.duty), (3400, 20));
    let (mut app, mut b) = running();
    b.send(Command::ServoJog { half_us: 3400 });
    let t = run(&mut app, &mut b, 1, 0);
    assert!(t[0].faults & faults::BRINGUP_REFUSED != 0);
    assert_eq!(t[0].mode, Mode::Running);
}

/// The servo's frame over the control period is [`SERVO_FRAME_PERIODS`];
/// one period in each frame runs the servo's inverse.
#[test]
fn one_servo_inverse_per_frame() {
    let frame = robot::parts().servo.frame_period;
    assert_eq!(
        (frame / robot::PERIOD).round() as u32,
        crate::SERVO_FRAME_PERIODS
    );
    let latched = (0..10).filter(|&p| crate::servo_latched(p)).count();
    assert_eq!(latched, 10 / crate::SERVO_FRAME_PERIODS as usize);
}
