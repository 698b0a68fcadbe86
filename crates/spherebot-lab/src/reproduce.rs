//! Section 4 of the paper: UESMC against NNSMC and PID under every gain
//! preset (the paper's two and `robust`), and LQI, run in parallel, with
//! the metrics of each run (the pipeline that writes them is
//! [`crate::comparison`]).

use rayon::prelude::*;
use spherebot_core::Preset;
use spherebot_sim::error::RunError;
use spherebot_sim::metrics::Metrics;
use spherebot_sim::run::RunLog;
use spherebot_sim::runner::run_scenario;
use spherebot_sim::scenario::{ControllerKind, Scenario};
use spherebot_sim::sink::{KeptRows, NoRows, RowSink};

/// The controllers compared in section 4, in the paper's order.
pub const CONTROLLERS: [ControllerKind; 3] = [
    ControllerKind::Uesmc,
    ControllerKind::Nnsmc,
    ControllerKind::Pid,
];

/// One run of the comparison.
#[derive(Clone, Debug)]
pub struct Run {
    /// The controller.
    pub controller: ControllerKind,
    /// The gain preset.
    pub preset: Preset,
    /// Rows every `output_period`, thinned to at most
    /// [`KeptRows::FIGURE_LIMIT`] (evenly) for a long run.
    pub log: RunLog,
    /// Metrics from every step.
    pub metrics: Metrics,
}

impl Run {
    /// `uesmc-paper` and so on: the stem of this run's files.
    pub fn stem(&self) -> String {
        format!("{}-{}", self.controller.name(), self.preset.name())
    }
}

/// The scenario of one pair: `base` with its `[controller]` kind and gains
/// replaced and its overrides dropped.
pub(crate) fn pair(base: &Scenario, preset: Preset, controller: ControllerKind) -> Scenario {
    let mut s = base.clone();
    s.controller.kind = controller;
    s.controller.gains = preset;
    s.controller.overrides.clear();
    s
}

/// Controllers beyond the paper, run once, in the group of the `robust`
/// preset (LQI has no gain of the paper's: its gains are designed).
pub const BEYOND_THE_PAPER: [ControllerKind; 1] = [ControllerKind::Lqi];

/// Every (preset, controller) pair, preset by preset, controllers in paper
/// order, and those of [`BEYOND_THE_PAPER`] with the robust preset.
pub(crate) fn pairs() -> Vec<(Preset, ControllerKind)> {
    Preset::ALL
        .iter()
        .flat_map(|&p| {
            let extra: &[ControllerKind] = if p == Preset::Robust {
                &BEYOND_THE_PAPER
            } else {
                &[]
            };
            CONTROLLERS.iter().chain(extra).map(move |&c| (p, c))
        })
        .collect()
}

/// One pair run, its rows to `sink` and kept for figures.
pub(crate) fn run_pair(
    base: &Scenario,
    preset: Preset,
    controller: ControllerKind,
    sink: &mut dyn RowSink,
) -> Result<Run, RunError> {
    let s = pair(base, preset, controller);
    let mut kept = KeptRows::new(KeptRows::FIGURE_LIMIT);
    let mut r = run_scenario::<f64>(&s, &mut (&mut kept, sink))?;
    r.log.rows = kept.into_rows();
    Ok(Run {
        controller,
        preset,
        log: r.log,
        metrics: r.metrics,
    })
}

/// Runs `base` with every pair of `pairs` (every controller of
/// [`CONTROLLERS`] under every preset, LQI with the robust one; the
/// `[controller]` table is replaced, overrides are dropped), on all cores.
/// The result is ordered preset by preset, controllers in paper order.
pub fn reproduce(base: &Scenario) -> Result<Vec<Run>, RunError> {
    pairs()
        .par_iter()
        .map(|&(preset, controller)| run_pair(base, preset, controller, &mut NoRows))
        .collect()
}
