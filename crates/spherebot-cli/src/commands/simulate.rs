//! `spherebot simulate`: one scenario to trajectory.csv and metrics.json.

use crate::common::{
    check_trajectory_size, controller_kind, diverged_label, gain_preset, load_scenario,
    preset_used, report, run_error, Failure, Outcome,
};
use spherebot_core::Preset;
use spherebot_sim::error::{one_line, RunError};
use spherebot_sim::files::{commit_all, stage_json, OutputDir, Staged};
use spherebot_sim::log::Row;
use spherebot_sim::mcap_log::McapRows;
use spherebot_sim::report::MetricsReport;
use spherebot_sim::runner::run_scenario;
use spherebot_sim::scenario::ControllerKind;
use spherebot_sim::sink::{CsvRows, KeptRows, RowSink};
use std::io::Write;
use std::path::PathBuf;

/// The options of the command.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// The scenario file (TOML), e.g. scenarios/paper-section-4.toml (required).
    ///
    /// Keys it leaves out take the values of the paper's section 4; see
    /// scenarios/paper-section-4.toml for every key.
    #[arg(long, value_name = "FILE")]
    pub scenario: PathBuf,

    /// Directory for trajectory.csv, created if missing [default: out/<scenario name>].
    ///
    /// <scenario name> is the scenario's `name` key.
    #[arg(long, value_name = "DIR")]
    pub out: Option<PathBuf>,

    /// Controller, replacing the scenario's [controller] kind [default: the scenario's].
    ///
    /// none: open loop, τ = 0; uesmc: the paper's controller (section 3);
    /// nnsmc, pid: the baselines of section 4; lqi: LQI on the linearised
    /// model ([controller.lqi]); open-loop: the torques of the scenario's
    /// torque_x / torque_y schedules.
    #[arg(long, value_name = "KIND", value_parser = controller_kind())]
    pub controller: Option<ControllerKind>,

    /// Gain preset, replacing the scenario's [controller] gains [default: the scenario's].
    ///
    /// paper: as printed in section 4; corrected: ERRATA's set (n2 = 20,
    /// c1 = 0.5, k2 = 5, the rest as printed); robust: the two-component
    /// estimator with boundary layers (docs/ESTIMATOR.md). The scenario's
    /// [controller.overrides] still apply on top; 'spherebot presets' lists
    /// every gain.
    #[arg(long, value_name = "PRESET", value_parser = gain_preset())]
    pub gains: Option<Preset>,

    /// Also write DIR/run.mcap for Foxglove or PlotJuggler (channels /state,
    /// /estimate, /pose; docs/VIEWING.md).
    #[arg(long)]
    pub mcap: bool,
}

/// Counts the rows written and remembers the index of the last.
struct Counted<S> {
    inner: S,
    rows: u64,
    last: u64,
}

impl<S: RowSink> RowSink for Counted<S> {
    fn push(&mut self, index: u64, row: &Row) -> Result<(), RunError> {
        self.inner.push(index, row)?;
        self.rows += 1;
        self.last = index;
        Ok(())
    }
}

/// Runs the command.
pub fn run(args: &Args) -> Outcome {
    let file = load_scenario(&args.scenario, args.controller, args.gains)?;
    let scenario = &file.scenario;
    let dir = args
        .out
        .clone()
        .unwrap_or_else(|| PathBuf::from("out").join(&scenario.name));
    let out = OutputDir::lock(&dir, "spherebot simulate")?;
    let path = out.join("trajectory.csv");
    check_trajectory_size(&[(scenario, 1)], out.path())?;

    // The rows stream into the CSV as the run goes; both files are put in
    // place together when complete.
    let mut trajectory = Staged::create(&path)?;
    let mcap_path = out.join("run.mcap");
    let mut mcap_file = if args.mcap {
        Some(Staged::create(&mcap_path)?)
    } else {
        None
    };
    let kept_rows: Vec<Row>;
    let name = path.display().to_string();
    let (result, rows, final_t) = {
        let csv =
            CsvRows::new(trajectory.writer(), scenario.output_period, &name).map_err(run_error)?;
        let counted = Counted {
            inner: csv,
            rows: 0,
            last: 0,
        };
        let mcap_name = mcap_path.display().to_string();
        let mcap = match &mut mcap_file {
            Some(f) => Some(
                McapRows::new(
                    f.writer(),
                    scenario.output_period,
                    scenario.robot.shell_radius,
                    &mcap_name,
                )
                .map_err(run_error)?,
            ),
            None => None,
        };
        // Rows for the path figures of a 3D run (bounded).
        let mut sink = (counted, (KeptRows::new(KeptRows::FIGURE_LIMIT), mcap));
        let result = run_scenario::<f64>(scenario, &mut sink).map_err(run_error)?;
        let (counted, (kept, mcap)) = sink;
        counted.inner.finish().map_err(run_error)?;
        if let Some(m) = mcap {
            m.finish().map_err(run_error)?;
        }
        kept_rows = kept.into_rows();
        // The last row's time as its CSV cell says it: 0.044, not 0.044000000000000004.
        let final_t =
            spherebot_sim::trajectory::TimeStamp::new(scenario.output_period).at(counted.last);
        (result, counted.rows, final_t)
    };
    // The hash of the bytes that were run, not of the file as it is now.
    let provenance = file.provenance(scenario, scenario.sensor.seed);
    let metrics_path = out.join("metrics.json");
    let metrics = stage_json(
        &MetricsReport::new(provenance, &result.metrics),
        &metrics_path,
    )?;
    commit_all([trajectory, metrics].into_iter().chain(mcap_file).collect())?;
    if kept_rows.first().is_some_and(|r| r.pose.is_some()) {
        let kind = scenario.controller.kind;
        let label = match &result.log.diverged {
            Some(d) => diverged_label(kind.label(), d.t),
            None => kind.label().to_string(),
        };
        let series = spherebot_plot::Series {
            label: &label,
            rows: &kept_rows,
            has_estimate: false,
            diverged: result.log.diverged.as_ref().map(|d| d.t),
        };
        let subtitle = if preset_used(kind) {
            format!("{} gains, 3D plant", scenario.controller.gains.name())
        } else {
            "3D plant".to_string()
        };
        spherebot_plot::write_path_figures(&out.join("figures"), &subtitle, 0.5, &[series])
            .map_err(Failure::Error)?;
        // A guided run: the path against the true and the estimated pose.
        if let Some(g) = &scenario.guidance {
            spherebot_plot::write_guidance_figures(
                &out.join("figures"),
                &subtitle,
                &g.path,
                &[series],
            )
            .map_err(Failure::Error)?;
        }
    }

    // A closed stdout (e.g. `| head -0`) is not worth failing the run for.
    let _ = writeln!(
        std::io::stdout(),
        "{} ({}, {} gains): {rows} rows, t = 0 to {final_t} s, written to {}",
        scenario.name,
        scenario.controller.kind.name(),
        scenario.controller.gains.name(),
        path.display()
    );
    if let Some(o) = &result.metrics.onboard {
        let _ = writeln!(std::io::stdout(), "{}", o.summary());
    }
    let samples = (scenario.duration / scenario.control_period).round() as u64 + 1;
    if result.metrics.faults > 0 {
        report(&format!(
            "warning: the controller held its output at {} of {samples} samples (a measurement NaN or beyond physical limits, or its own numbers overflowed); see faults in metrics.json",
            result.metrics.faults
        ));
    }
    match &result.log.diverged {
        Some(divergence) => {
            report(&one_line(&divergence.to_string()));
            Err(Failure::Diverged)
        }
        // Held at every sample: no control ever reached the plant.
        None if result.metrics.faults >= samples => {
            report("error: the controller held its output at every sample: nothing was controlled (exit code 3)");
            Err(Failure::Held)
        }
        None => Ok(()),
    }
}
