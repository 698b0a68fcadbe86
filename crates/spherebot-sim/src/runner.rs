//! The one way every command runs a scenario: the closed loop of
//! [`crate::run`] stepped once, the metrics accumulated at every step, the
//! rows handed to a [`RowSink`] as they are produced (one every
//! `output_period`), so that memory does not grow with a run's length.
//!
//! ```
//! use spherebot_sim::runner::run_scenario;
//! use spherebot_sim::scenario::Scenario;
//! use spherebot_sim::sink::KeptRows;
//!
//! let mut s = Scenario::section4();
//! s.duration = 0.05;
//! let mut rows = KeptRows::new(1000);
//! let run = run_scenario::<f64>(&s, &mut rows).unwrap();
//! assert_eq!(rows.rows().len(), 6); // t = 0, 0.01, ..., 0.05
//! assert!(run.failure().is_none());
//! ```

use crate::error::RunError;
use crate::log::{Row, RunLog};
use crate::metrics::{Accumulator, Metrics};
use crate::run::{simulate_image, simulate_until, Image};
use crate::scenario::{ControllerKind, Scenario};
use crate::sink::{KeptRows, RowSink};
use spherebot_core::Real;
use std::ops::ControlFlow;

/// What one run gave: its counters and divergence, and its metrics.
#[derive(Clone, Debug, PartialEq)]
pub struct RunResult {
    /// Counters and divergence (no rows: they went to the sink).
    pub log: RunLog,
    /// The metrics, accumulated at every step.
    pub metrics: Metrics,
}

/// Why a finished run does not count as a success.
#[derive(Clone, Debug, PartialEq)]
pub enum Failure {
    /// The state became unusable at `t`.
    Diverged(crate::log::Divergence),
    /// The controller held its output at this many samples (non-finite numbers).
    ControllerFaults(u64),
}

impl Failure {
    /// A short name of the kind of failure, without numbers, to count
    /// failures of one kind: `diverged: x3 (balance pendulum angle ζ)`,
    /// `controller faults`.
    pub fn kind(&self) -> String {
        match self {
            Failure::Diverged(d) => format!("diverged: {}", d.cause.variable()),
            Failure::ControllerFaults(_) => "controller faults".into(),
        }
    }
}

impl std::fmt::Display for Failure {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Failure::Diverged(d) => write!(f, "diverged at t = {:.4} s: {}", d.t, d.cause),
            Failure::ControllerFaults(n) => write!(
                f,
                "the controller held its output at {n} samples (non-finite numbers)"
            ),
        }
    }
}

impl RunResult {
    /// Why the run failed, if it did: a divergence first, then controller faults.
    pub fn failure(&self) -> Option<Failure> {
        match &self.log.diverged {
            Some(d) => Some(Failure::Diverged(d.clone())),
            None if self.log.faults > 0 => Some(Failure::ControllerFaults(self.log.faults)),
            None => None,
        }
    }
}

/// The metrics accumulator a scenario calls for: whether its controller
/// estimates Ξ, and the obstacle window from its first pulse.
pub fn accumulator_for(scenario: &Scenario) -> Accumulator {
    let has_estimate = matches!(
        scenario.controller.kind,
        ControllerKind::Uesmc | ControllerKind::Nnsmc
    );
    let acc = Accumulator::new(has_estimate);
    match scenario
        .pulses
        .iter()
        .map(|p| p.start)
        .min_by(f64::total_cmp)
    {
        Some(first) => acc.with_event(first),
        None => acc,
    }
}

/// Runs `scenario` with the controller in `F`: the metrics at every step,
/// every `output_period` a row to `sink`. An error is a run that could not be
/// done (the controller refuses its configuration, or the sink failed), never
/// a divergence, which is a result ([`RunResult::failure`]).
pub fn run_scenario<F: Real>(
    scenario: &Scenario,
    sink: &mut dyn RowSink,
) -> Result<RunResult, RunError> {
    let mut stream = Streamed::new(scenario, sink);
    let run = simulate_until::<F, RunError>(scenario, |row| stream.push(row));
    stream.finish(run)
}

/// Runs a scenario keeping every row in memory (tests and short runs): the
/// log with its rows, and the metrics.
pub fn simulate_with_metrics<F: Real>(scenario: &Scenario) -> Result<(RunLog, Metrics), RunError> {
    let mut rows = KeptRows::all();
    let mut r = run_scenario::<F>(scenario, &mut rows)?;
    r.log.rows = rows.into_rows();
    Ok((r.log, r.metrics))
}

/// [`run_scenario`] with a firmware image in the controller's place
/// ([`crate::run::simulate_image`]): the same plant, Ξ(t), setpoints,
/// rows to `sink` and metrics.
pub fn run_image_scenario(
    scenario: &Scenario,
    image: &mut dyn Image,
    sink: &mut dyn RowSink,
) -> Result<RunResult, RunError> {
    let mut stream = Streamed::new(scenario, sink);
    let run = simulate_image::<RunError>(scenario, image, |row| stream.push(row));
    stream.finish(run)
}

/// A run's rows on their way out: every row to the metrics, every
/// `output_period`'s to the sink; a sink's failure ends the run and is its
/// error.
struct Streamed<'a> {
    acc: Accumulator,
    sink: &'a mut dyn RowSink,
    every: u64,
    k: u64,
}

impl<'a> Streamed<'a> {
    fn new(scenario: &Scenario, sink: &'a mut dyn RowSink) -> Self {
        Self {
            acc: accumulator_for(scenario),
            sink,
            every: (scenario.output_period / scenario.step).round().max(1.0) as u64,
            k: 0,
        }
    }

    fn push(&mut self, row: &Row) -> ControlFlow<RunError> {
        self.acc.push(row);
        if self.k.is_multiple_of(self.every) {
            if let Err(e) = self.sink.push(self.k / self.every, row) {
                return ControlFlow::Break(e);
            }
        }
        self.k += 1;
        ControlFlow::Continue(())
    }

    fn finish(
        self,
        run: Result<(RunLog, Option<RunError>), RunError>,
    ) -> Result<RunResult, RunError> {
        let (log, failed) = run?;
        if let Some(e) = failed {
            return Err(e);
        }
        let mut metrics = self
            .acc
            .finish(log.asin_clamps, log.faults, log.diverged.as_ref());
        metrics.onboard = log.onboard.clone();
        Ok(RunResult { log, metrics })
    }
}
