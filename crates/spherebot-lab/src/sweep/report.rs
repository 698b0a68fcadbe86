//! What a sweep writes: `runs.csv` (one row per run, streamed), and the
//! [`SweepTable`] of the numbers behind `summary.json` and the figures. Both
//! the sweep and `sweep-merge` build the table from the very cells of
//! `runs.csv`, so a merged sweep's files are those of the unsharded one, byte
//! for byte.

use super::distribution::inline;
use super::run::{RunRecord, Shard};
use crate::statistics::{stats, StatsReport};
use serde::Serialize;
use spherebot_sim::metrics::{DivergedField, METRICS};
use spherebot_sim::report::{Ordered, Provenance};
use toml::Value;

/// The header of `runs.csv`: `run`, `seed`, each swept key, `success`,
/// `failure` (the kind), `reason`, then every metric and `diverged`.
pub fn csv_header(keys: &[String]) -> Vec<String> {
    let mut h = vec!["run".to_string(), "seed".to_string()];
    h.extend(keys.iter().cloned());
    h.extend(["success", "failure", "reason"].map(String::from));
    h.extend(METRICS.iter().map(|m| m.name.to_string()));
    h.push(spherebot_sim::metrics::DIVERGED.to_string());
    h
}

/// A number as in JSON (shortest round-trip form); empty for null or non-finite.
fn number_cell(v: Option<f64>, count: bool) -> String {
    match v {
        Some(x) if count => format!("{}", x as u64),
        Some(x) => serde_json::Number::from_f64(x).map_or_else(String::new, |n| n.to_string()),
        None => String::new(),
    }
}

/// The cells of a run's row of `runs.csv`, in [`csv_header`] order. Numbers
/// at full precision; a null metric (or every metric of a run without
/// metrics) is an empty cell; `diverged` is `false` or the reason.
pub fn record_cells(r: &RunRecord) -> Vec<String> {
    let mut row = vec![r.index.to_string(), r.seed.to_string()];
    row.extend(r.values.iter().map(|v| match v {
        Value::String(s) => s.clone(),
        other => inline(other),
    }));
    row.push(r.success().to_string());
    row.push(r.failure.as_ref().map_or_else(String::new, |f| f.kind()));
    row.push(r.reason());
    for info in METRICS {
        row.push(number_cell(
            r.metrics.as_ref().and_then(|m| (info.value)(m)),
            info.count,
        ));
    }
    row.push(match r.metrics.as_ref().map(|m| &m.diverged) {
        None => String::new(),
        Some(DivergedField::No(_)) => "false".into(),
        Some(DivergedField::Yes { t, reason }) => {
            spherebot_sim::error::one_line(&format!("diverged at t = {t:.4} s: {reason}"))
        }
    });
    row
}

/// A swept key's entry in `summary.json`.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct SweptReport {
    /// As written, e.g. `uniform = [2.4, 3.6]`.
    pub distribution: String,
    /// The statistics of its sampled values over the finished runs.
    #[serde(flatten)]
    pub stats: StatsReport,
}

/// This shard of a sharded sweep, in its `summary.json`.
#[derive(Clone, Debug, PartialEq, Serialize, serde::Deserialize)]
pub struct ShardReport {
    /// K of K/N.
    pub index: u64,
    /// N.
    pub count: u64,
    /// The runs of the whole sweep (`--runs`).
    pub runs: u64,
    /// SHA-256 of the shard's `runs.csv` as written (lower-case hex), so
    /// that `sweep-merge` refuses a file edited since.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub runs_csv_sha256: Option<String>,
}

/// `summary.json` of a sweep.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct SweepSummary {
    /// The scenario's `name`.
    pub scenario: String,
    /// `--seed`.
    pub seed: u64,
    /// Runs asked for (of this shard, for a shard).
    pub requested: u64,
    /// Runs finished.
    pub completed: u64,
    /// Whether Ctrl-C cut the sweep short.
    pub interrupted: bool,
    /// A warning for an interrupted sweep.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub note: Option<String>,
    /// Runs that succeeded.
    pub succeeded: u64,
    /// succeeded / completed; null without finished runs.
    pub success_rate: Option<f64>,
    /// Failed runs by kind, most frequent first.
    pub failures: Ordered<u64>,
    /// Which runs the statistics are over.
    pub metrics_over: String,
    /// The statistics of every metric over the successful runs.
    pub metrics: Ordered<StatsReport>,
    /// The statistics of every swept key over the finished runs.
    pub swept: Ordered<SweptReport>,
    /// Present for one shard of a sharded sweep.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub shard: Option<ShardReport>,
    /// Where the numbers came from.
    pub provenance: Provenance,
}

/// The most bytes the statistics of one sweep may hold (per run: one f64
/// per metric and swept key, one flag): 1 GiB, 4·10⁶ runs of a few keys.
pub const STATISTICS_BUDGET: u64 = 1 << 30;

/// Bytes the statistics of one run take with `keys` swept keys.
pub fn bytes_per_run(keys: usize) -> u64 {
    ((METRICS.len() + keys) * 8 + 1) as u64
}

/// `Err(one line)` when the statistics of `runs` runs with `keys` swept keys
/// would not fit in [`STATISTICS_BUDGET`].
pub fn check_capacity(runs: u64, keys: usize) -> Result<(), String> {
    let per_run = bytes_per_run(keys);
    let most = STATISTICS_BUDGET / per_run;
    if runs > most {
        return Err(format!(
            "--runs {runs}: the statistics of that many runs need {:.1} GiB, more than the {} GiB a sweep may hold (at most {most} runs with {keys} swept keys); run a smaller sweep",
            (runs as f64) * per_run as f64 / (1u64 << 30) as f64,
            STATISTICS_BUDGET >> 30
        ));
    }
    Ok(())
}

/// The numbers of a sweep's finished runs, in index order: what
/// `summary.json` and the figures are made of.
#[derive(Clone, Debug)]
pub struct SweepTable {
    /// The scenario's `name`.
    pub scenario: String,
    /// The seed.
    pub seed: u64,
    /// The swept keys, in column order.
    pub keys: Vec<String>,
    /// The distribution of each key, as written.
    pub distributions: Vec<String>,
    /// Runs asked for.
    pub requested: u64,
    /// The shard, for one shard of a sharded sweep.
    pub shard: Option<ShardReport>,
    /// Where the runs came from.
    pub provenance: Provenance,
    success: Vec<bool>,
    /// Per run: every metric of [`METRICS`] then every key (NaN: null).
    numbers: Vec<f64>,
    failures: Vec<(String, u64)>,
}

impl SweepTable {
    /// An empty table.
    pub fn new(
        scenario: String,
        seed: u64,
        keys: Vec<String>,
        distributions: Vec<String>,
        requested: u64,
        provenance: Provenance,
    ) -> Self {
        Self {
            scenario,
            seed,
            keys,
            distributions,
            requested,
            shard: None,
            provenance,
            success: Vec::new(),
            numbers: Vec::new(),
            failures: Vec::new(),
        }
    }

    fn width(&self) -> usize {
        METRICS.len() + self.keys.len()
    }

    /// Adds the next run from its cells of `runs.csv` ([`record_cells`]).
    pub fn push_cells<S: AsRef<str>>(&mut self, cells: &[S]) -> Result<(), String> {
        let k = self.keys.len();
        if cells.len() != 5 + k + METRICS.len() + 1 {
            return Err(format!(
                "a row of {} cells, not {}",
                cells.len(),
                5 + k + METRICS.len() + 1
            ));
        }
        let cell = |i: usize| cells[i].as_ref();
        let number = |s: &str| s.parse::<f64>().unwrap_or(f64::NAN);
        let success = match cell(2 + k) {
            "true" => true,
            "false" => false,
            other => return Err(format!("success must be true or false (got {other:?})")),
        };
        self.success.push(success);
        if !success {
            let kind = cell(3 + k).to_string();
            match self.failures.iter_mut().find(|(f, _)| *f == kind) {
                Some((_, n)) => *n += 1,
                None => self.failures.push((kind, 1)),
            }
        }
        self.numbers
            .extend((0..METRICS.len()).map(|m| number(cell(5 + k + m))));
        self.numbers.extend((0..k).map(|j| number(cell(2 + j))));
        Ok(())
    }

    /// Adds a finished run.
    pub fn push(&mut self, r: &RunRecord) {
        // Cells this crate wrote always fit its own table.
        let _ = self.push_cells(&record_cells(r));
    }

    /// Runs that finished.
    pub fn completed(&self) -> u64 {
        self.success.len() as u64
    }

    /// Whether some runs were skipped (Ctrl-C).
    pub fn interrupted(&self) -> bool {
        self.completed() < self.requested
    }

    /// Finished runs that succeeded.
    pub fn succeeded(&self) -> u64 {
        self.success.iter().filter(|s| **s).count() as u64
    }

    /// Whether each finished run succeeded.
    pub fn success(&self) -> &[bool] {
        &self.success
    }

    /// succeeded / completed; `None` without finished runs.
    pub fn success_rate(&self) -> Option<f64> {
        (self.completed() > 0).then(|| self.succeeded() as f64 / self.completed() as f64)
    }

    fn column(&self, c: usize) -> impl Iterator<Item = Option<f64>> + '_ {
        let w = self.width();
        (0..self.success.len()).map(move |i| {
            let v = self.numbers[i * w + c];
            (!v.is_nan()).then_some(v)
        })
    }

    /// The metric `name` of each finished run (`None` when null or unknown).
    pub fn metric_values(&self, name: &str) -> Vec<Option<f64>> {
        match METRICS.iter().position(|m| m.name == name) {
            Some(c) => self.column(c).collect(),
            None => vec![None; self.success.len()],
        }
    }

    /// The sampled value of swept key `column` of each finished run, as a
    /// number (`None` when not a number).
    pub fn key_values(&self, column: usize) -> Vec<Option<f64>> {
        self.column(METRICS.len() + column).collect()
    }

    /// `summary.json`: the counts, the failures by kind, [`crate::statistics::Stats`]
    /// of every metric over the successful runs (a run that diverged early
    /// has the metrics of a truncated run, which would pass for good ones)
    /// and of every swept key over the finished runs, and the provenance.
    pub fn summary(&self) -> SweepSummary {
        let mut failures = self.failures.clone();
        failures.sort_by(|a, b| b.1.cmp(&a.1).then_with(|| a.0.cmp(&b.0)));
        let metrics = METRICS
            .iter()
            .enumerate()
            .map(|(c, m)| {
                let ok = self
                    .column(c)
                    .zip(&self.success)
                    .filter_map(|(v, s)| v.filter(|_| *s));
                (m.name.to_string(), StatsReport::from(stats(ok)))
            })
            .collect();
        let swept = self
            .keys
            .iter()
            .enumerate()
            .map(|(j, key)| {
                (
                    key.clone(),
                    SweptReport {
                        distribution: self.distributions[j].clone(),
                        stats: stats(self.key_values(j).into_iter().flatten()).into(),
                    },
                )
            })
            .collect();
        SweepSummary {
            scenario: self.scenario.clone(),
            seed: self.seed,
            requested: self.requested,
            completed: self.completed(),
            interrupted: self.interrupted(),
            note: self.interrupted().then(|| {
                format!(
                    "interrupted: runs.csv and these statistics hold only the {} runs that finished",
                    self.completed()
                )
            }),
            succeeded: self.succeeded(),
            success_rate: self.success_rate(),
            failures: Ordered(failures),
            metrics_over: "successful runs".into(),
            metrics: Ordered(metrics),
            swept: Ordered(swept),
            shard: self.shard.clone(),
            provenance: self.provenance.clone(),
        }
    }

    /// [`SweepTable::summary`] as JSON.
    pub fn summary_json(&self) -> serde_json::Value {
        serde_json::to_value(self.summary()).unwrap_or(serde_json::Value::Null)
    }

    /// Marks the table as shard `shard` of a sweep of `runs` runs.
    pub fn set_shard(&mut self, shard: Shard, runs: u64) {
        self.shard = (shard != Shard::WHOLE).then_some(ShardReport {
            index: shard.index,
            count: shard.count,
            runs,
            runs_csv_sha256: None,
        });
    }

    /// Records the SHA-256 of the shard's `runs.csv` ([`RunsCsv::finish`]);
    /// nothing for a whole sweep.
    pub fn set_runs_checksum(&mut self, sha256: String) {
        if let Some(shard) = &mut self.shard {
            shard.runs_csv_sha256 = Some(sha256);
        }
    }
}

/// A writer that hashes (SHA-256) what it passes on.
struct Hashing<W> {
    inner: W,
    hasher: sha2::Sha256,
}

impl<W: std::io::Write> std::io::Write for Hashing<W> {
    fn write(&mut self, buf: &[u8]) -> std::io::Result<usize> {
        let n = self.inner.write(buf)?;
        sha2::Digest::update(&mut self.hasher, &buf[..n]);
        Ok(n)
    }
    fn flush(&mut self) -> std::io::Result<()> {
        self.inner.flush()
    }
}

/// Writes `runs.csv` row by row, hashing what it writes.
pub struct RunsCsv<W: std::io::Write> {
    out: csv::Writer<Hashing<W>>,
}

impl<W: std::io::Write> RunsCsv<W> {
    /// Writes the header for `keys`.
    pub fn new(w: W, keys: &[String]) -> std::io::Result<Self> {
        let mut out = csv::Writer::from_writer(Hashing {
            inner: w,
            hasher: sha2::Digest::new(),
        });
        out.write_record(csv_header(keys))?;
        Ok(Self { out })
    }

    /// Writes one row's cells.
    pub fn push<S: AsRef<[u8]>>(&mut self, cells: &[S]) -> std::io::Result<()> {
        self.out.write_record(cells).map_err(std::io::Error::other)
    }

    /// Flushes; returns the writer and the SHA-256 (lower-case hex) of
    /// every byte written.
    pub fn finish(self) -> std::io::Result<(W, String)> {
        let hashing = self.out.into_inner().map_err(|e| e.into_error())?;
        let digest = sha2::Digest::finalize(hashing.hasher);
        let hex = digest.iter().map(|b| format!("{b:02x}")).collect();
        Ok((hashing.inner, hex))
    }
}
