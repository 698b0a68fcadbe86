//! What `spherebot-sitl` writes: the trajectory and metrics of
//! `spherebot simulate` (spherebot-sim's own writers), the decoded
//! telemetry, and the firmware's timing and budgets.

use crate::bench::Run;
use crate::bench::PERIOD_CYCLES;
use crate::identity::Identity;
use crate::image::Image;
use crate::simavr::CLOCK_HZ;
use serde::Serialize;
use spherebot_sim::files::{commit_all, stage_json, OutputDir, Staged};
use spherebot_sim::output::write_trajectory_csv;
use spherebot_sim::report::{MetricsReport, Provenance};
use spherebot_sim::scenario::Scenario;
use spherebot_sim::telemetry_csv;
use std::path::Path;

/// `timing.json`: the firmware's loop and budgets as measured in the run.
#[derive(Clone, Debug, Serialize, PartialEq)]
pub struct Timing {
    /// Control periods seen on the awake probe.
    pub periods: usize,
    /// Cycles available per period.
    pub cycles_per_period: u64,
    /// Awake cycles per period: min, median, max.
    pub awake_cycles: [u64; 3],
    /// The worst period's awake time, µs.
    pub max_awake_us: f64,
    /// Shortest and longest interval between two period starts, cycles
    /// (a missed tick shows as about twice the period).
    pub period_spacing: [u64; 2],
    /// Overruns the firmware reported (last telemetry frame).
    pub overruns: u16,
    /// Sensor burst to the first PWM change, median and max, s.
    pub computation_delay: [f64; 2],
    /// Watchdog resets.
    pub watchdog_resets: usize,
    /// Flash used (.text + .data), bytes.
    pub flash: u64,
    /// Static RAM (.data + .bss), bytes.
    pub static_ram: u64,
    /// Deepest stack, bytes.
    pub max_stack: usize,
    /// Static RAM + deepest stack, bytes.
    pub ram: u64,
    /// Telemetry frames decoded, and bytes lost to garbage or bad CRCs.
    pub telemetry_frames: usize,
    /// See `telemetry_frames`.
    pub link_errors: u32,
    /// Simulated seconds (from power-on).
    pub simulated_s: f64,
}

fn percentile(sorted: &[u64], q: f64) -> u64 {
    if sorted.is_empty() {
        return 0;
    }
    sorted[((sorted.len() - 1) as f64 * q).round() as usize]
}

impl Timing {
    /// From a run of `image`.
    pub fn of(run: &Run, image: &Image) -> Timing {
        let mut awake: Vec<u64> = run.awake.iter().map(|a| a.cycles).collect();
        awake.sort_unstable();
        let spacing: Vec<u64> = run
            .awake
            .windows(2)
            .map(|w| w[1].start - w[0].start)
            .collect();
        let mut delays = run.delays.clone();
        delays.sort_unstable();
        let stack = image.stack_used(&run.ram);
        let s = |c: u64| c as f64 / CLOCK_HZ as f64;
        Timing {
            periods: run.awake.len(),
            cycles_per_period: PERIOD_CYCLES,
            awake_cycles: [
                percentile(&awake, 0.0),
                percentile(&awake, 0.5),
                percentile(&awake, 1.0),
            ],
            max_awake_us: s(percentile(&awake, 1.0)) * 1e6,
            period_spacing: [
                spacing.iter().copied().min().unwrap_or(0),
                spacing.iter().copied().max().unwrap_or(0),
            ],
            overruns: run.telemetry.last().map_or(0, |r| r.frame.overruns),
            computation_delay: [s(percentile(&delays, 0.5)), s(percentile(&delays, 1.0))],
            watchdog_resets: run.resets.len(),
            flash: image.flash(),
            static_ram: image.static_ram(),
            max_stack: stack,
            ram: image.static_ram() + stack as u64,
            telemetry_frames: run.telemetry.len(),
            link_errors: run.link_errors,
            simulated_s: s(run.cycles),
        }
    }
}

/// Writes `telemetry.csv` into `w` (spherebot_sim::telemetry_csv, the
/// Nano 33 BLE SITL's format): one row per decoded frame, with the plant
/// time and the cycle it arrived (`path` names it in errors).
pub fn write_telemetry(run: &Run, w: impl std::io::Write, path: &Path) -> Result<(), String> {
    let frames = run.telemetry.iter().map(|r| telemetry_csv::Arrival {
        t: r.t,
        cycle: Some(r.cycle),
        frame: &r.frame,
    });
    telemetry_csv::write(frames, w).map_err(|e| format!("cannot write {}: {e}", path.display()))
}

/// Writes trajectory.csv, metrics.json (with the provenance of `scenario`,
/// read from `scenario_path`, as `spherebot simulate` writes it, and the
/// image's identity), telemetry.csv and timing.json into the locked `out`:
/// each staged under a temporary name, all renamed into place together
/// once complete (spherebot_sim::files, as `simulate` does).
pub fn write_all(
    run: &Run,
    timing: &Timing,
    scenario: &Scenario,
    scenario_path: &Path,
    identity: &Identity,
    out: &OutputDir,
) -> Result<(), String> {
    let path = out.join("trajectory.csv");
    let mut trajectory = Staged::create(&path)?;
    write_trajectory_csv(&run.rows, scenario.output_period, trajectory.writer())
        .map_err(|e| format!("cannot write {}: {e}", path.display()))?;
    let provenance = Provenance::of_file(scenario, scenario_path, scenario.sensor.seed);
    // simulate's report, and the image that ran: its file's SHA-256 and
    // its features (the controller and preset are the provenance's).
    let metrics = MetricsReport::new(provenance, &run.metrics).with_firmware(identity, None)?;
    let metrics = stage_json(&metrics, &out.join("metrics.json"))?;
    let path = out.join("telemetry.csv");
    let mut telemetry = Staged::create(&path)?;
    write_telemetry(run, telemetry.writer(), &path)?;
    let timing = stage_json(timing, &out.join("timing.json"))?;
    commit_all(vec![trajectory, metrics, telemetry, timing])
}
