//! The Nano 33 BLE image in the loop (embedded/target/firmware-nano33ble.elf,
//! or SPHEREBOT_NRF_ELF): boot, timing, the chain from switch-on against
//! the host runner, and the failsafes.

use spherebot_link::boot::ResetCause;
use spherebot_link::{faults, Mode};
use spherebot_sim::plant_spec::PlantKind;
use spherebot_sim::runner::run_scenario;
use spherebot_sim::scenario::Scenario;
use spherebot_sim::sink::NoRows;
use spherebot_sitl_nrf::bench::{run, Run, Script};
use std::path::PathBuf;
use std::sync::OnceLock;

fn elf() -> PathBuf {
    std::env::var_os("SPHEREBOT_NRF_ELF").map_or_else(
        || PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../target/firmware-nano33ble.elf"),
        PathBuf::from,
    )
}

fn scenario() -> Scenario {
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("scenarios/switch-on-nano33ble.toml");
    Scenario::from_file(&path).unwrap()
}

/// The same on the 3D plant (docs/PLANT3D.md).
fn scenario_3d() -> Scenario {
    let path =
        PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("scenarios/switch-on-nano33ble-3d.toml");
    Scenario::from_file(&path).unwrap()
}

/// The 20 s run from switch-on on the 3D plant.
fn full_3d() -> &'static Run {
    static RUN: OnceLock<Run> = OnceLock::new();
    RUN.get_or_init(|| run(&elf(), &scenario_3d(), &Script::default()).unwrap())
}

/// [`short`] on the decoupled and on the 3D plant.
fn both_plants(duration: f64) -> [Scenario; 2] {
    let mut three_d = scenario_3d();
    three_d.duration = duration;
    [short(duration), three_d]
}

fn short(duration: f64) -> Scenario {
    let mut s = scenario();
    s.duration = duration;
    s
}

/// The 20 s run from switch-on, shared by the tests that read it.
fn full() -> &'static Run {
    static RUN: OnceLock<Run> = OnceLock::new();
    RUN.get_or_init(|| run(&elf(), &scenario(), &Script::default()).unwrap())
}

/// One telemetry frame per 10 ms period with none missing, no overrun,
/// awake at most 80 % of the period at worst (CPI-1 model), the image's
/// identity in its ELF, and no peripheral touched that the bench does
/// not model.
#[test]
fn boots_and_keeps_its_100_hz_budget() {
    let r = full();
    assert!(r.started);
    assert!(
        r.identity
            .contains("board=nano33ble controller=uesmc preset=robust period_ms=10"),
        "{}",
        r.identity
    );
    assert!(r.unmodelled.is_empty(), "unmodelled: {:x?}", r.unmodelled);
    // The boot frame after power-on and once a second (the bench checked
    // that each says what the ELF's identity says).
    let periods: Vec<u32> = r.boots.iter().map(|(_, b)| b.period).collect();
    let expected: Vec<u32> = (0..periods.len() as u32).map(|k| 100 * k).collect();
    assert_eq!(periods, expected);
    assert!(r.boots.len() >= 20, "{} boot frames", r.boots.len());
    assert!(r
        .boots
        .iter()
        .all(|(_, b)| b.reset == ResetCause::PowerOn && b.compatible().is_ok()));
    for w in r.telemetry.windows(2) {
        assert_eq!(
            w[1].frame.period,
            w[0].frame.period + 1,
            "telemetry gap at t = {}",
            w[0].t
        );
    }
    assert!(r.telemetry.len() >= 2000, "{} frames", r.telemetry.len());
    assert_eq!(r.telemetry.last().unwrap().frame.overruns, 0);
    assert!(r.resets.is_empty());
    assert_eq!(r.link_errors, 0);
    let worst = r.awake.iter().map(|a| a.instructions).max().unwrap();
    assert!(worst <= 640_000 * 8 / 10, "awake {worst} cycles of 640 000");
    let n = r.read_to_pwm.len();
    assert!(n >= 1900, "{n} running periods with a PWM write");
    let median = {
        let mut d = r.read_to_pwm.clone();
        d.sort_unstable();
        d[n / 2]
    };
    // The image compensates 1 ms (spherebot_app::robot::COMPUTATION_DELAY).
    assert!(
        (median as f64 / 64e3 - 1.0).abs() < 0.25,
        "read→PWM median {} µs",
        median / 64
    );
    println!(
        "sitl-nrf: flash {} B, static RAM {} B + stack {} B, awake max {worst} instructions, read→PWM median {} µs",
        r.flash, r.static_ram, r.stack, median / 64
    );
}

/// The calibration report, once after power-on, says what the plant and
/// the IMU model were: the gyro's bias (the model's, within four standard
/// deviations of a 100-sample mean of its noise and the wire's 1e-4 rad/s)
/// and the lean the robot was switched on in (the true x1 at rest, within
/// the accelerometer's 2 mg bias, 2e-3 rad, and its noise).
#[test]
fn reports_its_calibration() {
    let r = full();
    assert_eq!(r.calibrations.len(), 1, "{:?}", r.calibrations);
    let (t, c) = r.calibrations[0];
    // Sent in the period the estimate became ready, which is the one the
    // loop closes in (Start was waiting for it): on the wire by its end.
    assert!(t < 0.02, "reported late: t = {t}");
    let imu = spherebot_sim::imu::ImuModel::default();
    let bound = 4.0 * imu.gyro_noise / 10.0 + 1e-4;
    for (got, bias) in c.gyro_bias.iter().zip(imu.gyro_bias) {
        assert!(
            (f64::from(*got) - bias).abs() <= bound,
            "{c:?} vs {:?}",
            imu.gyro_bias
        );
    }
    let x1 = r.rows[0].x[0];
    assert!(x1.abs() > 0.4, "switched on leaning: x1 = {x1}");
    assert!(
        (f64::from(c.lean) - x1).abs() <= 4e-3,
        "lean {} vs x1 {x1}",
        c.lean
    );
    assert_eq!(c.restarts, 0);
}

/// From switch-on the loop closes and stays running (no fault) within
/// section 4's bounds: the speed after 6 s (max |e6| ≤ 0.5 rad/s) and the
/// lean at 20 s (|x1(20)| ≤ 5e-3 rad; 3.44e-3 with the robust preset,
/// docs/FIRMWARE.md).
#[test]
fn runs_the_chain_from_switch_on_within_section_4s_bounds() {
    let r = full();
    let m = &r.metrics;
    assert!(m.x1_final.abs() <= 5e-3, "x1(20) = {}", m.x1_final);
    assert_eq!(m.diverged, spherebot_sim::metrics::DivergedField::No(false));
    let e6 = m.max_abs_e6_after_6s.unwrap();
    assert!(e6 <= 0.5, "max |e6| after 6 s = {e6}");
    for f in r.telemetry.iter().filter(|f| f.t >= 0.0) {
        assert_eq!(
            f.frame.mode,
            Mode::Running,
            "t = {}: faults 0x{:04X}",
            f.t,
            f.frame.faults
        );
    }
}

/// The image against the host runner on the same scenario (the same
/// chain in f32 on the host's clock): iae_x1 and max |e6| after 6 s within
/// 10 %; x1(20), a point of the tail decaying from the 13–14 s friction
/// ramp onto the accelerometer's bias floor (a few mrad), within 10 % or a
/// tenth of section 4's 5e-3 rad bound, whichever is larger, so that the
/// image and the host agree on the bound wherever they are not within a
/// tenth of it.
#[test]
fn agrees_with_the_host_runner() {
    let host = run_scenario::<f32>(&scenario(), &mut NoRows)
        .unwrap()
        .metrics;
    let fw = &full().metrics;
    let close = |name: &str, a: f64, b: f64| {
        assert!(
            (a - b).abs() <= 0.1 * b.abs(),
            "{name}: image {a}, host {b}"
        );
    };
    close("iae_x1", fw.iae_x1, host.iae_x1);
    assert!(
        (fw.x1_final - host.x1_final).abs() <= (0.1 * host.x1_final.abs()).max(0.1 * 5e-3),
        "x1_final: image {}, host {}",
        fw.x1_final,
        host.x1_final
    );
    close(
        "max_abs_e6_after_6s",
        fw.max_abs_e6_after_6s.unwrap(),
        host.max_abs_e6_after_6s.unwrap(),
    );
    println!(
        "sitl-nrf: iae_x1 image {:.4} host {:.4}",
        fw.iae_x1, host.iae_x1
    );
}

/// On the 3D plant, from switch-on: the loop closes and stays running,
/// the rows carry the pose (the plant is the 3D one, not the decoupled
/// model), and the shaft's tilt after 6 s stays within 0.1 rad.
#[test]
fn runs_the_chain_from_switch_on_on_the_3d_plant() {
    let r = full_3d();
    assert_eq!(
        r.metrics.diverged,
        spherebot_sim::metrics::DivergedField::No(false)
    );
    assert!(r.rows.iter().all(|row| row.pose.is_some()));
    let path = r.metrics.path.expect("3D path metrics");
    let tilt = path.tilt_max_after_6s.unwrap();
    assert!(tilt <= 0.1, "shaft tilt after 6 s {tilt} rad");
    for f in r.telemetry.iter().filter(|f| f.t >= 0.0) {
        assert_eq!(f.frame.mode, Mode::Running, "t = {}", f.t);
    }
    println!(
        "sitl-nrf: 3D plant: tilt after 6 s {tilt:.4} rad (max {:.3}), iae_x1 {:.3}, path {:.2} m",
        path.tilt_max, r.metrics.iae_x1, path.path_length
    );
}

/// The image against the host runner on the 3D plant, the same chain:
/// iae_x1 within 10 % (the tilt after 6 s, a max of a residual of a few
/// hundredths of a radian, is printed: 0.025 against 0.022 rad when
/// measured).
#[test]
fn agrees_with_the_host_runner_on_the_3d_plant() {
    let host = run_scenario::<f32>(&scenario_3d(), &mut NoRows)
        .unwrap()
        .metrics;
    let fw = &full_3d().metrics;
    let tilt = |m: &spherebot_sim::metrics::Metrics| m.path.unwrap().tilt_max_after_6s.unwrap();
    println!(
        "sitl-nrf: 3D plant: iae_x1 image {:.4} host {:.4}; tilt after 6 s image {:.4} host {:.4}",
        fw.iae_x1,
        host.iae_x1,
        tilt(fw),
        tilt(&host)
    );
    let close = |name: &str, a: f64, b: f64| {
        assert!(
            (a - b).abs() <= 0.1 * b.abs(),
            "{name}: image {a}, host {b}"
        );
    };
    close("iae_x1", fw.iae_x1, host.iae_x1);
}

/// The PC goes silent 0.5 s after the loop closed: LINK_TIMEOUT within
/// the link timeout (+ one period), failsafe, the servo at neutral and
/// the motor off in the frames; on either plant.
#[test]
fn link_loss_fails_safe_on_either_plant() {
    for s in both_plants(1.6) {
        let r = run(
            &elf(),
            &s,
            &Script {
                silent_from: Some(0.5),
                ..Script::default()
            },
        )
        .unwrap();
        assert_eq!(r.rows[0].pose.is_some(), s.plant.kind == PlantKind::ThreeD);
        let after: Vec<_> = r.telemetry.iter().filter(|f| f.t >= 1.05).collect();
        assert!(!after.is_empty());
        for f in after {
            assert!(f.frame.faults & faults::LINK_TIMEOUT != 0, "t = {}", f.t);
            assert_eq!(f.frame.mode, Mode::Failsafe);
            assert_eq!((f.frame.servo_half_us, f.frame.motor_duty), (3000, 0));
        }
    }
}

/// The MPU6050 stops acknowledging for 0.2 s: IMU_BUS and failsafe with
/// the outputs off while it lasts; the loop closes again afterwards; on
/// either plant.
#[test]
fn imu_nack_fails_safe_and_recovers_on_either_plant() {
    for s in &both_plants(1.5) {
        nack_fails_safe_and_recovers(s);
    }
}

/// The MPU6050's words held from 0.5 s to 0.7 s (a frozen sensor): five
/// identical bursts (50 ms) are a fault, the outputs go off with
/// IMU_FROZEN and come back when the words change; on either plant.
#[test]
fn a_frozen_imu_fails_safe_and_recovers_on_either_plant() {
    for s in &both_plants(2.0) {
        let script = Script {
            freeze: Some((0.5, 0.7)),
            ..Script::default()
        };
        let r = run(&elf(), s, &script).unwrap();
        // Five bursts after the freeze, the next period's frame.
        fails_safe_over(&r, (0.57, 0.69), faults::IMU_FROZEN);
        // Before: no false alarm from a live sensor's words.
        assert!(r
            .telemetry
            .iter()
            .filter(|f| f.t > 0.0 && f.t < 0.5)
            .all(|f| f.frame.faults & faults::IMU_FROZEN == 0));
    }
}

/// Every frame within `over` (plant time, s) reports `bit`, the failsafe
/// and the outputs off; the run ends running again.
fn fails_safe_over(r: &Run, over: (f64, f64), bit: u16) {
    let during: Vec<_> = r
        .telemetry
        .iter()
        .filter(|f| f.t > over.0 && f.t < over.1)
        .collect();
    assert!(!during.is_empty());
    for f in during {
        assert!(f.frame.faults & bit != 0, "t = {}", f.t);
        assert_eq!(f.frame.mode, Mode::Failsafe, "t = {}", f.t);
        assert_eq!((f.frame.servo_half_us, f.frame.motor_duty), (3000, 0));
    }
    let last = &r.telemetry.last().unwrap().frame;
    assert_eq!(last.mode, Mode::Running, "faults 0x{:04X}", last.faults);
}

fn nack_fails_safe_and_recovers(s: &Scenario) {
    let script = Script {
        nack: Some((0.5, 0.7)),
        ..Script::default()
    };
    let r = run(&elf(), s, &script).unwrap();
    fails_safe_over(&r, (0.52, 0.69), faults::IMU_BUS);
}

/// The test-hang image's panic (SetGain 254 at 0.5 s): the panic handler
/// turns the outputs off (servo neutral, motor at zero duty) within a
/// period of the command and they stay off; no frame until the watchdog,
/// no longer fed, resets the chip within its 64 ms; the fresh boot reports
/// WATCHDOG_RESET with the outputs off. On the 3D plant too.
#[test]
fn the_panic_handler_turns_the_outputs_off_on_either_plant() {
    let Some(image) = hang_elf() else { return };
    for s in [short(1.0), {
        let mut s = scenario_3d();
        s.duration = 1.0;
        s
    }] {
        let script = Script {
            panic_at: Some(0.5),
            ..Script::default()
        };
        let r = run(&image, &s, &script).unwrap();
        assert_eq!(r.resets.len(), 1, "resets: {:?}", r.resets);
        let off = r
            .safe_changes
            .iter()
            .find(|(t, safe)| *t >= 0.49 && *safe)
            .expect("the outputs never went off");
        // The command's bytes, the period it is read in, the next write.
        assert!((0.5..0.5 + 0.02).contains(&off.0), "off at {} s", off.0);
        assert!(
            r.safe_changes.iter().all(|(t, safe)| *t < 0.49 || *safe),
            "on again: {:?}",
            r.safe_changes
        );
        let k = (1..r.telemetry.len())
            .find(|&k| r.telemetry[k].frame.period < r.telemetry[k - 1].frame.period)
            .expect("a frame after the reset");
        let (before, first) = (&r.telemetry[k - 1], &r.telemetry[k]);
        assert!(
            before.t < off.0 + 0.011,
            "a frame at {} s after the panic",
            before.t
        );
        let gap = first.t - off.0;
        assert!(
            gap > 0.064 && gap < 0.064 + 0.03,
            "reset {gap} s after the panic"
        );
        assert!(first.frame.faults & faults::WATCHDOG_RESET != 0);
        reboot_says_watchdog(&r, before.t);
        assert_eq!(
            (first.frame.servo_half_us, first.frame.motor_duty),
            (3000, 0)
        );
    }
}

/// The test-hang image (SPHEREBOT_NRF_HANG_ELF, or
/// embedded/target/test/firmware-nano33ble-test-hang.elf; `None` and a line
/// saying the test is skipped without it).
fn hang_elf() -> Option<PathBuf> {
    let hang = std::env::var_os("SPHEREBOT_NRF_HANG_ELF").map_or_else(
        || {
            PathBuf::from(env!("CARGO_MANIFEST_DIR"))
                .join("../target/test/firmware-nano33ble-test-hang.elf")
        },
        PathBuf::from,
    );
    if !hang.exists() {
        println!(
            "sitl-nrf: skipped: no test-hang image at {}",
            hang.display()
        );
        return None;
    }
    Some(hang)
}

/// The test-hang image (SPHEREBOT_NRF_HANG_ELF, or
/// embedded/target/test/firmware-nano33ble-test-hang.elf; skipped without
/// it): SetGain 255 hangs the loop 0.3 s after it closed; the watchdog
/// resets the chip after its 64 ms, the image comes back with
/// WATCHDOG_RESET reported and the outputs off, and the PC's session
/// starts it again: it then waits for the robot, rocking with the outputs
/// off, to be still for the gyro's calibration, and the outputs stay off
/// until the loop closes again (≥ 1 s after the boot; within the 3 s on
/// the 3D plant, not on the decoupled one); on the decoupled and on the
/// 3D plant (whose rows carry the pose).
#[test]
fn a_hang_is_reset_by_the_watchdog_and_started_again_on_either_plant() {
    let Some(hang) = hang_elf() else { return };
    for s in &both_plants(3.0) {
        hang_reset(&hang, s);
    }
}

fn hang_reset(hang: &std::path::Path, s: &Scenario) {
    let script = Script {
        hang_at: Some(0.3),
        ..Script::default()
    };
    let r = run(hang, s, &script).unwrap();
    assert_eq!(r.rows[0].pose.is_some(), s.plant.kind == PlantKind::ThreeD);
    assert!(r.identity.contains("test-hang"), "{}", r.identity);
    assert_eq!(r.resets.len(), 1, "resets at {:?}", r.resets);
    // The first frame of the fresh boot: its period count starts again.
    let k = (1..r.telemetry.len())
        .find(|&k| r.telemetry[k].frame.period < r.telemetry[k - 1].frame.period)
        .expect("a frame after the reset");
    let (before, first) = (&r.telemetry[k - 1], &r.telemetry[k]);
    assert!(
        before.t >= 0.3,
        "the last frame before the hang at t = {}",
        before.t
    );
    // The gap: the 64 ms timeout, at most a period of command latency and
    // the boot to its first frame.
    let gap = first.t - before.t;
    assert!(gap > 0.064 && gap < 0.064 + 0.03, "gap {gap} s");
    assert!(
        first.frame.period <= 1,
        "a fresh boot: period {}",
        first.frame.period
    );
    assert!(first.frame.faults & faults::WATCHDOG_RESET != 0);
    reboot_says_watchdog(&r, before.t);
    // The outputs stay off until the loop closes again, and it closes only
    // after a fresh gyro calibration (100 still periods: ≥ 1 s after the
    // boot), if the robot comes to rest within the run.
    let again = r.telemetry[k..]
        .iter()
        .position(|f| f.frame.mode == Mode::Running);
    eprintln!(
        "sitl-nrf: hang on the {:?} plant: reset at {:.3} s, running again at {:?} s",
        s.plant.kind,
        first.t,
        again.map(|j| r.telemetry[k + j].t)
    );
    let off_until = again.map_or(r.telemetry.len(), |j| k + j);
    for f in &r.telemetry[k..off_until] {
        assert_eq!(
            (f.frame.servo_half_us, f.frame.motor_duty),
            (3000, 0),
            "t = {}",
            f.t
        );
        assert_ne!(f.frame.mode, Mode::Running, "t = {}", f.t);
    }
    match again {
        Some(j) => {
            let t = r.telemetry[k + j].t;
            assert!(
                t - first.t >= 1.0,
                "running again {} s after the boot",
                t - first.t
            );
            for f in &r.telemetry[k + j..] {
                assert_eq!(f.frame.mode, Mode::Running, "t = {}", f.t);
            }
        }
        None => {
            let last = &r.telemetry.last().unwrap().frame;
            assert_eq!(last.mode, Mode::Failsafe, "faults 0x{:04X}", last.faults);
            assert_eq!(
                last.faults & !faults::WATCHDOG_RESET,
                faults::ESTIMATE_NOT_READY
            );
        }
    }
}

/// `spherebot-sitl-nrf` writes, staged and renamed together into its
/// folder, trajectory.csv, metrics.json, timing.json and telemetry.csv:
/// every decoded frame in spherebot_sim::telemetry_csv's format (the AVR
/// SITL's), from the idle frames of the calibration to the running ones.
#[test]
fn the_binary_writes_every_frame_to_telemetry_csv() {
    let dir = std::env::temp_dir().join(format!("spherebot-sitl-nrf-out-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let text = std::fs::read_to_string(
        PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("scenarios/switch-on-nano33ble.toml"),
    )
    .unwrap()
    .replace("duration = 20.0", "duration = 0.3");
    let scenario = dir.join("short.toml");
    std::fs::write(&scenario, text).unwrap();
    let out = dir.join("out");
    let o = std::process::Command::new(env!("CARGO_BIN_EXE_spherebot-sitl-nrf"))
        .arg("--firmware")
        .arg(elf())
        .arg("--scenario")
        .arg(&scenario)
        .arg("--out")
        .arg(&out)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    for f in [
        "trajectory.csv",
        "metrics.json",
        "timing.json",
        "telemetry.csv",
    ] {
        assert!(out.join(f).is_file(), "{f}");
    }
    for e in std::fs::read_dir(&out).unwrap() {
        let name = e.unwrap().file_name().to_string_lossy().into_owned();
        assert!(!name.contains(".partial-"), "{name} left");
    }
    let csv = std::fs::read_to_string(out.join("telemetry.csv")).unwrap();
    let mut lines = csv.lines();
    assert_eq!(
        lines.next().unwrap(),
        spherebot_sim::telemetry_csv::HEADER.join(",")
    );
    let rows: Vec<Vec<&str>> = lines.map(|l| l.split(',').collect()).collect();
    // The calibration's idle frames (~1.05 s) and the 0.3 s running.
    assert!(rows.len() > 120, "{} rows", rows.len());
    assert!(rows
        .iter()
        .all(|r| r.len() == spherebot_sim::telemetry_csv::HEADER.len()));
    for w in rows.windows(2) {
        let p = |r: &[&str]| r[1].parse::<u32>().unwrap();
        assert_eq!(p(&w[1]), p(&w[0]) + 1, "a frame missing");
    }
    assert_eq!(rows[0][2], "Idle");
    assert_eq!(rows.last().unwrap()[2], "Running");
    std::fs::remove_dir_all(&dir).unwrap();
}

/// The boot frames: power-on first, then a fresh boot (period 0) after
/// `after` (plant time, s) that says the watchdog reset it.
fn reboot_says_watchdog(r: &Run, after: f64) {
    let causes: Vec<ResetCause> = r.boots.iter().map(|(_, b)| b.reset).collect();
    assert_eq!(causes.first(), Some(&ResetCause::PowerOn));
    assert!(
        r.boots
            .iter()
            .any(|(t, b)| *t > after && b.period == 0 && b.reset == ResetCause::Watchdog),
        "boot frames: {:?}",
        r.boots
    );
}
