//! `spherebot.simulate`: one run by the runner every command uses, its rows
//! kept as columns (one `Vec<f64>` per column of trajectory.csv, handed to
//! numpy without copying element by element).

use crate::errors::run_error;
use crate::scenario::Scenario;
use numpy::PyArray1;
use pyo3::prelude::*;
use pyo3::types::PyDict;
use spherebot_sim::error::RunError;
use spherebot_sim::files::Staged;
use spherebot_sim::log::Row;
use spherebot_sim::mcap_log::McapRows;
use spherebot_sim::output::{
    guidance_numbers, trajectory_numbers, TimeStamp, GUIDANCE_HEADER, POSE_HEADER,
    TRAJECTORY_HEADER,
};
use spherebot_sim::report::{MetricsReport, Provenance};
use spherebot_sim::runner::run_scenario;
use spherebot_sim::sink::RowSink;
use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};

/// The rows as columns, in [`TRAJECTORY_HEADER`] order (then the pose of a
/// 3D run, then the guidance columns of a guided one); each number is the
/// one trajectory.csv holds (its time stamp the decimal k·output_period,
/// read back as the CSV reader reads it).
pub struct Columns {
    time: TimeStamp,
    columns: Vec<Vec<f64>>,
    /// (pose, guidance) columns, fixed by the first row as the CSV's header is.
    with_pose: Option<(bool, bool)>,
}

impl Columns {
    /// No rows yet, one every `output_period`.
    pub fn new(output_period: f64) -> Self {
        Self {
            time: TimeStamp::new(output_period),
            columns: vec![Vec::new(); TRAJECTORY_HEADER.len()],
            with_pose: None,
        }
    }

    /// (name, values) of every column.
    pub fn into_named(self) -> Vec<(&'static str, Vec<f64>)> {
        let (pose, guidance) = self.with_pose.unwrap_or((false, false));
        let names = TRAJECTORY_HEADER
            .iter()
            .chain(POSE_HEADER.iter().filter(|_| pose))
            .chain(GUIDANCE_HEADER.iter().filter(|_| guidance));
        names.copied().zip(self.columns).collect()
    }
}

impl RowSink for Columns {
    fn push(&mut self, index: u64, row: &Row) -> Result<(), RunError> {
        let (with_pose, with_guidance) = match self.with_pose {
            Some(kinds) => kinds,
            None => {
                // As trajectory.csv: guidance columns only after a pose.
                let kinds = (
                    row.pose.is_some(),
                    row.pose.is_some() && row.guidance.is_some(),
                );
                let extra = if kinds.0 { POSE_HEADER.len() } else { 0 }
                    + if kinds.1 { GUIDANCE_HEADER.len() } else { 0 };
                self.columns.extend(std::iter::repeat_n(Vec::new(), extra));
                self.with_pose = Some(kinds);
                kinds
            }
        };
        let t: f64 = self.time.at(index).parse().unwrap_or(row.t);
        let numbers = std::iter::once(t).chain(trajectory_numbers(row));
        for (c, v) in self.columns.iter_mut().zip(numbers) {
            c.push(v);
        }
        if with_pose {
            let p = row.pose.map_or([f64::NAN; 4], |p| {
                [p.position[0], p.position[1], p.heading, p.tilt]
            });
            for (c, v) in self.columns[TRAJECTORY_HEADER.len()..].iter_mut().zip(p) {
                c.push(v);
            }
        }
        if with_guidance {
            let g = guidance_numbers(row);
            let from = TRAJECTORY_HEADER.len() + POSE_HEADER.len();
            for (c, v) in self.columns[from..].iter_mut().zip(g) {
                c.push(v);
            }
        }
        Ok(())
    }
}

/// Stops the run at the next row once `stop` is set (Ctrl-C).
struct Stoppable<'a, S> {
    inner: S,
    stop: &'a AtomicBool,
}

impl<S: RowSink> RowSink for Stoppable<'_, S> {
    fn push(&mut self, index: u64, row: &Row) -> Result<(), RunError> {
        if self.stop.load(Ordering::Relaxed) {
            return Err(RunError::Output("interrupted".into()));
        }
        self.inner.push(index, row)
    }
}

/// Runs `scenario` (a `Scenario`) as `spherebot simulate` does, without the
/// GIL, and writes the MCAP file `mcap` when given (complete, or none);
/// returns a dict: `columns` (name → float64 array, trajectory.csv's
/// columns), `metrics` and `provenance` (JSON text, as metrics.json),
/// `failure` (one line, or None), `diverged`, `faults`, `rows`.
#[pyfunction]
#[pyo3(signature = (scenario, mcap=None))]
pub fn simulate<'py>(
    py: Python<'py>,
    scenario: &Bound<'py, PyAny>,
    mcap: Option<PathBuf>,
) -> PyResult<Bound<'py, PyDict>> {
    let scenario = Scenario::coerce(scenario)?;
    let s = &scenario.resolved;
    let mut mcap_file = mcap
        .as_deref()
        .map(Staged::create)
        .transpose()
        .map_err(run_error)?;
    let mcap_name = mcap.as_ref().map(|p| p.display().to_string());
    let outcome = crate::interrupt::run(py, |stop| {
        let viewer = match (&mut mcap_file, &mcap_name) {
            (Some(f), Some(name)) => Some(McapRows::new(
                f.writer(),
                s.output_period,
                s.robot.shell_radius,
                name,
            )?),
            _ => None,
        };
        let mut sink = Stoppable {
            inner: (Columns::new(s.output_period), viewer),
            stop,
        };
        let r = run_scenario::<f64>(s, &mut sink)?;
        let (columns, viewer) = sink.inner;
        viewer.map(McapRows::finish).transpose()?;
        Ok::<_, RunError>((r, columns))
    })?;
    let (result, columns) = outcome.map_err(run_error)?;
    if let Some(f) = mcap_file {
        f.commit().map_err(run_error)?;
    }
    let provenance = Provenance::new(s, Some(scenario.source()), s.sensor.seed);
    let report = serde_json::to_value(MetricsReport::new(provenance.clone(), &result.metrics))
        .map_err(run_error)?;
    let mut metrics = report;
    if let Some(m) = metrics.as_object_mut() {
        m.shift_remove("provenance");
    }
    let out = PyDict::new(py);
    let cols = PyDict::new(py);
    let mut rows = 0;
    for (name, values) in columns.into_named() {
        rows = values.len();
        cols.set_item(name, PyArray1::from_vec(py, values))?;
    }
    out.set_item("columns", cols)?;
    out.set_item("rows", rows)?;
    out.set_item("metrics", metrics.to_string())?;
    out.set_item(
        "provenance",
        serde_json::to_string(&provenance).map_err(run_error)?,
    )?;
    out.set_item(
        "failure",
        result
            .failure()
            .map(|f| spherebot_sim::error::one_line(&f.to_string())),
    )?;
    out.set_item("diverged", result.log.diverged.is_some())?;
    out.set_item("faults", result.metrics.faults)?;
    Ok(out)
}
