//! `spherebot min-rate`: the lowest control rate meeting the section-4 bounds.

use crate::common::{controller_kind, gain_preset, load_scenario, run_error, Failure, Outcome};
use spherebot_core::Preset;
use spherebot_lab::control_rate::{lowest_control_rate, Bounds};
use spherebot_sim::output::shortest;
use spherebot_sim::scenario::ControllerKind;
use std::io::Write;
use std::path::PathBuf;

/// The options of the command.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// The scenario file (TOML).
    #[arg(long, value_name = "FILE")]
    pub scenario: PathBuf,

    /// Controller, replacing the scenario's [controller] kind.
    #[arg(long, value_name = "KIND", value_parser = controller_kind())]
    pub controller: Option<ControllerKind>,

    /// Gain preset, replacing the scenario's [controller] gains.
    #[arg(long, value_name = "PRESET", value_parser = gain_preset())]
    pub gains: Option<Preset>,

    /// The longest control period tried, s (10 Hz by default).
    #[arg(long, value_name = "SECONDS", default_value_t = 0.1)]
    pub max_period: f64,
}

/// Runs the command.
pub fn run(args: &Args) -> Outcome {
    let scenario = load_scenario(&args.scenario, args.controller, args.gains)?.scenario;
    let periods = args.max_period / scenario.step;
    if !(args.max_period.is_finite() && (1.0..=1e7).contains(&periods)) {
        return Err(Failure::Error(format!(
            "--max-period: must be between the step {} s and 10^7 steps, {} s (got {})",
            shortest(scenario.step),
            shortest(scenario.step * 1e7),
            shortest(args.max_period)
        )));
    }
    let search =
        lowest_control_rate(&scenario, Bounds::default(), args.max_period).map_err(run_error)?;
    let mut out = String::new();
    for t in &search.trials {
        out += &format!(
            "T = {:.4e} s ({:8.2} Hz): {}\n",
            t.period,
            1.0 / t.period,
            t.violation.as_deref().unwrap_or("meets the bounds")
        );
    }
    out += &match search.lowest_rate() {
        Some(hz) => format!(
            "{} ({} gains): lowest control rate meeting the bounds: {hz:.2} Hz (T = {:.4e} s)\n",
            scenario.controller.kind.name(),
            scenario.controller.gains.name(),
            1.0 / hz
        ),
        None => format!(
            "{} ({} gains): fails the bounds even at T = step = {} s\n",
            scenario.controller.kind.name(),
            scenario.controller.gains.name(),
            scenario.step
        ),
    };
    let _ = write!(std::io::stdout(), "{out}");
    Ok(())
}
