//! Section 4 of the paper: UESMC against NNSMC and PID under every gain
//! preset (the paper's two and `robust`), and LQI, run in parallel, with
//! the metrics of each run (the pipeline that writes them is
//! [`crate::comparison`]); and on the 3D plant the path-following set
//! ([`PATHS`], docs/GUIDANCE.md).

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

/// The path-following set of `reproduce --plant 3d` (docs/GUIDANCE.md):
/// the stems of its scenarios (`scenarios/<stem>.toml`), in order.
pub const PATHS: [&str; 3] = ["guidance-line", "guidance-corner", "guidance-circle"];

/// How long before the end the path set's "last 10 s" column starts, s.
pub const PATH_TAIL: f64 = 10.0;

/// One guided run of the path set.
#[derive(Clone, Debug)]
pub struct PathRun {
    /// The scenario's name (`guidance-line`, …): the stem of its files.
    pub name: String,
    /// The scenario run (for its path and duration).
    pub scenario: Scenario,
    /// Rows every `output_period` (thinned as [`Run::log`]).
    pub log: RunLog,
    /// Metrics from every step.
    pub metrics: Metrics,
}

impl PathRun {
    /// max |cross-track| over the last [`PATH_TAIL`] s of the run (of the
    /// rows kept); `None` without a guided row there.
    pub fn cross_track_max_tail(&self) -> Option<f64> {
        let from = self.scenario.duration - PATH_TAIL;
        self.log
            .rows
            .iter()
            .filter(|r| r.t >= from - 1e-9)
            .filter_map(|r| r.guidance.map(|g| g.cross_track.abs()))
            .fold(None, |m: Option<f64>, e| Some(m.map_or(e, |m| m.max(e))))
    }
}

/// Runs each guided scenario of `scenarios` (on all cores), its rows to
/// the sink of the same index in `sinks` and kept for figures; in the
/// order given, each with its sink back. Errors: a scenario without
/// `[guidance]`, a run's error.
pub fn follow_paths<S: RowSink + Send>(
    scenarios: &[Scenario],
    sinks: Vec<S>,
) -> Result<Vec<(PathRun, S)>, RunError> {
    if let Some(s) = scenarios.iter().find(|s| s.guidance.is_none()) {
        return Err(RunError::Output(format!(
            "{}: the path set needs a [guidance] table",
            s.name
        )));
    }
    if sinks.len() != scenarios.len() {
        return Err(RunError::Output(format!(
            "the path set has {} scenarios and {} sinks",
            scenarios.len(),
            sinks.len()
        )));
    }
    scenarios
        .par_iter()
        .zip(sinks)
        .map(|(s, mut out)| {
            let mut kept = KeptRows::new(KeptRows::FIGURE_LIMIT);
            let mut r = run_scenario::<f64>(s, &mut (&mut kept, &mut out))?;
            r.log.rows = kept.into_rows();
            let run = PathRun {
                name: s.name.clone(),
                scenario: s.clone(),
                log: r.log,
                metrics: r.metrics,
            };
            Ok((run, out))
        })
        .collect()
}

/// The path set's table in Markdown (m, rad; a dash for a value the run
/// has not): cross-track of the true pose against the path, the heading
/// error, the progress along the path, the pose estimate's final error and
/// the shaft's tilt.
pub fn paths_markdown(runs: &[PathRun]) -> String {
    let cell = |v: Option<f64>| v.map_or("—".to_string(), |v| format!("{v:.3}"));
    let mut md = String::from(
        "\n## Path following (3D plant, [guidance])\n\n\
         Cross-track is the true pose (px, py) against the path (docs/GUIDANCE.md).\n\n\
         | path | cross-track RMS (m) | max (m) | max after 15 s (m) | max, last 10 s (m) \
         | heading error RMS (rad) | progress (m) | pose estimate error (m) \
         | tilt max after 6 s (rad) | diverged |\n\
         |---|---|---|---|---|---|---|---|---|---|\n",
    );
    for r in runs {
        let p = r.metrics.path.as_ref();
        let diverged = r
            .log
            .diverged
            .as_ref()
            .map_or("no".to_string(), |d| format!("at {} s", d.t));
        md += &format!(
            "| {} | {} | {} | {} | {} | {} | {} | {} | {} | {diverged} |\n",
            r.name,
            cell(p.and_then(|p| p.cross_track_rms)),
            cell(p.and_then(|p| p.cross_track_max)),
            cell(p.and_then(|p| p.cross_track_max_after_15s)),
            cell(r.cross_track_max_tail()),
            cell(p.and_then(|p| p.heading_error_rms)),
            cell(p.and_then(|p| p.path_progress)),
            cell(p.and_then(|p| p.pose_error_final)),
            cell(p.and_then(|p| p.tilt_max_after_6s)),
        );
    }
    md
}
