//! `spherebot.sweep` and `spherebot.merge`: the sweep of `spherebot sweep`
//! (its runs on all cores, without the GIL), and `spherebot sweep-merge`.
//! A sweep's result is what the CLI writes: the text of runs.csv and of
//! summary.json; [`runs_columns`] reads runs.csv into numpy columns.

use crate::errors::{run_error, scenario_error};
use crate::scenario::Scenario;
use numpy::PyArray1;
use pyo3::prelude::*;
use pyo3::types::{PyBytes, PyDict, PyList};
use spherebot_lab::sweep::{
    check_capacity, merge as merge_shards, record_cells, sweep_runs_on, table_for, Plan, RunsCsv,
    Shard, SweepTable,
};
use spherebot_sim::batch::Engine;
use spherebot_sim::files::{commit_all, commit_set, stage_json, OutputDir, Staged};
use std::io::Write;
use std::path::PathBuf;

/// summary.json's text, as the CLI writes it (pretty JSON and a newline).
fn summary_text(table: &SweepTable) -> PyResult<String> {
    serde_json::to_string_pretty(&table.summary())
        .map(|t| t + "\n")
        .map_err(run_error)
}

/// Runs `runs` runs of `scenario`'s `[sweep]` with `seed` (only shard
/// `shard` = (K, N) of them, when given), `overrides` fixed in every run as
/// the CLI's `--controller` / `--gains` are, on `engine` ("batch" or
/// "scalar", the CLI's `--engine`); returns (runs.csv bytes, summary.json
/// text). The runs go on every core without the GIL; Ctrl-C stops new runs
/// and raises KeyboardInterrupt once the started ones end.
#[pyfunction]
#[pyo3(signature = (scenario, runs, seed=1, shard=None, overrides=None, engine="batch"))]
pub fn sweep<'py>(
    py: Python<'py>,
    scenario: &Bound<'py, PyAny>,
    runs: u64,
    seed: u64,
    shard: Option<(u64, u64)>,
    overrides: Option<&Bound<'py, PyDict>>,
    engine: &str,
) -> PyResult<(Bound<'py, PyBytes>, String)> {
    let engine = Engine::parse(engine).map_err(|e| scenario_error(format!("engine: {e}")))?;
    let scenario = Scenario::coerce(scenario)?;
    let mut sweep = scenario.sweep()?;
    if let Some(d) = overrides {
        for (k, v) in d.iter() {
            let key: String = k.extract()?;
            let value = crate::convert::to_toml(&key, &v)?;
            sweep = sweep
                .with_fixed(&key, value)
                .map_err(|e| scenario_error(format!("{key}: {e}")))?;
        }
    }
    if runs == 0 {
        return Err(scenario_error("runs: must be at least 1 (got 0)"));
    }
    let shard = match shard {
        None => Shard::WHOLE,
        Some((k, n)) => {
            Shard::parse(&format!("{k}/{n}")).map_err(|e| scenario_error(format!("shard: {e}")))?
        }
    };
    // A shard of more shards than runs may hold none: its result is empty
    // but valid, so that the merge of a job array runs (as the CLI's).
    let total = shard.runs_of(runs);
    check_capacity(total, sweep.parameters().len()).map_err(scenario_error)?;
    let sweep = &sweep;
    let done = crate::interrupt::run(py, move |stop| -> Result<_, String> {
        let mut table = table_for(sweep, seed, total);
        table.set_shard(shard, runs);
        let keys = table.keys.clone();
        let fail = |e: std::io::Error| format!("cannot write runs.csv: {e}");
        let mut csv = RunsCsv::new(Vec::new(), &keys).map_err(fail)?;
        sweep_runs_on(
            engine,
            sweep,
            Plan { runs, seed, shard },
            stop,
            &|_| {},
            &|note| eprintln!("note: {note}"),
            &mut |record| {
                let cells = record_cells(&record);
                csv.push(&cells).map_err(fail)?;
                table.push_cells(&cells)
            },
        )?;
        let (bytes, runs_sha256) = csv.finish().map_err(fail)?;
        table.set_runs_checksum(runs_sha256);
        Ok((bytes, table))
    })?;
    let (bytes, table) = done.map_err(run_error)?;
    Ok((PyBytes::new(py, &bytes), summary_text(&table)?))
}

/// Writes runs.csv and summary.json into `dir` as `spherebot sweep` does:
/// the folder locked, both files put in place together.
#[pyfunction]
pub fn write_sweep(dir: PathBuf, runs_csv: &[u8], summary: &str) -> PyResult<()> {
    let out = OutputDir::lock(&dir, "spherebot.Sweep.save").map_err(run_error)?;
    let mut files = Vec::new();
    for (name, bytes) in [("runs.csv", runs_csv), ("summary.json", summary.as_bytes())] {
        let path = out.join(name);
        let mut f = Staged::create(&path).map_err(run_error)?;
        f.writer()
            .write_all(bytes)
            .map_err(|e| run_error(format!("cannot write {}: {e}", path.display())))?;
        files.push(f);
    }
    commit_all(files).map_err(run_error)
}

/// Merges the shard folders `shards` into `out` as `spherebot sweep-merge`
/// does (runs.csv and summary.json; no figures) and returns (runs.csv
/// bytes, summary.json text).
#[pyfunction]
pub fn merge<'py>(
    py: Python<'py>,
    shards: Vec<PathBuf>,
    out: PathBuf,
) -> PyResult<(Bound<'py, PyBytes>, String)> {
    let dir = OutputDir::lock(&out, "spherebot.merge").map_err(run_error)?;
    let (table, runs) = merge_shards(&shards, dir.path()).map_err(scenario_error)?;
    let text = summary_text(&table)?;
    let summary = stage_json(&table.summary(), &dir.join("summary.json")).map_err(run_error)?;
    commit_set(vec![runs, summary], vec![]).map_err(run_error)?;
    let path = dir.join("runs.csv");
    let bytes = std::fs::read(&path)
        .map_err(|e| run_error(format!("cannot read {}: {e}", path.display())))?;
    Ok((PyBytes::new(py, &bytes), text))
}

/// The columns of runs.csv: `run` and `seed` as uint64, `success` as bool,
/// `failure`, `reason` and `diverged` as lists of str, every other column
/// as float64 (an empty cell is NaN) unless a cell is not a number (a
/// swept choice of strings): then a list of str.
#[pyfunction]
pub fn runs_columns<'py>(py: Python<'py>, runs_csv: &[u8]) -> PyResult<Bound<'py, PyDict>> {
    let mut reader = csv::Reader::from_reader(runs_csv);
    let header: Vec<String> = reader
        .headers()
        .map_err(run_error)?
        .iter()
        .map(String::from)
        .collect();
    let mut cells: Vec<Vec<String>> = vec![Vec::new(); header.len()];
    for record in reader.records() {
        let record = record.map_err(run_error)?;
        for (c, v) in cells.iter_mut().zip(record.iter()) {
            c.push(v.to_string());
        }
    }
    let out = PyDict::new(py);
    for (name, column) in header.iter().zip(cells) {
        match name.as_str() {
            "run" | "seed" => {
                let v: Vec<u64> = column.iter().map(|c| c.parse().unwrap_or(0)).collect();
                out.set_item(name, PyArray1::from_vec(py, v))?;
            }
            "success" => {
                let v: Vec<bool> = column.iter().map(|c| c == "true").collect();
                out.set_item(name, PyArray1::from_vec(py, v))?;
            }
            "failure" | "reason" | "diverged" => {
                out.set_item(name, PyList::new(py, column)?)?;
            }
            _ => {
                let numbers: Option<Vec<f64>> = column
                    .iter()
                    .map(|c| {
                        if c.is_empty() {
                            Some(f64::NAN)
                        } else {
                            c.parse().ok()
                        }
                    })
                    .collect();
                match numbers {
                    Some(v) => out.set_item(name, PyArray1::from_vec(py, v))?,
                    None => out.set_item(name, PyList::new(py, column)?)?,
                }
            }
        }
    }
    Ok(out)
}
