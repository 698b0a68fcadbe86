//! Tuning gains against a robustness objective over a sweep (`spherebot tune`).
//!
//! A candidate is a value for each tuned gain. It is scored on the SAME
//! sampled robots and sensor seeds as every other candidate (common random
//! numbers: the sweep's seed is fixed, so differences between candidates
//! are differences of the gains, not of the draws). The score is
//! lexicographic — failures first, then a percentile of a metric — folded
//! into one number for the optimiser:
//!
//! ```text
//! cost = failures + violated ceilings + m/(1 + m),   m = percentile/scale ≥ 0
//! ```
//!
//! Since m/(1 + m) < 1, one failure more always costs more than any
//! improvement of the metric. A ceiling (for example the chattering of the
//! preset being improved on) counts like a failure when the median of its
//! metric exceeds it. The optimiser is argmin's Nelder–Mead on the
//! logarithms of the gains (gains are positive and act multiplicatively),
//! clamped to the bounds given.

use argmin::core::{CostFunction, Error, Executor, State};
use argmin::solver::neldermead::NelderMead;
use spherebot_sim::error::shortest;
use std::cell::RefCell;

/// One gain to tune.
#[derive(Clone, Debug, PartialEq)]
pub struct TunedGain {
    /// Its name, as in `[controller.overrides]`.
    pub name: String,
    /// Starting value (> 0).
    pub start: f64,
    /// Bounds, 0 < lower ≤ start ≤ upper.
    pub lower: f64,
    /// See `lower`.
    pub upper: f64,
}

/// A ceiling on the median of a metric over the successful runs.
#[derive(Clone, Debug, PartialEq)]
pub struct Ceiling {
    /// Metric name (a column of `runs.csv`).
    pub metric: String,
    /// The median must not exceed this.
    pub at_most: f64,
}

/// What is minimised.
#[derive(Clone, Debug, PartialEq)]
pub struct Objective {
    /// Metric name (a column of `runs.csv`), e.g. `x1_final_abs`.
    pub metric: String,
    /// Which percentile of it over the successful runs, in [0, 100].
    pub percentile: f64,
    /// Its typical size, the unit of m in the cost.
    pub scale: f64,
    /// Ceilings that count like failures.
    pub ceilings: Vec<Ceiling>,
}

/// The raw result of one candidate's sweep.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Outcome {
    /// Runs made.
    pub runs: u64,
    /// Runs that failed (diverged, faulted, rejected).
    pub failures: u64,
    /// The objective metric of each successful run.
    pub metric: Vec<f64>,
    /// Per ceiling, its metric over the successful runs.
    pub ceilings: Vec<Vec<f64>>,
}

/// The derived metric `bounds_ratio`: max(|x1_final|/5e-3, max|e6| after
/// 6 s/0.5), ≤ 1 exactly when a run meets the bounds of
/// [`crate::control_rate::Bounds`] (so its p90 ≤ 1 means ≥ 90 % within them).
pub const BOUNDS_RATIO: &str = "bounds_ratio";

/// The value of metric `name` of one run's metrics, as a magnitude (signed
/// metrics such as `x1_final` enter by |value|); `bounds_ratio` is derived.
pub fn metric_of(metrics: &spherebot_sim::metrics::Metrics, name: &str) -> Option<f64> {
    if name == BOUNDS_RATIO {
        let b = crate::control_rate::Bounds::default();
        let e6 = metrics.max_abs_e6_after_6s?;
        return Some((metrics.x1_final.abs() / b.x1_final).max(e6 / b.e6_after_6s));
    }
    let v = serde_json::to_value(metrics).ok()?;
    v.get(name)?.as_f64().map(f64::abs)
}

/// True when `name` is a metric [`metric_of`] knows.
pub fn known_metric(name: &str) -> bool {
    name == BOUNDS_RATIO
        || name == spherebot_sim::metrics::DIVERGED
        || spherebot_sim::metrics::METRICS
            .iter()
            .any(|m| m.name == name)
}

/// The [`Outcome`] of a finished sweep for `objective`.
pub fn outcome_of(result: &crate::sweep::SweepResult, objective: &Objective) -> Outcome {
    let ok: Vec<&spherebot_sim::metrics::Metrics> = result
        .runs
        .iter()
        .filter(|r| r.success())
        .filter_map(|r| r.metrics.as_ref())
        .collect();
    let values =
        |name: &str| -> Vec<f64> { ok.iter().filter_map(|m| metric_of(m, name)).collect() };
    Outcome {
        runs: result.runs.len() as u64,
        failures: result.runs.len() as u64 - ok.len() as u64,
        metric: values(&objective.metric),
        ceilings: objective
            .ceilings
            .iter()
            .map(|c| values(&c.metric))
            .collect(),
    }
}

/// One candidate's score.
#[derive(Clone, Debug, PartialEq)]
pub struct Score {
    /// Runs made.
    pub runs: u64,
    /// Failed runs.
    pub failures: u64,
    /// The objective's percentile (infinite when no run succeeded).
    pub metric: f64,
    /// The median of each ceiling's metric.
    pub ceiling_medians: Vec<f64>,
    /// Ceilings exceeded.
    pub violations: u64,
    /// The folded cost (lower is better).
    pub cost: f64,
}

/// The `p`-th percentile (0–100) of `values` by linear interpolation
/// between order statistics; NaN for no values.
pub fn percentile(values: &[f64], p: f64) -> f64 {
    let mut v: Vec<f64> = values.iter().copied().filter(|x| !x.is_nan()).collect();
    if v.is_empty() {
        return f64::NAN;
    }
    v.sort_by(f64::total_cmp);
    let pos = (p / 100.0).clamp(0.0, 1.0) * (v.len() - 1) as f64;
    let (lo, hi) = (pos.floor() as usize, pos.ceil() as usize);
    v[lo] + (v[hi] - v[lo]) * (pos - lo as f64)
}

impl Objective {
    /// The score of `outcome`.
    pub fn score(&self, outcome: &Outcome) -> Score {
        let metric = if outcome.metric.is_empty() {
            f64::INFINITY
        } else {
            percentile(&outcome.metric, self.percentile)
        };
        let ceiling_medians: Vec<f64> = outcome
            .ceilings
            .iter()
            .map(|v| {
                if v.is_empty() {
                    f64::INFINITY
                } else {
                    percentile(v, 50.0)
                }
            })
            .collect();
        let violations = self
            .ceilings
            .iter()
            .zip(&ceiling_medians)
            .filter(|(c, m)| m.is_nan() || **m > c.at_most)
            .count() as u64;
        let m = (metric / self.scale).max(0.0);
        let fraction = if m.is_finite() { m / (1.0 + m) } else { 1.0 };
        Score {
            runs: outcome.runs,
            failures: outcome.failures,
            metric,
            ceiling_medians,
            violations,
            cost: (outcome.failures + violations) as f64 + fraction,
        }
    }
}

/// One evaluation, as logged.
#[derive(Clone, Debug, PartialEq)]
pub struct Evaluation {
    /// 0-based, in the order made.
    pub index: usize,
    /// The candidate's gains, in the order of the tuned gains.
    pub gains: Vec<f64>,
    /// Its score.
    pub score: Score,
    /// The lowest cost so far, this one included.
    pub best_cost: f64,
}

/// The tuning's result.
#[derive(Clone, Debug, PartialEq)]
pub struct TuneResult {
    /// Every evaluation, in order.
    pub evaluations: Vec<Evaluation>,
    /// The index of the best one.
    pub best: usize,
    /// The search was stopped (Ctrl-C) before it ended: the evaluations
    /// are those finished by then.
    pub interrupted: bool,
    /// Candidates the optimiser asked for again (the same gains after
    /// rounding and clamping to the bounds): answered from the log, not run.
    pub duplicates: u64,
    /// Evaluations taken from the log of an earlier search (resumed), not run.
    pub resumed: u64,
}

impl TuneResult {
    /// The best evaluation.
    pub fn best(&self) -> &Evaluation {
        &self.evaluations[self.best]
    }
}

/// Checks one tuned gain's bounds: 0 < lower ≤ start ≤ upper, all finite.
/// The error says what is wrong, not which gain: the caller names it as its
/// user wrote it (the CLI's `--tune k2=…`).
pub fn check_bounds(g: &TunedGain) -> Result<(), String> {
    let ok = [g.start, g.lower, g.upper].iter().all(|v| v.is_finite())
        && g.lower > 0.0
        && g.lower <= g.start
        && g.start <= g.upper;
    if ok {
        Ok(())
    } else {
        Err(format!(
            "needs 0 < lower <= start <= upper, finite (got {} in [{}, {}])",
            shortest(g.start),
            shortest(g.lower),
            shortest(g.upper)
        ))
    }
}

/// The index of the first gain named like an earlier one.
pub fn repeated(gains: &[TunedGain]) -> Option<usize> {
    (0..gains.len()).find(|&i| gains[..i].iter().any(|h| h.name == gains[i].name))
}

/// Checks the tuned gains: at least one, names unique, each's bounds
/// ([`check_bounds`]); the error names the gain.
pub fn validate(gains: &[TunedGain]) -> Result<(), String> {
    if gains.is_empty() {
        return Err("tune: no gain to tune".into());
    }
    for g in gains {
        check_bounds(g).map_err(|e| format!("gain {}: {e}", g.name))?;
    }
    if let Some(i) = repeated(gains) {
        return Err(format!("gain {}: listed twice", gains[i].name));
    }
    Ok(())
}

/// Runs one candidate's sweep: `Ok(None)` when it was stopped (Ctrl-C)
/// before it finished, which ends the search.
pub type Evaluator<'a> = &'a mut dyn FnMut(&[f64]) -> Result<Option<Outcome>, String>;

/// The bits of a candidate's gains: two candidates are the same when these are.
fn key(gains: &[f64]) -> Vec<u64> {
    gains.iter().map(|v| v.to_bits()).collect()
}

struct Problem<'a> {
    gains: &'a [TunedGain],
    objective: &'a Objective,
    evaluate: RefCell<Evaluator<'a>>,
    log: RefCell<Vec<Evaluation>>,
    /// Scores of an earlier search's log, by candidate, not yet replayed.
    known: RefCell<std::collections::HashMap<Vec<u64>, Score>>,
    /// Costs of the candidates already in `log`, by candidate.
    seen: RefCell<std::collections::HashMap<Vec<u64>, f64>>,
    duplicates: RefCell<u64>,
    resumed: RefCell<u64>,
    on_evaluation: RefCell<&'a mut dyn FnMut(&Evaluation)>,
    /// The first candidate that could not be evaluated: argmin's
    /// Nelder–Mead unwraps the costs of its initial simplex, so an `Err`
    /// from `cost` would panic; the error is kept here instead and ends the
    /// search.
    failed: RefCell<Option<String>>,
    /// Set when a candidate's sweep was stopped: nothing more is run.
    interrupted: RefCell<bool>,
}

impl Problem<'_> {
    fn values(&self, u: &[f64]) -> Vec<f64> {
        self.gains
            .iter()
            .zip(u)
            .map(|(g, u)| round_to_6_digits(u.exp()).clamp(g.lower, g.upper))
            .collect()
    }
}

/// `v` rounded to 6 significant digits: gains as a user would write them
/// (exp∘ln does not return 5 exactly), at a resolution far below any effect.
fn round_to_6_digits(v: f64) -> f64 {
    if !(v.is_finite() && v > 0.0) {
        return v;
    }
    // Through the decimal text: a scale 10^(5 − ⌊log10 v⌋) overflows for
    // v below ~1e-303 (and made 1e-320 NaN).
    format!("{v:.5e}").parse().unwrap_or(v)
}

impl CostFunction for Problem<'_> {
    type Param = Vec<f64>;
    type Output = f64;

    fn cost(&self, u: &Vec<f64>) -> Result<f64, Error> {
        if self.failed.borrow().is_some() || *self.interrupted.borrow() {
            // Nothing more is run once a candidate failed or was stopped;
            // the search runs out its iterations at once and `tune` returns
            // the error or what was finished.
            return Ok(f64::INFINITY);
        }
        let values = self.values(u);
        let k = key(&values);
        // The same candidate again (the bounds clamp many points to one):
        // the same cost, without a run or a second line in the log.
        if let Some(&cost) = self.seen.borrow().get(&k) {
            *self.duplicates.borrow_mut() += 1;
            return Ok(cost);
        }
        let known = self.known.borrow_mut().remove(&k);
        let score = match known {
            Some(score) => {
                *self.resumed.borrow_mut() += 1;
                score
            }
            None => match (self.evaluate.borrow_mut())(&values) {
                Ok(Some(o)) => self.objective.score(&o),
                Ok(None) => {
                    *self.interrupted.borrow_mut() = true;
                    return Ok(f64::INFINITY);
                }
                Err(e) => {
                    *self.failed.borrow_mut() = Some(e);
                    return Ok(f64::INFINITY);
                }
            },
        };
        self.seen.borrow_mut().insert(k, score.cost);
        let mut log = self.log.borrow_mut();
        let best_cost = log
            .last()
            .map_or(score.cost, |e: &Evaluation| e.best_cost.min(score.cost));
        let cost = score.cost;
        let e = Evaluation {
            index: log.len(),
            gains: values,
            score,
            best_cost,
        };
        (self.on_evaluation.borrow_mut())(&e);
        log.push(e);
        Ok(cost)
    }
}

/// The most evaluations a search of `gains` tuned for `iterations`
/// iterations makes: the n + 1 of the first simplex, then n + 2 per
/// iteration (a shrink: a reflection, a contraction, n new points).
pub fn max_evaluations(gains: usize, iterations: u64) -> u64 {
    (gains as u64 + 1).saturating_add(iterations.saturating_mul(gains as u64 + 2))
}

/// Minimises the objective over the tuned gains by Nelder–Mead, starting
/// from a simplex of the start values and each gain in turn ×`spread`
/// (clamped to its bounds, and divided instead where the product would
/// pass the upper bound), for at most `iterations` iterations (each one to
/// n + 2 evaluations). `evaluate` runs the candidate's sweep; `on_evaluation`
/// sees every evaluation as it is made (progress, log).
///
/// `known` are the evaluations of an earlier search with the same gains,
/// objective, runs and seed (its log, [`read_log_csv`]): the search is
/// deterministic, so it asks for the same candidates again, and those are
/// taken from `known` instead of being run — a search cut short resumes
/// where it stopped. A candidate asked for twice is run once.
pub fn tune(
    gains: &[TunedGain],
    objective: &Objective,
    spread: f64,
    iterations: u64,
    known: &[Evaluation],
    evaluate: Evaluator<'_>,
    on_evaluation: &mut dyn FnMut(&Evaluation),
) -> Result<TuneResult, String> {
    validate(gains)?;
    if !(spread.is_finite() && spread > 1.0) {
        return Err(format!(
            "tune: spread must be > 1 (got {})",
            shortest(spread)
        ));
    }
    let start: Vec<f64> = gains.iter().map(|g| g.start.ln()).collect();
    let mut simplex = vec![start.clone()];
    for (i, g) in gains.iter().enumerate() {
        let mut v = start.clone();
        let up = g.start * spread;
        v[i] = if up <= g.upper {
            up.ln()
        } else {
            (g.start / spread).max(g.lower).ln()
        };
        simplex.push(v);
    }
    let problem = Problem {
        gains,
        objective,
        evaluate: RefCell::new(evaluate),
        log: RefCell::new(Vec::new()),
        known: RefCell::new(
            known
                .iter()
                .map(|e| (key(&e.gains), e.score.clone()))
                .collect(),
        ),
        seen: RefCell::new(Default::default()),
        duplicates: RefCell::new(0),
        resumed: RefCell::new(0),
        on_evaluation: RefCell::new(on_evaluation),
        failed: RefCell::new(None),
        interrupted: RefCell::new(false),
    };
    let solver = NelderMead::new(simplex)
        .with_sd_tolerance(1e-6)
        .map_err(|e| e.to_string())?;
    let result = Executor::new(problem, solver)
        .configure(|s| s.max_iters(iterations))
        .run()
        .map_err(|e| format!("tune: {e}"))?;
    let problem = result.problem.problem.ok_or("tune: no problem returned")?;
    if let Some(e) = problem.failed.into_inner() {
        return Err(e);
    }
    let _ = result.state.get_best_param();
    let interrupted = problem.interrupted.into_inner();
    let evaluations = problem.log.into_inner();
    let best = evaluations
        .iter()
        .min_by(|a, b| a.score.cost.total_cmp(&b.score.cost))
        .map(|e| e.index)
        .ok_or(if interrupted {
            "tune: interrupted before the first candidate finished"
        } else {
            "tune: nothing was evaluated"
        })?;
    Ok(TuneResult {
        evaluations,
        best,
        interrupted,
        duplicates: problem.duplicates.into_inner(),
        resumed: problem.resumed.into_inner(),
    })
}

/// The header of the evaluation log of [`write_log_csv`].
fn log_header(gains: &[TunedGain], objective: &Objective) -> Vec<String> {
    let mut header = vec!["evaluation".to_string()];
    header.extend(gains.iter().map(|g| g.name.clone()));
    header.extend(["runs".into(), "failures".into()]);
    header.push(format!("p{}_{}", objective.percentile, objective.metric));
    header.extend(
        objective
            .ceilings
            .iter()
            .map(|c| format!("p50_{}", c.metric)),
    );
    header.extend(["violations".into(), "cost".into(), "best_cost".into()]);
    header
}

/// Reads an evaluation log written by [`write_log_csv`] for these gains
/// and objective, each evaluation with `runs` runs (to resume a search with
/// [`tune`]'s `known`). The numbers are read back exactly (they are written
/// in the shortest form that round-trips). An error is one line: the log
/// is of another search (its header or its runs differ), or a cell is not
/// a number.
pub fn read_log_csv(
    text: &str,
    gains: &[TunedGain],
    objective: &Objective,
    runs: u64,
) -> Result<Vec<Evaluation>, String> {
    let mut reader = csv::ReaderBuilder::new()
        .has_headers(true)
        .from_reader(text.as_bytes());
    let expected = log_header(gains, objective);
    let header: Vec<String> = reader
        .headers()
        .map_err(|e| e.to_string())?
        .iter()
        .map(str::to_string)
        .collect();
    if header != expected {
        return Err(format!(
            "its columns are {} where this search writes {}: another search's log",
            header.join(","),
            expected.join(",")
        ));
    }
    let n = gains.len();
    let c = objective.ceilings.len();
    let mut out: Vec<Evaluation> = Vec::new();
    for (line, record) in reader.records().enumerate() {
        let record = record.map_err(|e| e.to_string())?;
        let row = line + 2;
        let number = |i: usize| -> Result<f64, String> {
            record
                .get(i)
                .and_then(|v| v.parse::<f64>().ok())
                .ok_or_else(|| format!("line {row}, column {}: not a number", expected[i]))
        };
        let count = |i: usize| -> Result<u64, String> {
            record
                .get(i)
                .and_then(|v| v.parse::<u64>().ok())
                .ok_or_else(|| format!("line {row}, column {}: not a count", expected[i]))
        };
        let score = Score {
            runs: count(n + 1)?,
            failures: count(n + 2)?,
            metric: number(n + 3)?,
            ceiling_medians: (0..c)
                .map(|j| number(n + 4 + j))
                .collect::<Result<_, _>>()?,
            violations: count(n + 4 + c)?,
            cost: number(n + 5 + c)?,
        };
        if score.runs != runs {
            return Err(format!(
                "line {row}: a candidate of {} runs, where this search runs {runs}",
                score.runs
            ));
        }
        let best_cost = out
            .last()
            .map_or(score.cost, |e| e.best_cost.min(score.cost));
        out.push(Evaluation {
            index: out.len(),
            gains: (1..=n).map(number).collect::<Result<_, _>>()?,
            score,
            best_cost,
        });
    }
    Ok(out)
}

/// The evaluation log as CSV: index, each gain, runs, failures, the
/// metric's percentile, each ceiling's median, violations, cost, best cost.
pub fn write_log_csv<W: std::io::Write>(
    w: W,
    gains: &[TunedGain],
    objective: &Objective,
    evaluations: &[Evaluation],
) -> Result<(), String> {
    let mut out = csv::Writer::from_writer(w);
    out.write_record(log_header(gains, objective))
        .map_err(|e| e.to_string())?;
    for e in evaluations {
        let mut row = vec![e.index.to_string()];
        row.extend(e.gains.iter().map(|v| format!("{v:e}")));
        row.push(e.score.runs.to_string());
        row.push(e.score.failures.to_string());
        row.push(format!("{:e}", e.score.metric));
        row.extend(e.score.ceiling_medians.iter().map(|v| format!("{v:e}")));
        row.push(e.score.violations.to_string());
        row.push(format!("{:e}", e.score.cost));
        row.push(format!("{:e}", e.best_cost));
        out.write_record(&row).map_err(|e| e.to_string())?;
    }
    out.flush().map_err(|e| e.to_string())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn objective() -> Objective {
        Objective {
            metric: "m".into(),
            percentile: 95.0,
            scale: 1.0,
            ceilings: vec![],
        }
    }

    /// One failure more always costs more than any metric improvement.
    #[test]
    fn cost_is_lexicographic() {
        let o = objective();
        let worse_metric = Outcome {
            runs: 10,
            failures: 0,
            metric: vec![1e9; 10],
            ceilings: vec![],
        };
        let one_failure = Outcome {
            runs: 10,
            failures: 1,
            metric: vec![0.0; 9],
            ceilings: vec![],
        };
        assert!(o.score(&worse_metric).cost < o.score(&one_failure).cost);
        assert_eq!(o.score(&one_failure).cost, 1.0);
    }

    #[test]
    fn percentile_interpolates_between_order_statistics() {
        let v = [4.0, 1.0, 3.0, 2.0, 5.0];
        assert_eq!(percentile(&v, 50.0), 3.0);
        assert_eq!(percentile(&v, 0.0), 1.0);
        assert_eq!(percentile(&v, 100.0), 5.0);
        assert_eq!(percentile(&v, 95.0), 4.8);
        assert!(percentile(&[], 50.0).is_nan());
    }

    /// On a smooth synthetic objective with a failure region, Nelder–Mead
    /// finds the minimum (a = 2, b = 0.5) inside the bounds, every evaluation
    /// is logged, and the best cost never rises.
    #[test]
    fn nelder_mead_finds_a_known_minimum() {
        let gains = vec![
            TunedGain {
                name: "a".into(),
                start: 1.0,
                lower: 0.01,
                upper: 100.0,
            },
            TunedGain {
                name: "b".into(),
                start: 1.0,
                lower: 0.01,
                upper: 100.0,
            },
        ];
        let mut evaluate = |v: &[f64]| {
            let (a, b) = (v[0], v[1]);
            // Fails below a = 0.5; metric (ln a − ln 2)² + (ln b − ln 0.5)².
            let failures = u64::from(a < 0.5);
            let m = (a.ln() - 2f64.ln()).powi(2) + (b.ln() - 0.5f64.ln()).powi(2);
            Ok(Some(Outcome {
                runs: 1,
                failures,
                metric: if failures == 0 { vec![m] } else { vec![] },
                ceilings: vec![],
            }))
        };
        let mut seen = 0;
        let r = tune(
            &gains,
            &objective(),
            1.5,
            200,
            &[],
            &mut evaluate,
            &mut |_| seen += 1,
        )
        .unwrap();
        let best = r.best();
        assert_eq!(seen, r.evaluations.len());
        assert!(
            (best.gains[0] - 2.0).abs() < 1e-3 && (best.gains[1] - 0.5).abs() < 1e-3,
            "{best:?}"
        );
        assert!(r
            .evaluations
            .windows(2)
            .all(|w| w[1].best_cost <= w[0].best_cost));
        let mut csv = Vec::new();
        write_log_csv(&mut csv, &gains, &objective(), &r.evaluations).unwrap();
        let text = String::from_utf8(csv).unwrap();
        assert_eq!(text.lines().count(), r.evaluations.len() + 1);
        assert!(text.starts_with("evaluation,a,b,runs,failures,p95_m,violations,cost,best_cost"));
    }

    /// A candidate that cannot be evaluated (e.g. a tuned gain the sweep
    /// also draws) ends the search with its error, not a panic inside the
    /// optimiser, and nothing after it is run.
    #[test]
    fn an_evaluation_error_is_returned_not_a_panic() {
        let gains = vec![TunedGain {
            name: "k1".into(),
            start: 5.0,
            lower: 1.0,
            upper: 20.0,
        }];
        for failing_call in [0, 1, 3] {
            let mut calls = 0;
            let mut evaluate = |v: &[f64]| {
                calls += 1;
                if calls > failing_call {
                    return Err("k1: cannot be fixed".to_string());
                }
                Ok(Some(Outcome {
                    runs: 1,
                    failures: 0,
                    metric: vec![v[0]],
                    ceilings: vec![],
                }))
            };
            let e = tune(
                &gains,
                &objective(),
                1.5,
                10,
                &[],
                &mut evaluate,
                &mut |_| {},
            )
            .unwrap_err();
            assert_eq!(e, "k1: cannot be fixed");
            assert_eq!(calls, failing_call + 1);
        }
    }

    /// A quadratic bowl in (ln k1, ln k2) around (3.9, 0.5), k1 in [1, 4]:
    /// the optimum near k1's upper bound, where the simplex steps past it
    /// and is clamped.
    fn bowl(calls: &mut Vec<Vec<f64>>, v: &[f64]) -> Result<Option<Outcome>, String> {
        calls.push(v.to_vec());
        Ok(Some(Outcome {
            runs: 4,
            failures: 0,
            metric: vec![(v[0].ln() - 3.9f64.ln()).powi(2) + (v[1].ln() - 0.5f64.ln()).powi(2)],
            ceilings: vec![],
        }))
    }

    fn k1() -> Vec<TunedGain> {
        vec![
            TunedGain {
                name: "k1".into(),
                start: 2.0,
                lower: 1.0,
                upper: 4.0,
            },
            TunedGain {
                name: "k2".into(),
                start: 1.0,
                lower: 0.1,
                upper: 10.0,
            },
        ]
    }

    /// A candidate clamped to a bound again is answered from the log: no
    /// candidate runs twice, and the log has each once.
    #[test]
    fn a_duplicate_candidate_is_not_run_again() {
        let mut calls = Vec::new();
        let r = tune(
            &k1(),
            &objective(),
            3.0,
            30,
            &[],
            &mut |v| bowl(&mut calls, v),
            &mut |_| {},
        )
        .unwrap();
        let mut unique = calls.clone();
        unique.sort_by(|a, b| a[0].total_cmp(&b[0]));
        unique.dedup();
        assert_eq!(unique.len(), calls.len(), "{calls:?}");
        assert_eq!(r.evaluations.len(), calls.len());
        assert!(
            r.duplicates > 0,
            "the clamped simplex never repeated itself"
        );
        assert!(calls.iter().all(|v| (1.0..=4.0).contains(&v[0])));
        assert!(r.best().gains[0] > 3.5, "{:?}", r.best());
    }

    /// A search stopped after a few candidates, resumed from its log, asks
    /// for the same candidates, runs only the new ones, and ends where the
    /// uninterrupted search ends.
    #[test]
    fn a_search_resumes_from_its_log() {
        let mut calls = Vec::new();
        let whole = tune(
            &k1(),
            &objective(),
            3.0,
            30,
            &[],
            &mut |v| bowl(&mut calls, v),
            &mut |_| {},
        )
        .unwrap();
        assert!(whole.evaluations.len() >= 8, "{}", whole.evaluations.len());
        // Stopped at the fourth candidate.
        let mut calls = Vec::new();
        let cut = tune(
            &k1(),
            &objective(),
            3.0,
            30,
            &[],
            &mut |v| {
                if calls.len() == 3 {
                    return Ok(None);
                }
                bowl(&mut calls, v)
            },
            &mut |_| {},
        )
        .unwrap();
        assert!(cut.interrupted);
        assert_eq!(cut.evaluations.len(), 3);
        let mut csv = Vec::new();
        write_log_csv(&mut csv, &k1(), &objective(), &cut.evaluations).unwrap();
        let known =
            read_log_csv(std::str::from_utf8(&csv).unwrap(), &k1(), &objective(), 4).unwrap();
        assert_eq!(known, cut.evaluations);
        let mut calls = Vec::new();
        let resumed = tune(
            &k1(),
            &objective(),
            3.0,
            30,
            &known,
            &mut |v| bowl(&mut calls, v),
            &mut |_| {},
        )
        .unwrap();
        assert_eq!(resumed.resumed, 3);
        assert_eq!(calls.len(), whole.evaluations.len() - 3);
        assert_eq!(resumed.evaluations, whole.evaluations);
        // Another search's log is refused.
        let mut other = objective();
        other.percentile = 50.0;
        let e = read_log_csv(std::str::from_utf8(&csv).unwrap(), &k1(), &other, 4).unwrap_err();
        assert!(e.contains("another search's log"), "{e}");
        let e =
            read_log_csv(std::str::from_utf8(&csv).unwrap(), &k1(), &objective(), 5).unwrap_err();
        assert!(e.contains("this search runs 5"), "{e}");
    }

    #[test]
    fn bad_bounds_are_errors_naming_the_gain() {
        let g = vec![TunedGain {
            name: "k1".into(),
            start: 5.0,
            lower: 0.0,
            upper: 10.0,
        }];
        let e = validate(&g).unwrap_err();
        assert!(e.starts_with("gain k1: needs 0 < lower"), "{e}");
        assert_eq!(e, format!("gain k1: {}", check_bounds(&g[0]).unwrap_err()));
    }
}
