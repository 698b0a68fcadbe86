//! The Nano firmware's images in the loop. Needs the images built first
//! (as `.ci/embedded` does; docs/FIRMWARE.md):
//! - the Nano image, the chain (`SPHEREBOT_NANO_ELF`, default
//!   embedded/target/firmware-nano.elf; linked for 64 KiB of flash and 8
//!   KiB of RAM: it does not fit the 328P): its estimate against the
//!   host's, its identity and its budgets;
//! - the test image, the stand-ins (feature `test-stand-in`,
//!   `SPHEREBOT_TEST_STAND_IN_ELF`, default
//!   embedded/target/test/firmware-nano-test-stand-in.elf), and the same
//!   with `test-hang` (`SPHEREBOT_TEST_HANG_ELF`,
//!   embedded/target/test/firmware-nano-test-stand-in-hang.elf): the
//!   SITL's machinery (the emulator's timing, the plant's coupling and the
//!   host agreement it gives, the link, the failsafes, the watchdog and the
//!   panic handler of the board layer). The stand-ins are the host's
//!   `[sensor]` model and `[actuator]` in the image's place, so these runs
//!   test the bench and the board layer, never that an image a builder
//!   can flash balances a robot (the default image's SITL, embedded/sitl-nrf,
//!   does that).

/// The Nano image's constants (spherebot-app's, both boards'), checked here
/// on the host.
#[path = "../../app/src/robot.rs"]
#[allow(dead_code)]
mod robot;

use spherebot_link::{faults, Mode};
use spherebot_sim::plant_spec::PlantKind;
use spherebot_sim::runner::run_scenario;
use spherebot_sim::scenario::Scenario;
use spherebot_sim::sink::NoRows;
use spherebot_sitl::bench::{run, Run, Script, PERIOD_CYCLES};
use spherebot_sitl::image::Image;
use std::path::PathBuf;
use std::sync::OnceLock;

fn elf(var: &str, default: &str) -> PathBuf {
    let path = std::env::var_os(var)
        .map(PathBuf::from)
        .unwrap_or_else(|| PathBuf::from(env!("CARGO_MANIFEST_DIR")).join(default));
    assert!(
        path.is_file(),
        "{} missing: build it first (bash .ci/embedded), or set {var}",
        path.display()
    );
    path
}

/// The test image (stand-ins; tests only).
fn test_image() -> PathBuf {
    elf(
        "SPHEREBOT_TEST_STAND_IN_ELF",
        "../target/test/firmware-nano-test-stand-in.elf",
    )
}

/// The test image with `test-hang`.
fn hang_image() -> PathBuf {
    elf(
        "SPHEREBOT_TEST_HANG_ELF",
        "../target/test/firmware-nano-test-stand-in-hang.elf",
    )
}

fn scenario() -> Scenario {
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("scenarios/section4-firmware.toml");
    Scenario::from_file(&path).unwrap()
}

/// [`short`] on the decoupled and on the 3D plant.
fn both_plants(duration: f64) -> [Scenario; 2] {
    let mut three_d = short(duration);
    three_d.plant.kind = PlantKind::ThreeD;
    [short(duration), three_d]
}

fn short(duration: f64) -> Scenario {
    let mut s = scenario();
    s.duration = duration;
    s
}

/// The 20 s section-4 run, shared by the tests that read it.
fn section4() -> &'static Run {
    static RUN: OnceLock<Run> = OnceLock::new();
    RUN.get_or_init(|| {
        let wall = std::time::Instant::now();
        let r = run(&test_image(), &scenario(), Script::default()).unwrap();
        let wall = wall.elapsed().as_secs_f64();
        eprintln!(
            "sitl: 20 s of section 4 with the firmware in the loop in {wall:.1} s wall ({:.1}x real time, {:.0} Mcycles/s)",
            r.cycles as f64 / 16e6 / wall,
            r.cycles as f64 / wall / 1e6
        );
        r
    })
}

/// Telemetry frames while the plant ran, with their plant times.
fn frames(r: &Run) -> impl Iterator<Item = (f64, &spherebot_link::Telemetry)> {
    r.telemetry
        .iter()
        .filter(|f| f.t >= 0.0)
        .map(|f| (f.t, &f.frame))
}

#[test]
fn boots_identifies_the_sensor_and_configures_it() {
    let r = section4();
    assert!(r.identity_reads >= 1);
    // PWR_MGMT_1 = 1 (awake, X-gyro clock), GYRO_CONFIG = 0x08 (±500 °/s:
    // the test image's stand-in rate words).
    assert!(r.mpu_writes.contains(&(0x6B, 0x01)), "{:?}", r.mpu_writes);
    assert!(r.mpu_writes.contains(&(0x1B, 0x08)), "{:?}", r.mpu_writes);
    let first = &r.telemetry[0].frame;
    assert_eq!(first.mode, Mode::Idle);
    assert_eq!(first.faults & faults::FAILSAFE, 0, "0x{:04X}", first.faults);
    assert!(r.resets.is_empty());
}

/// 100 Hz for 20 s: every period starts 160 000 cycles after the last (±
/// the interrupt latency), none overran, every telemetry frame arrived.
#[test]
fn keeps_100_hz_for_20_s_without_a_missed_tick() {
    let r = section4();
    let starts: Vec<u64> = r.awake.iter().map(|a| a.start).collect();
    assert!(starts.len() >= 2000, "{} periods", starts.len());
    for w in starts.windows(2) {
        let d = w[1] - w[0];
        assert!(
            d.abs_diff(PERIOD_CYCLES) < 400,
            "period of {d} cycles at cycle {}",
            w[0]
        );
    }
    let last = &r.telemetry.last().unwrap().frame;
    assert_eq!(last.overruns, 0);
    for w in r.telemetry.windows(2) {
        assert_eq!(w[1].frame.period, w[0].frame.period + 1, "telemetry gap");
    }
    let worst = r.awake.iter().map(|a| a.cycles).max().unwrap();
    assert!(worst < PERIOD_CYCLES, "awake {worst} cycles");
    assert_eq!(r.link_errors, 0);
}

/// The SITL's loop with the test image: section 4's bounds
/// (docs/REPRODUCTION.md, as crates/spherebot-sim/tests/closed_loop.rs
/// pins them for the host), |x1(20 s)| ≤ 5e-3 rad, max |x6 − θ̇d| after 6
/// s ≤ 0.5 rad/s, through simavr, the virtual MPU6050 and the PWM
/// registers. The stand-ins make this a test of the bench and of the AVR
/// board layer's timing, not of an image a builder flashes (the default
/// image's bounds are embedded/sitl-nrf's tests).
#[test]
fn the_test_image_closes_the_loop_within_the_section_4_bounds() {
    let m = &section4().metrics;
    assert_eq!(m.diverged, spherebot_sim::metrics::DivergedField::No(false));
    assert!(m.x1_final.abs() <= 5e-3, "x1(20) = {}", m.x1_final);
    let e6 = m.max_abs_e6_after_6s.unwrap();
    assert!(e6 <= 0.5, "max |e6| after 6 s = {e6}");
    assert_eq!(m.faults, 0);
    for (t, f) in frames(section4()) {
        assert_eq!(f.mode, Mode::Running, "t = {t}: 0x{:04X}", f.faults);
    }
}

/// The test image's metrics against the host's f32 UESMC on the same
/// scenario (same rate, the image's measured computation delay, the same
/// sensor model, which the stand-ins pass through): a check that the
/// SITL's loop is the host's loop with an image in it. What differs, and
/// so what the tolerances cover:
/// - x6: the firmware takes it from the encoder, as the count's change over
///   one period (the mean rate over the last 10 ms, in steps of 0.038 rad/s),
///   the host from the sensor model; this is the largest term, and it acts
///   on Σ_Y after the friction ramps (e6 after 6 s, τy's variation);
/// - the torques are PWM steps (τx 0.008 N·m, τy 0.01 N·m);
/// - x5 in encoder counts (3.8e-4 rad), the sampling instants jitter by up
///   to ~0.01 ms, the noise draws are shifted by one sample, avr-libc's
///   float routines are not IEEE-exact in the last bit.
///
/// Measured: the integrals and extremes agree to 0.9 % (Σ_X and whole-run)
/// and 3.1 % (Σ_Y after 6 s, τy's variation). Tolerances: 2 % for the
/// balance and whole-run integrals, 8 % for Σ_Y after 6 s and τ's variation. x1(20 s) is one sample of a loop
/// driven by the sensor noise (±1e-3 rad here): both meet the bound, and
/// they may differ by half of it, 2.5e-3 rad. Ξ̂ metrics are not
/// compared: the SITL logs Ξ̂ from telemetry, one UART frame late.
#[test]
fn the_test_image_agrees_with_the_host_simulation() {
    let s = scenario();
    let host = run_scenario::<f32>(&s, &mut NoRows).unwrap().metrics;
    let fw = &section4().metrics;
    let close = |name: &str, a: f64, b: f64, rel: f64| {
        assert!(
            (a - b).abs() <= rel * b.abs(),
            "{name}: firmware {a}, host {b} (tolerance {rel})"
        );
    };
    close("iae_x1", fw.iae_x1, host.iae_x1, 0.02);
    close("x1_min", fw.x1_min, host.x1_min, 0.02);
    close("iae_e6", fw.iae_e6, host.iae_e6, 0.02);
    close("iae_x3_err", fw.iae_x3_err, host.iae_x3_err, 0.02);
    close(
        "settle_x1",
        fw.settle_x1.unwrap(),
        host.settle_x1.unwrap(),
        0.02,
    );
    close("max_abs_tau_x", fw.max_abs_tau_x, host.max_abs_tau_x, 0.02);
    close("max_abs_tau_y", fw.max_abs_tau_y, host.max_abs_tau_y, 0.02);
    close(
        "iae_e6_after_6s",
        fw.iae_e6_after_6s.unwrap(),
        host.iae_e6_after_6s.unwrap(),
        0.08,
    );
    close(
        "max_abs_e6_after_6s",
        fw.max_abs_e6_after_6s.unwrap(),
        host.max_abs_e6_after_6s.unwrap(),
        0.08,
    );
    close("iae_x7_err", fw.iae_x7_err, host.iae_x7_err, 0.08);
    close("tv_tau_x", fw.tv_tau_x, host.tv_tau_x, 0.08);
    close("tv_tau_y", fw.tv_tau_y, host.tv_tau_y, 0.08);
    assert!(
        (fw.x1_final - host.x1_final).abs() <= 1e-3,
        "{} {}",
        fw.x1_final,
        host.x1_final
    );
    // The scenario's delay is the firmware's, to the step.
    let mut d = section4().delays.clone();
    d.sort_unstable();
    let median = d[d.len() / 2] as f64 / 16e6;
    assert!(
        (median - s.controller.computation_delay).abs() <= s.step,
        "measured delay {median} s; update computation_delay in scenarios/section4-firmware.toml"
    );
}

/// The test image fits the chip as it is, so that the machinery's tests
/// run on simavr's 328P unchanged (its 2 KiB of RAM, the stack's real
/// top): flash ≤ 30 KiB (2 KiB left for a bootloader); static RAM + the
/// deepest stack ≤ 1 792 B, so 256 B of the 2 048 were never touched.
#[test]
fn the_test_image_fits_the_chip_with_margin() {
    let image = Image::read(&test_image()).unwrap();
    let stack = image.stack_used(&section4().ram);
    eprintln!(
        "firmware: test image: flash {} B, static RAM {} B, deepest stack {stack} B",
        image.flash(),
        image.static_ram()
    );
    assert!(image.flash() <= 30 * 1024, "flash {} B", image.flash());
    assert!(stack > 100, "stack {stack} B: was the RAM painted?");
    let ram = image.static_ram() + stack as u64;
    assert!(
        ram <= 1792,
        "RAM {ram} B: static {} + stack {stack}",
        image.static_ram()
    );
}

/// The sensor stops answering at 1 s: within one period the motor is off
/// and the servo neutral, the bus fault is reported; when it answers again
/// at 1.5 s the loop closes again. Its data freeze over [2.2, 2.32) s: the
/// fifth identical burst fails safe, and the loop closes again after.
#[test]
fn a_nacking_or_frozen_sensor_fails_safe_and_recovers() {
    // The decoupled plant only: on the 3D plant the test image's
    // robot, its outputs off for the 0.5 s NACK, diverges at 1.79 s (the
    // balance pendulum past π/2), before the freeze.
    nacking_or_frozen(&short(3.5));
}

fn nacking_or_frozen(s: &Scenario) {
    let script = Script {
        nack: Some((1.0, 1.5)),
        frozen: Some((2.2, 2.32)),
        ..Script::default()
    };
    let r = run(&test_image(), s, script).unwrap();
    assert_eq!(r.rows[0].pose.is_some(), s.plant.kind == PlantKind::ThreeD);
    let off = r
        .safe_changes
        .iter()
        .find(|(t, safe)| *t >= 1.0 && *safe)
        .expect("outputs never went off");
    assert!(
        off.0 - 1.0 <= 0.0101,
        "outputs off {} s after the NACK",
        off.0 - 1.0
    );
    let faulted: Vec<_> = frames(&r)
        .filter(|(t, _)| (1.05..1.5).contains(t))
        .collect();
    assert!(!faulted.is_empty());
    for (t, f) in &faulted {
        assert_eq!(f.mode, Mode::Failsafe, "t = {t}");
        assert_ne!(f.faults & faults::IMU_BUS, 0, "t = {t}");
        assert_eq!((f.motor_duty, f.servo_half_us), (0, 3000));
    }
    let back = r
        .safe_changes
        .iter()
        .find(|(t, safe)| *t >= 1.5 && !*safe)
        .expect("outputs never came back");
    assert!(
        back.0 - 1.5 <= 0.03,
        "back {} s after the sensor",
        back.0 - 1.5
    );
    for (t, f) in frames(&r).filter(|(t, _)| (1.6..2.2).contains(t) || *t > 2.45) {
        assert_eq!(f.mode, Mode::Running, "t = {t}: 0x{:04X}", f.faults);
    }
    // Frozen: the burst at ~2.2 s is the last fresh one; five more repeat it.
    let frozen = r
        .safe_changes
        .iter()
        .find(|(t, safe)| *t >= 2.2 && *safe)
        .expect("outputs never went off for the frozen sensor");
    assert!((2.24..=2.27).contains(&frozen.0), "off at {} s", frozen.0);
    assert!(
        frames(&r).any(|(t, f)| (2.25..2.35).contains(&t) && f.faults & faults::IMU_FROZEN != 0)
    );
    assert!(r.diverged.is_none(), "{:?}", r.diverged);
}

/// The PC goes silent at 1 s (its last heartbeat at most 0.1 s before): the
/// firmware fails safe within the 0.5 s link timeout and two periods, and
/// stays there (latched until a new Start); on either plant.
#[test]
fn a_silent_link_fails_safe_on_either_plant() {
    for s in &both_plants(2.5) {
        silent_link(s);
    }
}

fn silent_link(s: &Scenario) {
    let script = Script {
        link_silent_from: Some(1.0),
        ..Script::default()
    };
    let r = run(&test_image(), s, script).unwrap();
    assert_eq!(r.rows[0].pose.is_some(), s.plant.kind == PlantKind::ThreeD);
    let off = r
        .safe_changes
        .iter()
        .find(|(t, safe)| *t >= 1.0 && *safe)
        .expect("outputs never went off");
    assert!((1.4..=1.52).contains(&off.0), "outputs off at {} s", off.0);
    let late: Vec<_> = frames(&r).filter(|(t, _)| *t > off.0 + 0.02).collect();
    assert!(!late.is_empty());
    for (t, f) in late {
        assert_eq!(f.mode, Mode::Failsafe, "t = {t}");
        assert_ne!(f.faults & faults::LINK_TIMEOUT, 0, "t = {t}");
    }
}

/// A hang (the test-hang image stops feeding the watchdog on command at
/// 1 s): the watchdog resets the chip within its 64 ms, the firmware comes
/// back reporting the reset, and closes the loop again after Start; on the
/// decoupled and on the 3D plant (whose rows carry the pose). The 3D run
/// ends at 1.6 s, 0.3 s after the loop is running again: the test image's
/// stand-ins do not balance the 3D plant for long (unfaulted, its ζ passes
/// −π/2 at 2.68 s of section 4), so running beyond that would test them,
/// not the watchdog's recovery.
#[test]
fn the_watchdog_recovers_a_hang_on_either_plant() {
    let hang = hang_image();
    let [decoupled, _] = both_plants(3.0);
    let [_, three_d] = both_plants(1.6);
    for s in &[decoupled, three_d] {
        recovers_a_hang(&hang, s);
    }
}

fn recovers_a_hang(hang: &std::path::Path, s: &Scenario) {
    let script = Script {
        hang_at: Some(1.0),
        ..Script::default()
    };
    let r = run(hang, s, script).unwrap();
    assert_eq!(r.rows[0].pose.is_some(), s.plant.kind == PlantKind::ThreeD);
    assert_eq!(r.resets.len(), 1, "resets: {:?}", r.resets);
    let reset_t = (r.resets[0] as f64 - r.start_cycle as f64) / 16e6;
    assert!(
        (1.0..1.0 + 0.064 + 0.02).contains(&reset_t),
        "reset at {reset_t} s"
    );
    let after: Vec<_> = r
        .telemetry
        .iter()
        .filter(|f| f.cycle > r.resets[0])
        .collect();
    assert!(after[0].frame.period < 5, "the period count restarts");
    assert!(after
        .iter()
        .any(|f| f.frame.faults & faults::WATCHDOG_RESET != 0));
    let running_again = after
        .iter()
        .find(|f| f.frame.mode == Mode::Running)
        .expect("never closed the loop again");
    assert!(
        running_again.t - reset_t < 0.2,
        "running again {} s after the reset",
        running_again.t - reset_t
    );
    assert!(r.diverged.is_none());
    for (t, f) in frames(&r).filter(|(t, _)| *t > reset_t + 0.3) {
        assert_eq!(f.mode, Mode::Running, "t = {t}");
    }
}

/// A panic (the test-hang image panics on command at 1 s): the panic
/// handler turns the outputs off at once, as the PWM registers show (motor
/// PWM disconnected, servo at neutral), they stay off, and the watchdog,
/// no longer fed, resets the chip within its 64 ms; on the decoupled and
/// on the 3D plant (whose rows carry the pose).
#[test]
fn the_panic_handler_turns_the_outputs_off_on_either_plant() {
    let image = hang_image();
    for s in &both_plants(1.5) {
        panics_safely(&image, s);
    }
}

fn panics_safely(image: &std::path::Path, s: &Scenario) {
    let script = Script {
        panic_at: Some(1.0),
        ..Script::default()
    };
    let r = run(image, s, script).unwrap();
    assert_eq!(r.rows[0].pose.is_some(), s.plant.kind == PlantKind::ThreeD);
    assert_eq!(r.resets.len(), 1, "resets: {:?}", r.resets);
    let reset_t = (r.resets[0] as f64 - r.start_cycle as f64) / 16e6;
    // Running (outputs on) until the command; off within one period of it.
    let off = r
        .safe_changes
        .iter()
        .find(|(t, safe)| *t >= 0.99 && *safe)
        .expect("the outputs never went off");
    assert!(
        (1.0..1.0 + 0.01 + 0.002).contains(&off.0),
        "off at {} s",
        off.0
    );
    assert!(
        r.safe_changes
            .iter()
            .all(|(t, safe)| *t < 0.99 || *t > reset_t || *safe),
        "on again before the reset: {:?}",
        r.safe_changes
    );
    assert!(
        (off.0..off.0 + 0.064 + 0.005).contains(&reset_t),
        "reset at {reset_t} s, outputs off at {} s",
        off.0
    );
    // No frame between the panic and the reset: the loop is gone.
    assert!(!r
        .telemetry
        .iter()
        .any(|f| f.t > off.0 + 0.011 && f.cycle < r.resets[0]));
}

/// The Nano image (the chain).
fn nano_image() -> PathBuf {
    elf("SPHEREBOT_NANO_ELF", "../target/firmware-nano.elf")
}

/// The Nano image's constants pass the core's validation (the image
/// carries none) and are the SITL scenario's `[hardware]` and
/// `[estimation]`, so that the plant's models are the parts the firmware
/// inverts.
#[test]
fn the_nano_image_constants_are_valid_and_the_scenarios() {
    use spherebot_core::motor_drive::MotorDrive;
    use spherebot_core::servo_drive::ServoDrive;
    use spherebot_core::state_estimate::StateEstimator;
    use spherebot_core::RobotParams;
    let hw = robot::parts();
    let config = robot::estimator(&hw);
    StateEstimator::new(config).unwrap();
    MotorDrive::new(&hw).unwrap();
    ServoDrive::new(&hw, &RobotParams::<f32>::SECTION4, robot::PERIOD).unwrap();
    let s = estimation_scenario(1.0);
    let scenario_hw = s.onboard.hardware.unwrap();
    assert_eq!(scenario_hw.cast::<f32>(), hw);
    let e = s.onboard.estimation.unwrap();
    assert_eq!(
        e.attitude_time_constant as f32,
        config.attitude.time_constant
    );
    assert_eq!(
        e.rate_time_constant as f32,
        config.encoder.rate_time_constant
    );
    assert_eq!(e.servo_time_constant as f32, config.servo.time_constant);
    assert_eq!(s.robot.gravity as f32, robot::GRAVITY);
    assert_eq!(s.control_period as f32, robot::PERIOD);
}

/// The Nano image's scenario (scenarios/switch-on-nano.toml), with the
/// robot held still upright, its servo centred (β = 0: x3 = 0 at zero
/// tilt) and pitched as scenarios/hardware-section-5.toml's, as the
/// firmware's servo is before the loop closes.
fn estimation_scenario(duration: f64) -> Scenario {
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("scenarios/switch-on-nano.toml");
    let mut s = Scenario::from_file(&path).unwrap();
    s.initial = [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.078, 0.0];
    s.duration = duration;
    s
}

/// The estimation chain end to end: the IMU model's words through the
/// virtual MPU6050, the TWI bus, the firmware's core estimator (avr-libc
/// f32) and the telemetry give, frame for frame, what spherebot-core's
/// estimator computes on the host from the same words (to 1e-6: the two
/// f32 maths may round differently; measured 2e-8), and the calibrated attitude is the still
/// pose's to within the accelerometer bias the model keeps (2 mg: 2 mrad).
/// Prints the image's budgets and checks that they do not fit the chip,
/// as docs/FIRMWARE.md says: more flash than Optiboot leaves (32 256 B) and
/// a running period awake longer than the period.
#[test]
fn the_nano_image_estimates_what_the_core_does_and_does_not_fit_the_328p() {
    use spherebot_core::attitude::Mpu6050;
    use spherebot_core::state_estimate::StateEstimator;
    use spherebot_sim::imu::Imu;
    let elf = nano_image();
    let s = estimation_scenario(0.3);
    let r = run(&elf, &s, Script::default()).unwrap();
    let e = s.onboard.estimation.unwrap();
    let mut imu = Imu::new(e.imu, s.robot.gravity, s.robot.shell_radius);
    let scale = Mpu6050::<f32>::default_ranges(robot::GRAVITY);
    let mut host = StateEstimator::new(robot::estimator(&robot::parts())).unwrap();
    // Held still up to and with the period that closes the loop (its burst
    // came before the run LED, so from the still pose).
    let first_running = r
        .telemetry
        .iter()
        .position(|f| f.frame.mode == Mode::Running)
        .expect("never closed the loop");
    let held = &r.telemetry[..=first_running];
    let calibration = usize::from(
        robot::estimator(&robot::parts())
            .attitude
            .calibration_samples,
    );
    assert_eq!(held.len(), calibration, "frames until the loop closed");
    let mut worst = 0f32;
    for (k, f) in held.iter().enumerate() {
        let raw = imu.read(&s.initial, &[0.0; 8]);
        let h = host.update(&scale.reading(&raw), 0, 0.0);
        let ready = f.frame.faults & faults::ESTIMATE_NOT_READY == 0;
        assert_eq!(ready, h.ready(), "frame {k}");
        for i in 0..8 {
            worst = worst.max((f.frame.state[i] - h.x[i]).abs());
        }
    }
    assert!(worst < 1e-6, "firmware vs host estimate: {worst}");
    // Ready after the calibration, and the pose is the held one.
    let last = &held.last().unwrap().frame;
    assert_eq!(last.faults & faults::ESTIMATE_NOT_READY, 0);
    // γ_b = x7 at λ = 0, β = 0. The model's accelerometer bias b tilts the
    // accelerometer's angles: λ̂ = −b_y/g (so ζ̂ = β − λ̂ = +b_y/g) and
    // γ̂_b = γ_b + b_x·cos γ_b/g, to first order; the noise left after
    // averaging 100 samples is σ/(g·10) = 2.6e-4 rad (3σ allowed).
    let g = s.robot.gravity;
    let pitch = s.initial[6];
    let [bx, by, _] = e.imu.accel_bias;
    let tol = 3.0 * e.imu.accel_noise / g / 10.0;
    let near = |i: usize, want: f64| {
        let got = f64::from(last.state[i]);
        assert!(
            (got - want).abs() < tol,
            "x{}: {got} vs {want} ± {tol}",
            i + 1
        );
    };
    near(0, -by / g);
    near(2, by / g);
    near(6, pitch + bx * pitch.cos() / g);
    assert_eq!(last.state[4], 0.0);
    let image = Image::read(&elf).unwrap();
    let running = r.awake.iter().rev().map(|a| a.cycles).max().unwrap();
    eprintln!(
        "sitl: Nano image: flash {} B, static RAM {} + deepest stack {} B = {} B, worst period awake {} cycles of {}, firmware vs host estimate max |Δ| {worst:.1e}",
        image.flash(),
        image.static_ram(),
        image.stack_used(&r.ram),
        image.static_ram() as usize + image.stack_used(&r.ram),
        running,
        PERIOD_CYCLES
    );
    assert!(
        image.flash() > 32_256,
        "flash {} B: it fits now",
        image.flash()
    );
    assert!(
        running > PERIOD_CYCLES,
        "awake {running} cycles: it keeps its period now"
    );
}

/// Long runs: the firmware moves whole encoder turns out of its count
/// (`Guarded::shift_position_origin` moves x5d with them), so the x5 its
/// controller sees stays within one turn, and reports the whole angle. In
/// 20 s of section 4 the shell turns 1.6 times: every running frame's x5 is
/// the plant's at that period's burst, across the shift at 2π (~12.6 s),
/// to one period of rolling at θ̇d plus two encoder counts (0.5 rad/s ·
/// 10 ms + 2·2π/16 384 = 5.8e-3 rad: the count is read after the burst);
/// a lost or doubled turn would be 2π off. The loop's bumplessness there is
/// the bounds' and the host agreement's tests.
#[test]
fn keeps_the_encoder_origin_within_a_turn_and_reports_the_whole_angle() {
    let r = section4();
    let step = 0.01;
    let tolerance = 0.5 * 0.01 + 2.0 * std::f64::consts::TAU / 16384.0;
    let (mut beyond, mut worst) = (0, 0f64);
    for f in r
        .telemetry
        .iter()
        .filter(|f| f.t >= 0.0 && f.frame.mode == Mode::Running)
    {
        let t = (f.burst as f64 - r.start_cycle as f64) / 16e6;
        let k = (t / step).round() as usize;
        let Some(row) = r.rows.get(k) else { continue };
        assert!((row.t - t).abs() < 1e-3, "row {} for a burst at {t}", row.t);
        let x5 = f64::from(f.frame.state[4]);
        assert!(
            (x5 - row.x[4]).abs() < tolerance,
            "t = {t}: x5 {x5} vs {}",
            row.x[4]
        );
        worst = worst.max((x5 - row.x[4]).abs());
        beyond += usize::from(x5 > std::f64::consts::TAU + 0.1);
    }
    assert!(beyond > 100, "{beyond} frames past the first turn");
    eprintln!("sitl: telemetry x5 against the plant's, max |Δ| {worst:.1e} rad over 1.6 turns");
}

/// Gains set mid-run, as `spherebot telemetry --send gain=k2=15` does: a
/// good one is acknowledged (GAIN_SET) in the period that applies it and a
/// bad one (k1 < 0, a gain index past the table) refused (GAIN_REFUSED),
/// each in exactly one frame, none a failsafe. The effect is checked by
/// replaying every frame's state and setpoint through the host's f32 UESMC
/// (the firmware's configuration), reset where the loop closes and given
/// the good gain at the frame that acknowledges it: its torques are the
/// firmware's to 2e-5 N·m (avr-libc's exp and sin against the host's libm,
/// 1 ulp, carried by the UE: ~1e-5 over a run in .ci/embedded's
/// comparison; a torque whose |S| < 1e-5 is left out, since there the sign
/// of k1·sgn S is rounding's, at most 1 % of them), while the replay without the gain departs from the
/// firmware after it by far more (and agrees before it). So the gain took
/// effect at that period's update, the UE's state kept (a fresh estimator
/// would not replay), and the refused ones changed nothing.
#[test]
fn a_gain_set_mid_run_takes_effect_and_a_bad_one_is_refused() {
    use spherebot_core::controller::{Controller, ControllerConfig, Measurement};
    use spherebot_core::{Gain, GainSet, RobotParams, Uesmc};
    let (set_at, k2) = (1.0, 15.0f32);
    let script = Script {
        gains: vec![
            (set_at, Gain::K2.index(), k2),
            (1.5, Gain::K1.index(), -1.0),
            (1.7, 200, 1.0),
        ],
        ..Script::default()
    };
    let r = run(&test_image(), &short(2.5), script).unwrap();
    let config = ControllerConfig {
        params: RobotParams::<f32>::SECTION4,
        gains: GainSet::<f32>::CORRECTED,
        period: robot::PERIOD,
        initial_estimate: [0.0; 2],
    }
    .validate()
    .unwrap();
    let mut tuned = Uesmc::from_validated(config);
    let mut untuned = Uesmc::from_validated(config);
    let (mut acks, mut refusals) = (Vec::new(), Vec::new());
    let mut running = false;
    let (mut worst, mut worst_before, mut departed) = (0f32, 0f32, 0f32);
    let (mut compared, mut on_the_surface) = (0usize, 0usize);
    for f in &r.telemetry {
        let frame = &f.frame;
        if frame.faults & faults::GAIN_SET != 0 {
            acks.push(f.t);
            tuned.set_gain(Gain::K2, k2).unwrap();
        }
        if frame.faults & faults::GAIN_REFUSED != 0 {
            refusals.push(f.t);
        }
        let was_running = running;
        running = frame.mode == Mode::Running;
        if !running {
            continue;
        }
        if !was_running {
            tuned.reset();
            untuned.reset();
        }
        let m = Measurement {
            t: frame.period as f32 * robot::PERIOD,
            x: frame.state,
        };
        let want = tuned.update(&m, &frame.setpoint);
        let other = untuned.update(&m, &frame.setpoint);
        assert!(!want.diagnostics.faults.held(), "t = {}", f.t);
        for i in 0..2 {
            compared += 1;
            // Sx within rounding of 0: sgn Sx (k1 = 0.01) is rounding's,
            // a jump of 2k1/(λ1β1 + λ2β2) ≈ 8e-4 N·m either way.
            if want.diagnostics.sliding[i].abs() < 1e-5 {
                on_the_surface += 1;
                continue;
            }
            worst = worst.max((want.torque[i] - frame.torque[i]).abs());
            let off = (other.torque[i] - frame.torque[i]).abs();
            if acks.is_empty() {
                worst_before = worst_before.max(off);
            } else {
                departed = departed.max(off);
            }
        }
    }
    assert_eq!(acks.len(), 1, "GAIN_SET at {acks:?}");
    assert_eq!(refusals.len(), 2, "GAIN_REFUSED at {refusals:?}");
    // Sent at the first plant step at or after its time, read at the next
    // period's start (≤ 1 period), answered in that period's frame, whose
    // last byte arrives after the update and the frame's transmission
    // (< 2 periods): within 3 periods.
    let period = f64::from(robot::PERIOD);
    for (got, sent) in acks.iter().chain(&refusals).zip([set_at, 1.5, 1.7]) {
        assert!(
            (sent..sent + 3.0 * period).contains(got),
            "sent at {sent} s, answered at {got} s"
        );
    }
    for (t, f) in frames(&r).filter(|(t, _)| *t > 0.2) {
        assert_eq!(f.mode, Mode::Running, "t = {t}: 0x{:04X}", f.faults);
    }
    // The gain's path (check, the UE's constants recomputed) within the RAM budget.
    let image = Image::read(&test_image()).unwrap();
    let ram = image.static_ram() + image.stack_used(&r.ram) as u64;
    eprintln!(
        "sitl: gain set at {set_at} s (k2 = {k2}): firmware vs host replay max |Δτ| {worst:.1e} N·m; the replay without it departs by {departed:.2e} N·m (before it {worst_before:.1e}); {on_the_surface} of {compared} torques with |S| < 1e-5 left out; static RAM + deepest stack {ram} B"
    );
    assert!(ram <= 1792, "RAM {ram} B with a gain set");
    assert!(
        on_the_surface * 100 <= compared,
        "{on_the_surface} of {compared} torques with |S| < 1e-5"
    );
    let tolerance = 2e-5;
    assert!(worst < tolerance, "firmware vs host replay: {worst} N·m");
    assert!(
        worst_before < tolerance,
        "before the gain: {worst_before} N·m"
    );
    assert!(
        departed > 100.0 * tolerance,
        "the gain changed too little: {departed} N·m"
    );
}

/// Start, a setpoint, a gain and a second setpoint in one burst (45 bytes
/// back to back at the line rate, as an unpaced PC sends them): none is
/// lost. The loop closes, the gain is acknowledged once, and the second
/// setpoint is the one in force. (The receive ring used to hold 15 bytes:
/// Start + Setpoint lost the setpoint.)
#[test]
fn a_burst_of_commands_loses_none() {
    use spherebot_core::Gain;
    use spherebot_link::{Command, Setpoint};
    let (a, b) = (
        Setpoint {
            velocity: 0.3,
            lean: 0.0,
        },
        Setpoint {
            velocity: 0.2,
            lean: 0.01,
        },
    );
    let script = Script {
        // No Start from the session and no scenario setpoints: only the burst's.
        start_at: f64::INFINITY,
        setpoints: false,
        burst: Some((
            0.1,
            vec![
                Command::Start,
                Command::Setpoint(a),
                Command::SetGain {
                    index: Gain::K2.index(),
                    value: 15.0,
                },
                Command::Setpoint(b),
            ],
        )),
        ..Script::default()
    };
    let r = run(&test_image(), &short(0.3), script).unwrap();
    let running: Vec<_> = frames(&r)
        .filter(|(_, f)| f.mode == Mode::Running)
        .collect();
    assert!(running.len() > 20, "{} running frames", running.len());
    // The burst takes 3.9 ms on the wire: Start may close the loop a period
    // before the setpoints are read; b is in force within two periods and after.
    let first_b = r
        .telemetry
        .iter()
        .position(|f| f.frame.setpoint == b)
        .expect("the second setpoint never came");
    let closed = r
        .telemetry
        .iter()
        .position(|f| f.frame.mode == Mode::Running)
        .unwrap();
    assert!(
        first_b <= closed + 2,
        "b at frame {first_b}, closed at {closed}"
    );
    assert!(r.telemetry[first_b..].iter().all(|f| f.frame.setpoint == b));
    let acks = r
        .telemetry
        .iter()
        .filter(|f| f.frame.faults & faults::GAIN_SET != 0)
        .count();
    assert_eq!(acks, 1);
    assert!(r
        .telemetry
        .iter()
        .all(|f| f.frame.faults & faults::GAIN_REFUSED == 0));
}

/// NaN, infinite and 1e30 setpoints (sent raw: the PC's session refuses to
/// send them) are refused at the link, SETPOINT_REFUSED in a frame, and never
/// stored: the setpoint in force stays the scenario's, the loop keeps
/// running, the controller never holds its output.
#[test]
fn absurd_setpoints_are_refused_at_the_link() {
    use spherebot_link::{Command, Setpoint};
    let bad = |velocity, lean| Command::Setpoint(Setpoint { velocity, lean });
    let script = Script {
        burst: Some((
            0.5,
            vec![bad(f32::NAN, 0.0), bad(0.1, f32::INFINITY), bad(1e30, 0.0)],
        )),
        ..Script::default()
    };
    let r = run(&test_image(), &short(1.0), script).unwrap();
    let refused = r
        .telemetry
        .iter()
        .filter(|f| f.frame.faults & faults::SETPOINT_REFUSED != 0)
        .count();
    assert!((1..=3).contains(&refused), "{refused} frames with the bit");
    for (t, f) in frames(&r) {
        assert_eq!(f.mode, Mode::Running, "t = {t}: 0x{:04X}", f.faults);
        assert_eq!(
            (f.setpoint.velocity, f.setpoint.lean),
            (0.5, 0.0),
            "t = {t}"
        );
        assert_eq!(f.faults & faults::CONTROLLER_HELD, 0, "t = {t}");
    }
}

/// A Start sent 1.5 s after power-on (the firmware idle 150 periods with
/// the robot held still): the held sensor's noise keeps the frozen-data
/// check quiet, and the loop closes at once and holds section 4's start.
#[test]
fn a_late_start_closes_the_loop() {
    let script = Script {
        start_at: 1.5,
        ..Script::default()
    };
    let r = run(&test_image(), &short(1.0), script).unwrap();
    let before: Vec<_> = r.telemetry.iter().filter(|f| f.t < 0.0).collect();
    assert!(
        before.len() > 140,
        "{} frames before the start",
        before.len()
    );
    assert!(before
        .iter()
        .all(|f| f.frame.faults & faults::IMU_FROZEN == 0));
    let start = (r.start_cycle as f64) / 16e6;
    assert!((1.5..1.55).contains(&start), "loop closed at {start} s");
    for (t, f) in frames(&r) {
        assert_eq!(f.mode, Mode::Running, "t = {t}: 0x{:04X}", f.faults);
    }
    assert!(r.diverged.is_none());
}

/// The images say what they are (the `SPHEREBOT_IDENTITY` symbol), and the
/// SHA-256 is the ELF file's: the Nano image runs the chain
/// (`estimation`), the test images say `test-stand-in`.
#[test]
fn the_images_identity_is_read_from_the_elf() {
    let nano = spherebot_sitl::identity::read(&nano_image()).unwrap();
    assert_eq!(nano.controller.name(), "uesmc");
    assert_eq!(nano.period, 0.01);
    assert!(
        nano.features.iter().any(|f| f == "estimation"),
        "{:?}",
        nano.features
    );
    assert!(
        !nano.features.iter().any(|f| f.starts_with("test-")),
        "{:?}",
        nano.features
    );
    let id = spherebot_sitl::identity::read(&test_image()).unwrap();
    assert_eq!(id.controller.name(), "uesmc");
    assert_eq!(id.preset.name(), "corrected");
    assert_eq!(id.period, 0.01);
    assert_eq!(id.features, ["uesmc", "test-stand-in"]);
    assert_eq!(id.sha256.len(), 64);
    assert!(id
        .sha256
        .chars()
        .all(|c| c.is_ascii_digit() || ('a'..='f').contains(&c)));
    let hang = hang_image();
    let h = spherebot_sitl::identity::read(&hang).unwrap();
    assert_eq!(h.features, ["uesmc", "test-stand-in", "test-hang"]);
    assert_ne!(h.sha256, id.sha256);
    assert_ne!(nano.sha256, id.sha256);
}

/// `spherebot-sitl` with a scenario naming PID, another preset, another
/// control_period or the 3D plant: one line, exit 1, nothing written (the
/// image never ran). The section-4 scenario runs and its metrics.json
/// names the image: its file's SHA-256 and its features.
#[test]
fn a_scenario_that_is_not_the_image_is_refused_before_it_runs() {
    let dir = std::env::temp_dir().join(format!("spherebot-sitl-identity-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let base = std::fs::read_to_string(
        PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("scenarios/section4-firmware.toml"),
    )
    .unwrap();
    let sitl = |scenario: &std::path::Path, out: &std::path::Path| {
        std::process::Command::new(env!("CARGO_BIN_EXE_spherebot-sitl"))
            .arg("--scenario")
            .arg(scenario)
            .arg("--firmware")
            .arg(test_image())
            .arg("--out")
            .arg(out)
            .output()
            .unwrap()
    };
    for (k, (from, to, names)) in [
        ("kind = \"uesmc\"", "kind = \"pid\"", "kind"),
        ("gains = \"corrected\"", "gains = \"paper\"", "gains"),
        (
            "control_period = 0.01",
            "control_period = 0.005",
            "control_period",
        ),
    ]
    .into_iter()
    .enumerate()
    {
        let text = base.replace(from, to);
        assert_ne!(text, base, "{from}");
        let path = dir.join(format!("bad-{k}.toml"));
        std::fs::write(&path, &text).unwrap();
        let out = dir.join(format!("out-{k}"));
        let o = sitl(&path, &out);
        let stderr = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(1), "{to}: {stderr}");
        assert_eq!(stderr.lines().count(), 1, "{stderr}");
        assert!(
            stderr.starts_with("error: ") && stderr.contains(names),
            "{stderr}"
        );
        assert!(!out.exists(), "{to}: output written");
    }
    let short = base.replace("duration = 20.0", "duration = 0.2");
    let path = dir.join("short.toml");
    std::fs::write(&path, short).unwrap();
    let out = dir.join("out-ok");
    let o = sitl(&path, &out);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let m: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("metrics.json")).unwrap()).unwrap();
    use sha2::Digest;
    let want: String = sha2::Sha256::digest(std::fs::read(test_image()).unwrap())
        .iter()
        .map(|b| format!("{b:02x}"))
        .collect();
    assert_eq!(m["firmware"]["sha256"], want.as_str());
    assert_eq!(
        m["firmware"]["features"],
        serde_json::json!(["uesmc", "test-stand-in"])
    );
    // Staged and renamed together: every file, no temporary left.
    for f in ["trajectory.csv", "telemetry.csv", "timing.json"] {
        assert!(out.join(f).is_file(), "{f}");
    }
    for e in std::fs::read_dir(&out).unwrap() {
        let name = e.unwrap().file_name().to_string_lossy().into_owned();
        assert!(!name.contains(".partial-"), "{name} left");
    }
    // `[plant] kind = "3d"` runs the image on the 3D plant: the path
    // metrics (the shaft's tilt) are there, as they are not on the
    // decoupled plant.
    assert!(m.get("tilt_max").is_none(), "decoupled: no tilt");
    let path = dir.join("short-3d.toml");
    std::fs::write(
        &path,
        base.replace("duration = 20.0", "duration = 0.2")
            .replace("[controller]", "[plant]\nkind = \"3d\"\n\n[controller]"),
    )
    .unwrap();
    let out = dir.join("out-3d");
    let o = sitl(&path, &out);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let m: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("metrics.json")).unwrap()).unwrap();
    assert!(m["tilt_max"].as_f64().is_some(), "3D: {m}");
    std::fs::remove_dir_all(&dir).unwrap();
}

/// Bring-up while idle: a servo jog to 1 800 µs and an open-loop duty of
/// 40 are written to the timers (the frames report them) for the link
/// timeout, then the outputs go back off; a duty beyond the bound is
/// refused (BRINGUP_REFUSED) and not applied; after Start the loop closes
/// as usual.
#[test]
fn bring_up_commands_drive_the_outputs_only_while_idle_and_bounded() {
    use spherebot_link::Command;
    let script = Script {
        start_at: 1.2,
        burst: Some((
            0.1,
            vec![
                Command::ServoJog { half_us: 3600 },
                Command::MotorDuty { duty: 200 },
                Command::MotorDuty { duty: 40 },
            ],
        )),
        ..Script::default()
    };
    let r = run(&test_image(), &short(0.3), script).unwrap();
    let at = |f: &spherebot_sitl::bench::Received| f.cycle as f64 / 16e6;
    let jogged: Vec<_> = r
        .telemetry
        .iter()
        .filter(|f| f.frame.servo_half_us == 3600 && f.frame.motor_duty == 40)
        .collect();
    // Held for the 0.5 s link timeout (50 periods), starting within two of the burst.
    assert!(
        (49..=51).contains(&jogged.len()),
        "{} frames jogged",
        jogged.len()
    );
    assert!(
        (0.1..0.13).contains(&at(jogged[0])),
        "jog from {} s",
        at(jogged[0])
    );
    for f in &r.telemetry {
        if at(f) < 1.2 {
            assert_eq!(f.frame.mode, Mode::Idle, "{} s: before Start", at(f));
        }
        assert!(f.frame.motor_duty != 200, "the refused duty was applied");
        if f.frame.mode == Mode::Idle && !(0.1..0.7).contains(&at(f)) {
            assert_eq!(
                (f.frame.servo_half_us, f.frame.motor_duty),
                (3000, 0),
                "{} s",
                at(f)
            );
        }
    }
    let refused = r
        .telemetry
        .iter()
        .filter(|f| f.frame.faults & faults::BRINGUP_REFUSED != 0)
        .count();
    assert_eq!(refused, 1);
    assert!(frames(&r).all(|(_, f)| f.mode == Mode::Running));
}

/// A bring-up command while the loop runs is refused and changes nothing.
#[test]
fn bring_up_commands_are_refused_while_running() {
    use spherebot_link::Command;
    let script = Script {
        burst: Some((0.5, vec![Command::MotorDuty { duty: 40 }])),
        ..Script::default()
    };
    let r = run(&test_image(), &short(0.8), script).unwrap();
    let refused = r
        .telemetry
        .iter()
        .filter(|f| f.frame.faults & faults::BRINGUP_REFUSED != 0)
        .count();
    assert_eq!(refused, 1);
    for (t, f) in frames(&r) {
        assert_eq!(f.mode, Mode::Running, "t = {t}");
    }
}
