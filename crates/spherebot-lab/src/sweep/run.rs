//! Running a sweep: run i's values drawn from (seed, i), its scenario run by
//! [`spherebot_sim::runner`], the outcome a [`RunRecord`]. Runs go on all cores in
//! chunks and come out in index order, one at a time, so nothing grows with
//! the number of runs but what the caller keeps.

use super::document::Sweep;
use rayon::prelude::*;
use spherebot_sim::batch::{run_batch, unsupported, Engine};
use spherebot_sim::error::{one_line, RunError};
use spherebot_sim::log::Divergence;
use spherebot_sim::metrics::Metrics;
use spherebot_sim::rng::run_seed;
use spherebot_sim::runner::{run_scenario, Failure, RunResult};
use spherebot_sim::scenario::Scenario;
use spherebot_sim::sink::NoRows;
use std::cell::Cell;
use std::panic::{catch_unwind, AssertUnwindSafe};
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use toml::Value;

/// Why a run of a sweep failed.
#[derive(Clone, Debug, PartialEq)]
pub enum RunFailure {
    /// The state became unusable.
    Diverged(Divergence),
    /// The controller held its output at this many samples.
    ControllerFaults(u64),
    /// The sampled scenario was rejected: `key: problem`.
    Rejected {
        /// The dotted key at fault, when known.
        key: Option<String>,
        /// The whole message.
        message: String,
    },
    /// The controller refused the sampled configuration.
    Config(String),
    /// The run panicked (a bug), with the panic's message.
    Panicked(String),
}

impl RunFailure {
    /// The kind, without numbers, to count failures of one kind:
    /// `diverged: x3 (balance pendulum angle ζ)`, `controller faults`,
    /// `sampled scenario rejected: robot.shell_mass`, `controller
    /// configuration`, `panicked`.
    pub fn kind(&self) -> String {
        match self {
            RunFailure::Diverged(d) => Failure::Diverged(d.clone()).kind(),
            RunFailure::ControllerFaults(n) => Failure::ControllerFaults(*n).kind(),
            RunFailure::Rejected { key: Some(k), .. } => format!("sampled scenario rejected: {k}"),
            RunFailure::Rejected { key: None, .. } => "sampled scenario rejected".into(),
            RunFailure::Config(_) => "controller configuration".into(),
            RunFailure::Panicked(_) => "panicked".into(),
        }
    }
}

impl std::fmt::Display for RunFailure {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let text = match self {
            RunFailure::Diverged(d) => Failure::Diverged(d.clone()).to_string(),
            RunFailure::ControllerFaults(n) => Failure::ControllerFaults(*n).to_string(),
            RunFailure::Rejected { message, .. } => {
                format!("sampled scenario rejected: {message}")
            }
            RunFailure::Config(m) => format!("controller configuration: {m}"),
            RunFailure::Panicked(m) => format!("panicked: {m}"),
        };
        f.write_str(&one_line(&text))
    }
}

/// One finished run.
#[derive(Clone, Debug)]
pub struct RunRecord {
    /// Run index, 0-based.
    pub index: u64,
    /// Its seed, [`run_seed`]`(seed, index)`.
    pub seed: u64,
    /// The sampled values, one per [`Sweep::parameters`].
    pub values: Vec<Value>,
    /// `None` on success.
    pub failure: Option<RunFailure>,
    /// The metrics, unless the sampled scenario was rejected or the run panicked.
    pub metrics: Option<Metrics>,
}

impl RunRecord {
    /// Not diverged, no controller fault, not rejected, no panic.
    pub fn success(&self) -> bool {
        self.failure.is_none()
    }

    /// Empty on success; else why it failed, in words.
    pub fn reason(&self) -> String {
        self.failure
            .as_ref()
            .map_or_else(String::new, |f| f.to_string())
    }
}

/// Part K of N of a sweep (`--shard K/N`): the runs whose index i has
/// i mod N = K − 1. The runs and their seeds are those of the whole sweep,
/// so shards merged in index order are the unsharded sweep.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub struct Shard {
    /// K, 1-based.
    pub index: u64,
    /// N.
    pub count: u64,
}

impl Shard {
    /// The whole sweep (1/1).
    pub const WHOLE: Shard = Shard { index: 1, count: 1 };

    /// Parses `K/N` with 1 ≤ K ≤ N.
    pub fn parse(text: &str) -> Result<Shard, String> {
        let bad = || format!("must be K/N with 1 <= K <= N, e.g. 2/8 (got {text:?})");
        let (k, n) = text.split_once('/').ok_or_else(bad)?;
        let index: u64 = k.trim().parse().map_err(|_| bad())?;
        let count: u64 = n.trim().parse().map_err(|_| bad())?;
        if index == 0 || index > count {
            return Err(bad());
        }
        Ok(Shard { index, count })
    }

    /// Whether run `i` is in this shard.
    pub fn contains(&self, i: u64) -> bool {
        i % self.count == self.index - 1
    }

    /// How many of the runs 0..total are in this shard.
    pub fn runs_of(&self, total: u64) -> u64 {
        let first = self.index - 1;
        if total <= first {
            0
        } else {
            (total - first - 1) / self.count + 1
        }
    }

    /// The indices of this shard among 0..total, ascending.
    pub fn indices(&self, total: u64) -> impl Iterator<Item = u64> {
        (self.index - 1..total).step_by(self.count as usize)
    }
}

impl std::fmt::Display for Shard {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}/{}", self.index, self.count)
    }
}

thread_local! {
    static IN_RUN: Cell<bool> = const { Cell::new(false) };
}

/// Whether this thread is inside a sweep run, where a panic is caught and
/// recorded as a failed run: a panic hook can stay quiet then.
pub fn in_sweep_run() -> bool {
    IN_RUN.with(Cell::get)
}

/// Runs one scenario as a sweep does: an `f64` controller, no rows.
pub fn simulate_metrics_only(scenario: &Scenario) -> Result<RunResult, RunError> {
    run_scenario::<f64>(scenario, &mut NoRows)
}

/// How a sweep runs a scenario (tests substitute one that panics).
pub type Simulate = dyn Fn(&Scenario) -> Result<RunResult, RunError> + Sync;

/// Runs per chunk: runs go in parallel within a chunk, and come out in
/// order at its end (memory for one chunk's records, whatever --runs).
const CHUNK: u64 = 1024;

/// Which runs of a sweep to run: the runs of `shard` among 0..`runs`, drawn
/// with `seed`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Plan {
    /// `--runs`: the runs of the whole sweep.
    pub runs: u64,
    /// `--seed`.
    pub seed: u64,
    /// `--shard`.
    pub shard: Shard,
}

/// Runs the runs of `plan` of `sweep` on the current rayon pool, and hands
/// each finished run to `each` in index order.
/// Before each run starts, `stop` is read: once it is set, the runs not yet
/// started are skipped. After each run, `progress` gets the number finished
/// so far. An error of `each` stops the sweep and is returned.
pub fn sweep_runs(
    sweep: &Sweep,
    plan: Plan,
    stop: &AtomicBool,
    progress: &(dyn Fn(u64) + Sync),
    simulate: &Simulate,
    each: &mut dyn FnMut(RunRecord) -> Result<(), String>,
) -> Result<(), String> {
    let done = AtomicU64::new(0);
    let Plan { runs, seed, shard } = plan;
    let mut indices = shard.indices(runs).peekable();
    while indices.peek().is_some() {
        if stop.load(Ordering::SeqCst) {
            break;
        }
        let chunk: Vec<u64> = indices.by_ref().take(CHUNK as usize).collect();
        let finished: Vec<Option<RunRecord>> = chunk
            .par_iter()
            .map(|&index| {
                if stop.load(Ordering::SeqCst) {
                    return None;
                }
                let record = run_one(sweep, seed, index, simulate);
                progress(done.fetch_add(1, Ordering::SeqCst) + 1);
                Some(record)
            })
            .collect();
        for record in finished.into_iter().flatten() {
            each(record)?;
        }
    }
    Ok(())
}

fn run_one(sweep: &Sweep, seed: u64, index: u64, simulate: &Simulate) -> RunRecord {
    let (record, scenario) = prepare(sweep, seed, index);
    match scenario {
        Some(s) => settle(record, guarded(|| simulate(&s))),
        None => record,
    }
}

/// Run `index`'s record with its sampled values, and its scenario (`None`
/// when rejected, the record saying why).
fn prepare(sweep: &Sweep, seed: u64, index: u64) -> (RunRecord, Option<Scenario>) {
    let mut record = RunRecord {
        index,
        seed: run_seed(seed, index),
        values: sweep.sample(seed, index),
        failure: None,
        metrics: None,
    };
    match sweep.scenario_checked(&record.values) {
        Ok(s) => (record, Some(s)),
        Err((key, message)) => {
            record.failure = Some(RunFailure::Rejected { key, message });
            (record, None)
        }
    }
}

/// `run()` with a panic caught (and [`in_sweep_run`] set meanwhile).
fn guarded<T>(run: impl FnOnce() -> T) -> std::thread::Result<T> {
    IN_RUN.with(|f| f.set(true));
    let outcome = catch_unwind(AssertUnwindSafe(run));
    IN_RUN.with(|f| f.set(false));
    outcome
}

/// The record of a run that went as `outcome` says.
fn settle(
    mut record: RunRecord,
    outcome: std::thread::Result<Result<RunResult, RunError>>,
) -> RunRecord {
    match outcome {
        Ok(Ok(r)) => {
            record.failure = r.failure().map(|f| match f {
                Failure::Diverged(d) => RunFailure::Diverged(d),
                Failure::ControllerFaults(n) => RunFailure::ControllerFaults(n),
            });
            record.metrics = Some(r.metrics);
        }
        Ok(Err(e)) => {
            record.failure = Some(RunFailure::Config(match e {
                RunError::Config(m) | RunError::Output(m) | RunError::Image(m) => m,
            }));
        }
        Err(payload) => {
            let msg = payload
                .downcast_ref::<&str>()
                .map(|s| s.to_string())
                .or_else(|| payload.downcast_ref::<String>().cloned())
                .unwrap_or_else(|| "(no message)".into());
            record.failure = Some(RunFailure::Panicked(one_line(&msg)));
        }
    }
    record
}

/// Runs per task of the batch engine: its lanes refill from these.
const BATCH_GROUP: usize = 32;

/// [`sweep_runs`] on `engine`, with `f64` controllers and no rows, as
/// [`simulate_metrics_only`]. On [`Engine::Batch`], the runs the batch
/// engine covers go in SIMD lanes ([`spherebot_sim::batch`]); the others run on the
/// scalar engine, and `note` is called once with the first feature that
/// sent a run there (`"the 3D plant"`). A batch that panics is run again
/// one run at a time, so that the panicking run is the one recorded.
pub fn sweep_runs_on(
    engine: Engine,
    sweep: &Sweep,
    plan: Plan,
    stop: &AtomicBool,
    progress: &(dyn Fn(u64) + Sync),
    note: &(dyn Fn(&str) + Sync),
    each: &mut dyn FnMut(RunRecord) -> Result<(), String>,
) -> Result<(), String> {
    if engine == Engine::Scalar {
        return sweep_runs(sweep, plan, stop, progress, &simulate_metrics_only, each);
    }
    let done = AtomicU64::new(0);
    let noted = AtomicBool::new(false);
    let Plan { runs, seed, shard } = plan;
    let mut indices = shard.indices(runs).peekable();
    while indices.peek().is_some() {
        if stop.load(Ordering::SeqCst) {
            break;
        }
        let chunk: Vec<u64> = indices.by_ref().take(CHUNK as usize).collect();
        let finished: Vec<Vec<RunRecord>> = chunk
            .par_chunks(BATCH_GROUP)
            .map(|group| {
                if stop.load(Ordering::SeqCst) {
                    return Vec::new();
                }
                let mut records = Vec::with_capacity(group.len());
                let mut lanes = Vec::new();
                for &index in group {
                    let (record, scenario) = prepare(sweep, seed, index);
                    let Some(s) = scenario else {
                        records.push(Some(record));
                        continue;
                    };
                    match unsupported(&s) {
                        None => {
                            lanes.push((records.len(), record, s));
                            records.push(None);
                        }
                        Some(feature) => {
                            if !noted.swap(true, Ordering::SeqCst) {
                                note(feature);
                            }
                            records
                                .push(Some(settle(record, guarded(|| simulate_metrics_only(&s)))));
                        }
                    }
                }
                let list: Vec<&Scenario> = lanes.iter().map(|(_, _, s)| s).collect();
                match guarded(|| run_batch(&list)) {
                    Ok(results) => {
                        for ((at, record, _), r) in lanes.into_iter().zip(results) {
                            records[at] = Some(settle(record, Ok(r)));
                        }
                    }
                    Err(_) => {
                        for (at, record, s) in lanes {
                            records[at] =
                                Some(settle(record, guarded(|| simulate_metrics_only(&s))));
                        }
                    }
                }
                let records: Vec<RunRecord> = records.into_iter().flatten().collect();
                for _ in &records {
                    progress(done.fetch_add(1, Ordering::SeqCst) + 1);
                }
                records
            })
            .collect();
        for record in finished.into_iter().flatten() {
            each(record)?;
        }
    }
    Ok(())
}
