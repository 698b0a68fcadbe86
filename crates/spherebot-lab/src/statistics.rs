//! Order statistics of a set of numbers: percentiles, mean, extremes.

use serde::Serialize;

/// Order statistics of a set of numbers.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Stats {
    /// 5th percentile.
    pub p5: f64,
    /// Median.
    pub p50: f64,
    /// 95th percentile.
    pub p95: f64,
    /// Arithmetic mean.
    pub mean: f64,
    /// Smallest value.
    pub min: f64,
    /// Largest value.
    pub max: f64,
    /// How many values.
    pub count: usize,
}

/// The `p`-th percentile (0 ≤ p ≤ 100) of `sorted` (ascending, non-empty)
/// by linear interpolation between closest ranks: with n values, the rank
/// h = (n − 1)·p/100 and the result x[⌊h⌋] + (h − ⌊h⌋)·(x[⌊h⌋+1] − x[⌊h⌋])
/// (Hyndman & Fan's type 7, the default of NumPy, R and Excel's
/// PERCENTILE.INC). NaN for an empty slice.
pub fn percentile(sorted: &[f64], p: f64) -> f64 {
    match sorted.len() {
        0 => f64::NAN,
        1 => sorted[0],
        n => {
            let h = (n - 1) as f64 * (p / 100.0).clamp(0.0, 1.0);
            let lo = h.floor() as usize;
            let hi = (lo + 1).min(n - 1);
            sorted[lo] + (h - lo as f64) * (sorted[hi] - sorted[lo])
        }
    }
}

/// The statistics of the finite values among `values` (the mean summed in
/// ascending order, so it does not depend on the order given); `None` if
/// there is none.
pub fn stats(values: impl IntoIterator<Item = f64>) -> Option<Stats> {
    let mut v: Vec<f64> = values.into_iter().filter(|x| x.is_finite()).collect();
    if v.is_empty() {
        return None;
    }
    v.sort_by(f64::total_cmp);
    let mean = v.iter().sum::<f64>() / v.len() as f64;
    Some(Stats {
        p5: percentile(&v, 5.0),
        p50: percentile(&v, 50.0),
        p95: percentile(&v, 95.0),
        mean,
        min: v[0],
        max: v[v.len() - 1],
        count: v.len(),
    })
}

/// [`Stats`] as written in a report: the numbers null when there are none.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct StatsReport {
    /// 5th percentile.
    pub p5: Option<f64>,
    /// Median.
    pub p50: Option<f64>,
    /// 95th percentile.
    pub p95: Option<f64>,
    /// Mean.
    pub mean: Option<f64>,
    /// Smallest.
    pub min: Option<f64>,
    /// Largest.
    pub max: Option<f64>,
    /// How many values.
    pub count: usize,
}

impl From<Option<Stats>> for StatsReport {
    fn from(s: Option<Stats>) -> Self {
        StatsReport {
            p5: s.map(|s| s.p5),
            p50: s.map(|s| s.p50),
            p95: s.map(|s| s.p95),
            mean: s.map(|s| s.mean),
            min: s.map(|s| s.min),
            max: s.map(|s| s.max),
            count: s.map_or(0, |s| s.count),
        }
    }
}
