//! `spherebot-sitl-nrf --scenario FILE --firmware ELF [--out DIR] [--mcap]`:
//! runs the scenario (decoupled or 3D plant) with the Nano 33 BLE image in
//! the controller's place; prints one summary line and writes, as
//! `spherebot-sitl` does, DIR/trajectory.csv and DIR/metrics.json (those
//! of `spherebot simulate`, with the image's SHA-256 and features),
//! DIR/timing.json, and with --mcap DIR/run.mcap. The scenario's
//! `[controller]` kind, gains, delay compensation and `control_period`
//! are the image's (one that names others is refused before the image
//! runs). Exit 0 on a run that closed the loop, 2 on divergence, 1 on any
//! error (one line).

use spherebot_sim::error::one_line;
use spherebot_sim::files::{commit_all, stage_json, OutputDir, Staged};
use spherebot_sim::output::write_trajectory_csv;
use spherebot_sim::report::{MetricsReport, Provenance};
use spherebot_sim::run::Identity;
use spherebot_sim::scenario::Scenario;
use spherebot_sim::telemetry_csv;
use spherebot_sitl_nrf::bench::{run, Script};
use spherebot_sitl_nrf::elf::Image;
use std::path::PathBuf;

const USAGE: &str = "--scenario FILE --firmware ELF [--out DIR] [--mcap]";

fn main() {
    match real_main() {
        Ok(false) => {}
        Ok(true) => std::process::exit(2),
        Err(e) => {
            eprintln!("error: {}", one_line(&e));
            std::process::exit(1);
        }
    }
}

/// min / median / max of `v`.
fn stats(v: &mut [u64]) -> (u64, u64, u64) {
    v.sort_unstable();
    match v {
        [] => (0, 0, 0),
        _ => (v[0], v[v.len() / 2], v[v.len() - 1]),
    }
}

/// The run; `Ok(true)` when it diverged.
fn real_main() -> Result<bool, String> {
    let mut args = std::env::args().skip(1);
    let (mut elf, mut scenario_path, mut out, mut mcap) = (None, None, None, false);
    while let Some(a) = args.next() {
        let mut value = || args.next().ok_or(format!("{a} needs a value ({USAGE})"));
        match a.as_str() {
            "--firmware" => elf = Some(PathBuf::from(value()?)),
            "--scenario" => scenario_path = Some(PathBuf::from(value()?)),
            "--out" => out = Some(PathBuf::from(value()?)),
            "--mcap" => mcap = true,
            "--help" | "-h" => {
                println!("spherebot-sitl-nrf {USAGE}");
                return Ok(false);
            }
            _ => return Err(format!("unknown argument {a} ({USAGE})")),
        }
    }
    let elf = elf.ok_or(format!("--firmware ELF is required ({USAGE})"))?;
    let scenario_path = scenario_path.ok_or(format!("--scenario FILE is required ({USAGE})"))?;
    let mut s = Scenario::from_file(&scenario_path).map_err(|e| e.to_string())?;
    // The image's controller, gains and rate; a scenario naming others is
    // refused here, before the image runs.
    let bytes = std::fs::read(&elf).map_err(|e| format!("{}: {e}", elf.display()))?;
    let image = Image::load(&elf)?;
    let identity = Identity::of_image(&image.identity, &bytes)
        .map_err(|e| format!("{}: {e}", elf.display()))?;
    let source = std::fs::read_to_string(&scenario_path)
        .map_err(|e| format!("{}: {e}", scenario_path.display()))?;
    identity
        .apply(&mut s, &source)
        .map_err(|e| format!("{}: {e}", scenario_path.display()))?;
    // Locked before the run: a second run into the same folder is refused now.
    let dir = out.unwrap_or_else(|| PathBuf::from("out/sitl").join(&s.name));
    let out = OutputDir::lock(&dir, "spherebot-sitl-nrf")?;
    let r = run(&elf, &s, &Script::default())?;
    let mut awake: Vec<u64> = r.awake.iter().map(|a| a.instructions).collect();
    let mut delay = r.read_to_pwm.clone();
    let (a0, a1, a2) = stats(&mut awake);
    let (d0, d1, d2) = stats(&mut delay);
    let overruns = r.telemetry.last().map_or(0, |f| f.frame.overruns);
    // Staged under temporary names, renamed into place together.
    let path = out.join("trajectory.csv");
    let mut trajectory = Staged::create(&path)?;
    write_trajectory_csv(&r.rows, s.output_period, trajectory.writer())
        .map_err(|e| format!("cannot write {}: {e}", path.display()))?;
    let provenance = Provenance::of_file(&s, &scenario_path, s.sensor.seed);
    let metrics =
        MetricsReport::new(provenance, &r.metrics).with_firmware(&identity, Some(&r.identity))?;
    let metrics = stage_json(&metrics, &out.join("metrics.json"))?;
    let timing = serde_json::json!({
        "identity": r.identity,
        "flash_bytes": r.flash,
        "static_ram_bytes": r.static_ram,
        "stack_bytes": r.stack,
        "awake_instructions": {"min": a0, "median": a1, "max": a2},
        "read_to_pwm_cycles": {"min": d0, "median": d1, "max": d2},
        "clock_hz": spherebot_sitl_nrf::nrf::CLOCK_HZ,
        "overruns": overruns,
        "watchdog_resets": r.resets.len(),
        "unmodelled_addresses": r.unmodelled,
    });
    let timing = stage_json(&timing, &out.join("timing.json"))?;
    // Every decoded frame (spherebot_sim::telemetry_csv, the AVR SITL's
    // format; this bench keeps no cycle per frame).
    let path = out.join("telemetry.csv");
    let mut telemetry = Staged::create(&path)?;
    let frames = r.telemetry.iter().map(|f| telemetry_csv::Arrival {
        t: f.t,
        cycle: None,
        frame: &f.frame,
    });
    telemetry_csv::write(frames, telemetry.writer())
        .map_err(|e| format!("cannot write {}: {e}", path.display()))?;
    commit_all(vec![trajectory, metrics, telemetry, timing])?;
    if mcap {
        spherebot_sim::mcap_log::write_mcap_file(
            &r.rows,
            s.output_period,
            s.robot.shell_radius,
            &dir.join("run.mcap"),
        )?;
    }
    let us = |c: u64| c as f64 / 64.0;
    let tilt = r
        .metrics
        .path
        .and_then(|p| p.tilt_max_after_6s)
        .map_or(String::new(), |t| {
            format!(", shaft tilt after 6 s {t:.4} rad")
        });
    println!(
        "sitl-nrf: {}: flash {} B, static RAM {} B + stack {} B; awake per period {a0}/{a1}/{a2} instructions (min/median/max, {:.0}/{:.0}/{:.0} µs at CPI 1); read→PWM {:.0}/{:.0}/{:.0} µs; overruns {overruns}; x1(end) {:.4} rad, max |e6| after 6 s {:?}{tilt}; written to {}",
        r.identity, r.flash, r.static_ram, r.stack, us(a0), us(a1), us(a2), us(d0), us(d1), us(d2),
        r.metrics.x1_final, r.metrics.max_abs_e6_after_6s, dir.display()
    );
    Ok(r.metrics.diverged != spherebot_sim::metrics::DivergedField::No(false))
}
