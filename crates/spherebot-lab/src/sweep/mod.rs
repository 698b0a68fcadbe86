//! Monte-Carlo sweeps: one scenario, many runs, each with some keys drawn
//! from distributions given in the scenario's `[sweep]` table.
//!
//! ```toml
//! [sweep]
//! "robot.shell_mass" = { uniform = [2.4, 3.6] }     # lo, hi
//! "initial.x1" = { normal = [0.1, 0.02] }           # mean, std
//! "reference.velocity" = { choice = [0.3, 0.5, 0.7] }
//! "sensor.seed" = { integer = [0, 1000000] }         # lo, hi, both included
//! ```
//!
//! A key is any dotted path into the scenario document; it is quoted so
//! that TOML keeps it flat (the unquoted form, which TOML nests, is
//! accepted too). A numeric segment indexes an array, e.g.
//! `"disturbance.rolling_friction.2.1"` is the value of the third
//! breakpoint. The sweep knows nothing of the scenario format: for run i it
//! sets every key's sampled value in the TOML document (creating tables as
//! needed), writes the document back and parses it with
//! [`spherebot_sim::scenario::Scenario::from_toml_str`], so every key that parser accepts can be
//! swept, and a sampled value it rejects makes a failed run, not a crash.
//!
//! Distributions, each a one-key inline table:
//!
//! | distribution | parameters | draws |
//! | --- | --- | --- |
//! | `uniform` | `[lo, hi]`, lo ≤ hi | a float in [lo, hi) |
//! | `normal` | `[mean, std]`, std ≥ 0 | a float, mean + std·N(0, 1) |
//! | `integer` | `[lo, hi]`, lo ≤ hi | an integer in [lo, hi], each equally likely |
//! | `choice` | `[v1, v2, …]`, non-empty | one of the values (any TOML values), each equally likely |
//!
//! Sampling is reproducible whatever thread runs what: run i of a sweep
//! with seed S gets the seed [`run_seed`]`(S, i)`, and each key its own
//! generator seeded from that run seed and the key's name, so a run's values
//! depend only on (S, i, key) — not on scheduling, on the number of runs, or
//! on which other keys are swept.
//!
//! Runs go on all cores (rayon), in chunks whose records come out in index
//! order; a run that diverges, whose controller faults, whose sampled
//! scenario is rejected or that panics is a failed [`RunRecord`] with its
//! [`RunFailure`]. `runs.csv` is written row by row; what stays in memory is
//! the [`SweepTable`] (one number per metric and key per run), checked
//! against [`STATISTICS_BUDGET`] before any run.
//!
//! `--shard K/N` runs the indices i with i mod N = K − 1 (seeds and values as
//! in the whole sweep); [`merge()`] reassembles shards into the files of the
//! unsharded sweep.
//!
//! Modules: [`distribution`] (how keys are drawn), [`document`] (the file,
//! its checks, setting keys), [`run`] (running), [`report`] (`runs.csv`,
//! `summary.json`), [`mod@merge`] (shards).

pub mod distribution;
pub mod document;
pub mod error;
pub mod merge;
pub mod report;
pub mod run;

pub use crate::statistics::{percentile, stats, Stats};
pub use distribution::{Distribution, DISTRIBUTIONS};
pub use document::{Parameter, Sweep};
pub use error::SweepError;
pub use merge::merge;
pub use report::{
    check_capacity, csv_header, record_cells, RunsCsv, SweepSummary, SweepTable, STATISTICS_BUDGET,
};
pub use run::{
    in_sweep_run, simulate_metrics_only, sweep_runs, sweep_runs_on, Plan, RunFailure, RunRecord,
    Shard,
};
pub use spherebot_sim::rng::{run_seed, splitmix64, Xoshiro256};

use spherebot_sim::report::Provenance;
use std::sync::atomic::AtomicBool;

/// A sweep held in memory: every finished run's record, in index order,
/// and their table (for tests and small sweeps; the `sweep` command streams).
#[derive(Clone, Debug)]
pub struct SweepResult {
    /// The records.
    pub runs: Vec<RunRecord>,
    /// Their numbers.
    pub table: SweepTable,
}

impl SweepResult {
    /// Runs that finished.
    pub fn completed(&self) -> u64 {
        self.table.completed()
    }

    /// Whether some runs were skipped (Ctrl-C).
    pub fn interrupted(&self) -> bool {
        self.table.interrupted()
    }

    /// Finished runs that succeeded.
    pub fn succeeded(&self) -> u64 {
        self.table.succeeded()
    }

    /// succeeded / completed; `None` without finished runs.
    pub fn success_rate(&self) -> Option<f64> {
        self.table.success_rate()
    }

    /// Writes `runs.csv` ([`csv_header`], then [`record_cells`] of each run).
    pub fn write_runs_csv<W: std::io::Write>(&self, w: W) -> std::io::Result<()> {
        let mut out = RunsCsv::new(w, &self.table.keys)?;
        for r in &self.runs {
            out.push(&record_cells(r))?;
        }
        out.finish().map(|_| ())
    }

    /// `summary.json` ([`SweepTable::summary`]).
    pub fn summary_json(&self) -> serde_json::Value {
        self.table.summary_json()
    }
}

/// An empty table for `sweep` with `seed` and `requested` runs.
pub fn table_for(sweep: &Sweep, seed: u64, requested: u64) -> SweepTable {
    SweepTable::new(
        sweep.central().name.clone(),
        seed,
        sweep.parameters().iter().map(|p| p.key.clone()).collect(),
        sweep
            .parameters()
            .iter()
            .map(|p| p.distribution.describe())
            .collect(),
        requested,
        Provenance::new(sweep.central(), Some(sweep.text().as_bytes()), seed),
    )
}

/// Runs `runs` runs of `sweep` on the current rayon pool (all cores unless
/// called inside `ThreadPool::install`) and keeps them in memory. Before
/// each run starts, `stop` is read: once it is set, the runs not yet started
/// are skipped. After each run, `progress` gets the number finished so far
/// (from any thread, not necessarily in increasing order).
pub fn run_sweep(
    sweep: &Sweep,
    runs: u64,
    seed: u64,
    stop: &AtomicBool,
    progress: &(dyn Fn(u64) + Sync),
) -> SweepResult {
    run_sweep_with(sweep, runs, seed, stop, progress, &simulate_metrics_only)
}

/// [`run_sweep`] on `engine` ([`sweep_runs_on`]; `note` hears of the first
/// feature the batch engine does not cover).
pub fn run_sweep_on(
    engine: spherebot_sim::batch::Engine,
    sweep: &Sweep,
    runs: u64,
    seed: u64,
    stop: &AtomicBool,
    progress: &(dyn Fn(u64) + Sync),
    note: &(dyn Fn(&str) + Sync),
) -> SweepResult {
    let mut result = SweepResult {
        runs: Vec::new(),
        table: table_for(sweep, seed, runs),
    };
    let _ = sweep_runs_on(
        engine,
        sweep,
        Plan {
            runs,
            seed,
            shard: Shard::WHOLE,
        },
        stop,
        progress,
        note,
        &mut |r| {
            result.table.push(&r);
            result.runs.push(r);
            Ok(())
        },
    );
    result
}

/// [`run_sweep`] with the simulation given (tests use one that panics).
pub fn run_sweep_with(
    sweep: &Sweep,
    runs: u64,
    seed: u64,
    stop: &AtomicBool,
    progress: &(dyn Fn(u64) + Sync),
    simulate: &run::Simulate,
) -> SweepResult {
    let mut result = SweepResult {
        runs: Vec::new(),
        table: table_for(sweep, seed, runs),
    };
    let _ = sweep_runs(
        sweep,
        Plan {
            runs,
            seed,
            shard: Shard::WHOLE,
        },
        stop,
        progress,
        simulate,
        &mut |r| {
            result.table.push(&r);
            result.runs.push(r);
            Ok(())
        },
    );
    result
}

#[cfg(test)]
mod tests {
    use super::document::set_path;
    use super::*;
    use serde_json::Value as Json;
    use toml::{Table, Value};

    const SHORT: &str = r#"
name = "t"
duration = 0.01
[sweep]
"robot.shell_mass" = { uniform = [2.4, 3.6] }
"#;

    #[test]
    fn a_panicking_run_is_a_failed_row() {
        let sweep = Sweep::from_toml_str(SHORT).unwrap();
        let stop = AtomicBool::new(false);
        let result = run_sweep_with(&sweep, 3, 1, &stop, &|_| {}, &|s| {
            if s.robot.shell_mass > 0.0 {
                panic!("boom");
            }
            simulate_metrics_only(s)
        });
        assert_eq!(result.completed(), 3);
        assert!(result
            .runs
            .iter()
            .all(|r| !r.success() && r.reason() == "panicked: boom"));
        assert_eq!(result.success_rate(), Some(0.0));
        assert!(!in_sweep_run());
    }

    #[test]
    fn a_stop_before_the_start_skips_every_run() {
        let sweep = Sweep::from_toml_str(SHORT).unwrap();
        let stop = AtomicBool::new(true);
        let result = run_sweep(&sweep, 5, 1, &stop, &|_| {});
        assert_eq!(result.completed(), 0);
        assert!(result.interrupted());
        let j = result.summary_json();
        assert_eq!(j["requested"], 5);
        assert_eq!(j["completed"], 0);
        assert_eq!(j["interrupted"], true);
        assert_eq!(j["success_rate"], Json::Null);
        assert_eq!(j["metrics"]["iae_x1"]["count"], 0);
    }

    #[test]
    fn set_path_creates_tables_and_indexes_arrays() {
        let mut doc: Table = toml::from_str("a = [[0.0, 1.0], [2.0, 3.0]]\nb = 1").unwrap();
        set_path(&mut doc, "x.y.z", Value::Integer(4)).unwrap();
        set_path(&mut doc, "a.1.0", Value::Float(9.0)).unwrap();
        set_path(&mut doc, "top", Value::Boolean(true)).unwrap();
        assert_eq!(doc["x"]["y"]["z"], Value::Integer(4));
        assert_eq!(doc["a"][1][0], Value::Float(9.0));
        assert_eq!(doc["top"], Value::Boolean(true));
        assert!(set_path(&mut doc, "a.2.0", Value::Float(0.0))
            .unwrap_err()
            .contains("not an index below 2"));
        assert!(set_path(&mut doc, "b.c", Value::Float(0.0))
            .unwrap_err()
            .contains("not a table"));
        assert!(set_path(&mut doc, "a..b", Value::Float(0.0)).is_err());
    }

    #[test]
    fn integer_draws_cover_the_range() {
        let d = Distribution::Integer { lo: -2, hi: 2 };
        let mut r = Xoshiro256::new(3);
        let mut seen = [0u32; 5];
        for _ in 0..5000 {
            let Value::Integer(k) = d.sample(&mut r) else {
                panic!()
            };
            seen[(k + 2) as usize] += 1;
        }
        // Each bin expects 1000 with std √(5000·0.2·0.8) ≈ 28: 5 σ is 140.
        assert!(seen.iter().all(|&n| (860..=1140).contains(&n)), "{seen:?}");
        let full = Distribution::Integer {
            lo: i64::MIN,
            hi: i64::MAX,
        };
        full.sample(&mut r);
    }
}
