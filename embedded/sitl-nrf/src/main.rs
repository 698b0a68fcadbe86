//! `spherebot-sitl-nrf --firmware ELF --scenario TOML [--out DIR]`: runs
//! the scenario with the Nano 33 BLE image in the loop; prints one summary
//! line and writes DIR/metrics.json and DIR/timing.json. Exit 0 on a run
//! that closed the loop, 2 on divergence, 1 on any error (one line).

use spherebot_sim::scenario::Scenario;
use spherebot_sitl_nrf::bench::{run, Script};
use std::path::PathBuf;

fn main() {
    if let Err(e) = real_main() {
        eprintln!("error: {e}");
        std::process::exit(1);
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

fn real_main() -> Result<(), String> {
    let mut args = std::env::args().skip(1);
    let (mut elf, mut scenario, mut out) = (None, None, PathBuf::from("out/sitl-nrf"));
    while let Some(a) = args.next() {
        let mut value = || args.next().ok_or(format!("{a} needs a value"));
        match a.as_str() {
            "--firmware" => elf = Some(PathBuf::from(value()?)),
            "--scenario" => scenario = Some(PathBuf::from(value()?)),
            "--out" => out = PathBuf::from(value()?),
            _ => {
                return Err(format!(
                    "unknown argument {a} (--firmware ELF --scenario TOML [--out DIR])"
                ))
            }
        }
    }
    let elf = elf.ok_or("--firmware ELF is required")?;
    let scenario = scenario.ok_or("--scenario TOML is required")?;
    let s = Scenario::from_file(&scenario).map_err(|e| e.to_string())?;
    let r = run(&elf, &s, &Script::default())?;
    if !r.started {
        let last = r.telemetry.last().map(|f| f.frame);
        return Err(format!(
            "the image did not close the loop (frames: {}, last mode {:?}, faults: {})",
            r.telemetry.len(),
            last.map(|f| f.mode),
            last.map_or("none".into(), |f| spherebot_link::fault_names(f.faults)
                .collect::<Vec<_>>()
                .join(", "))
        ));
    }
    let mut awake: Vec<u64> = r.awake.iter().map(|a| a.instructions).collect();
    let mut delay = r.read_to_pwm.clone();
    let (a0, a1, a2) = stats(&mut awake);
    let (d0, d1, d2) = stats(&mut delay);
    let overruns = r.telemetry.last().map_or(0, |f| f.frame.overruns);
    std::fs::create_dir_all(&out).map_err(|e| format!("{}: {e}", out.display()))?;
    let m = serde_json::to_value(&r.metrics).map_err(|e| e.to_string())?;
    std::fs::write(
        out.join("metrics.json"),
        serde_json::to_string_pretty(&m).unwrap(),
    )
    .map_err(|e| e.to_string())?;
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
    std::fs::write(
        out.join("timing.json"),
        serde_json::to_string_pretty(&timing).unwrap(),
    )
    .map_err(|e| e.to_string())?;
    let us = |c: u64| c as f64 / 64.0;
    println!(
        "sitl-nrf: {}: flash {} B, static RAM {} B + stack {} B; awake per period {a0}/{a1}/{a2} instructions (min/median/max, {:.0}/{:.0}/{:.0} µs at CPI 1); read→PWM {:.0}/{:.0}/{:.0} µs; overruns {overruns}; x1(end) {:.4} rad, max |e6| after 6 s {:?}",
        r.identity, r.flash, r.static_ram, r.stack, us(a0), us(a1), us(a2), us(d0), us(d1), us(d2),
        r.metrics.x1_final, r.metrics.max_abs_e6_after_6s
    );
    if r.metrics.diverged != spherebot_sim::metrics::DivergedField::No(false) {
        std::process::exit(2);
    }
    Ok(())
}
