//! The convergence figures of `spherebot tune` (PNG and SVG), against the
//! evaluation index: the cost of every evaluation and the best cost so far
//! (`convergence`), and its two parts apart, so that progress shows while
//! failures dominate the cost: the failure rate (`convergence-failures`)
//! and the objective's percentile over the successful runs
//! (`convergence-metric`), each with the value of the best candidate so far.
//! The input is plain numbers per evaluation ([`Evaluation`]): the caller
//! converts the lab's tuning log.

use crate::figure::Convergence;
use crate::render;
use std::path::{Path, PathBuf};

/// One evaluation of a tuning search, as the figures read it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Evaluation {
    /// 0-based, in the order made.
    pub index: usize,
    /// Runs made.
    pub runs: u64,
    /// Failed runs.
    pub failures: u64,
    /// The objective's percentile over the successful runs (infinite when
    /// none succeeded).
    pub metric: f64,
    /// The tuner's cost (lower is better).
    pub cost: f64,
    /// The lowest cost so far, this one included.
    pub best_cost: f64,
}

pub use crate::render::CONVERGENCE_SIZE;

/// Writes `convergence`, `convergence-failures` and `convergence-metric`
/// (`.png` and `.svg`) into `dir` and returns the paths. The cost is the
/// tuner's (failures + exceeded ceilings + m/(1 + m)).
pub fn write_convergence(dir: &Path, evaluations: &[Evaluation]) -> Result<Vec<PathBuf>, String> {
    render::prepare(dir)?;
    let mut written = Vec::new();
    for figure in [
        convergence(evaluations),
        failure_rate(evaluations),
        metric(evaluations),
    ] {
        written.extend(render::write(dir, &figure)?);
    }
    Ok(written)
}

/// (index, value, the best candidate's value so far) of each evaluation
/// with a finite value; "best" is the lowest cost so far.
fn series(ev: &[Evaluation], value: impl Fn(&Evaluation) -> f64) -> Vec<(f64, f64, f64)> {
    let mut best: Option<&Evaluation> = None;
    let mut points = Vec::new();
    for e in ev {
        if best.is_none_or(|b| e.cost < b.cost) {
            best = Some(e);
        }
        let (v, b) = (value(e), best.map_or(f64::NAN, &value));
        if v.is_finite() && b.is_finite() {
            points.push((e.index as f64, v, b));
        }
    }
    points
}

/// An axis of every index (at least 0–1) and values from 0 to 5 % above the largest.
fn figure(
    ev: &[Evaluation],
    stem: &'static str,
    title: &str,
    caption: &str,
    y_label: &'static str,
    points: Vec<(f64, f64, f64)>,
) -> Convergence {
    let x_hi = (ev.len().max(2) - 1) as f64;
    let y_hi = points.iter().map(|c| c.1).fold(0.0, f64::max).max(1e-3) * 1.05;
    Convergence {
        stem,
        title: title.into(),
        caption: caption.into(),
        points,
        x_range: (0.0, x_hi),
        y_range: (0.0, y_hi),
        y_label,
    }
}

/// The cost of each evaluation with a finite cost, and the best cost so far.
pub(crate) fn convergence(ev: &[Evaluation]) -> Convergence {
    let points: Vec<(f64, f64, f64)> = ev
        .iter()
        .filter(|e| e.cost.is_finite())
        .map(|e| (e.index as f64, e.cost, e.best_cost))
        .collect();
    figure(
        ev,
        "convergence",
        "tune: cost of each evaluation",
        "cost = failures + ceilings exceeded + m/(1+m); line: best so far",
        "cost",
        points,
    )
}

/// The failed runs of each evaluation, %.
pub(crate) fn failure_rate(ev: &[Evaluation]) -> Convergence {
    let rate = |e: &Evaluation| 100.0 * e.failures as f64 / e.runs.max(1) as f64;
    figure(
        ev,
        "convergence-failures",
        "tune: failed runs of each evaluation",
        "failed runs, %; line: the best candidate so far",
        "failed runs, %",
        series(ev, rate),
    )
}

/// The objective's percentile over each evaluation's successful runs.
pub(crate) fn metric(ev: &[Evaluation]) -> Convergence {
    figure(
        ev,
        "convergence-metric",
        "tune: objective metric of each evaluation",
        "percentile of the metric over the successful runs; line: the best candidate so far",
        "metric",
        series(ev, |e| e.metric),
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    fn evaluation(index: usize, cost: f64, best_cost: f64) -> Evaluation {
        Evaluation {
            index,
            runs: 10,
            failures: 0,
            metric: 1.0,
            cost,
            best_cost,
        }
    }

    #[test]
    fn non_finite_costs_are_left_out_and_the_axes_cover_the_rest() {
        let ev = [
            evaluation(0, 2.5, 2.5),
            evaluation(1, f64::INFINITY, 2.5),
            evaluation(2, 0.4, 0.4),
            evaluation(3, f64::NAN, 0.4),
        ];
        let c = convergence(&ev);
        assert_eq!(c.points, [(0.0, 2.5, 2.5), (2.0, 0.4, 0.4)]);
        assert_eq!(c.x_range, (0.0, 3.0));
        assert!((c.y_range.1 - 2.5 * 1.05).abs() < 1e-12);
    }

    /// Failures dominate the cost (three, then two): the failure rate and
    /// the metric each show their own progress, with the best candidate's
    /// value as the line.
    #[test]
    fn failure_rate_and_metric_are_drawn_apart() {
        let mut ev = vec![
            evaluation(0, 3.5, 3.5),
            evaluation(1, 2.9, 2.9),
            evaluation(2, 3.2, 2.9),
        ];
        ev[0].failures = 3;
        ev[1].failures = 2;
        ev[2].failures = 3;
        ev[0].metric = 1.0;
        ev[1].metric = 0.9;
        ev[2].metric = f64::INFINITY;
        let f = failure_rate(&ev);
        assert_eq!(
            f.points,
            [(0.0, 30.0, 30.0), (1.0, 20.0, 20.0), (2.0, 30.0, 20.0)]
        );
        let m = metric(&ev);
        // The infinite metric (no successful run) is left out.
        assert_eq!(m.points, [(0.0, 1.0, 1.0), (1.0, 0.9, 0.9)]);
        assert_eq!((f.y_label, m.y_label), ("failed runs, %", "metric"));
    }

    #[test]
    fn no_evaluation_gives_an_empty_figure_with_axes() {
        let c = convergence(&[]);
        assert!(c.points.is_empty());
        assert_eq!(c.x_range, (0.0, 1.0));
        assert!(c.y_range.1 > 0.0);
    }

    /// Written with evaluations (a PNG of the right size), and without
    /// any (saying so).
    #[test]
    fn convergence_is_written_with_and_without_evaluations() {
        let dir =
            std::env::temp_dir().join(format!("spherebot-plot-convergence-{}", std::process::id()));
        let ev: Vec<Evaluation> = (0..20)
            .map(|i| {
                let best = 1.0 / (1.0 + i as f64);
                evaluation(i, if i == 3 { f64::INFINITY } else { best }, best)
            })
            .collect();
        let written = write_convergence(&dir, &ev).unwrap();
        assert_eq!(
            written,
            [
                dir.join("convergence.png"),
                dir.join("convergence.svg"),
                dir.join("convergence-failures.png"),
                dir.join("convergence-failures.svg"),
                dir.join("convergence-metric.png"),
                dir.join("convergence-metric.svg"),
            ]
        );
        let file = std::fs::File::open(&written[0]).unwrap();
        let reader = png::Decoder::new(file).read_info().unwrap();
        let info = reader.info();
        assert_eq!((info.width, info.height), CONVERGENCE_SIZE);
        let svg = std::fs::read_to_string(&written[1]).unwrap();
        assert!(svg.contains("tune: cost of each evaluation"));
        assert!(!svg.contains("no finite data to show"));
        write_convergence(&dir, &[]).unwrap();
        let svg = std::fs::read_to_string(&written[1]).unwrap();
        assert!(svg.contains("no finite data to show"));
        let _ = std::fs::remove_dir_all(&dir);
    }
}
