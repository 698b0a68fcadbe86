//! The lowest control rate at which a controller still meets the bounds of
//! section 4 (docs/ROBUSTNESS.md) on a scenario, found by bisection over the control
//! period (a whole multiple of the RK4 step).

use spherebot_sim::error::RunError;
use spherebot_sim::metrics::{DivergedField, Metrics};
use spherebot_sim::runner::run_scenario;
use spherebot_sim::scenario::Scenario;
use spherebot_sim::sink::NoRows;

/// What "still works" means: the section-4 bounds for the
/// corrected preset on section 4.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Bounds {
    /// |x1(end)| ≤ this, rad.
    pub x1_final: f64,
    /// max |x6 − θ̇d| over t ≥ 6 s ≤ this, rad/s.
    pub e6_after_6s: f64,
}

impl Default for Bounds {
    /// |x1(20 s)| ≤ 5e-3 rad, |x6 − 0.5| ≤ 0.5 rad/s for t ≥ 6 s.
    fn default() -> Self {
        Self {
            x1_final: 5e-3,
            e6_after_6s: 0.5,
        }
    }
}

impl Bounds {
    /// `None` when `m` meets the bounds, else why not.
    pub fn violation(&self, m: &Metrics) -> Option<String> {
        if let DivergedField::Yes { t, reason } = &m.diverged {
            return Some(format!("diverged at t = {t:.3} s: {reason}"));
        }
        // A NaN metric fails the bound too.
        if m.x1_final.is_nan() || m.x1_final.abs() > self.x1_final {
            return Some(format!(
                "|x1_final| = {:.3e} > {:.1e} rad",
                m.x1_final.abs(),
                self.x1_final
            ));
        }
        match m.max_abs_e6_after_6s {
            None => {
                return Some("the run ends before 6 s: the velocity bound cannot be checked".into())
            }
            Some(e6) if e6.is_nan() || e6 > self.e6_after_6s => {
                return Some(format!(
                    "max |e6| after 6 s = {e6:.3e} > {} rad/s",
                    self.e6_after_6s
                ))
            }
            Some(_) => {}
        }
        None
    }
}

/// One tried control period.
#[derive(Clone, Debug, PartialEq)]
pub struct Trial {
    /// Control period, s.
    pub period: f64,
    /// `None` if the bounds held, else why not.
    pub violation: Option<String>,
}

/// The result of a search.
#[derive(Clone, Debug, PartialEq)]
pub struct RateSearch {
    /// The longest control period that met the bounds (None: not even the
    /// shortest tried), s.
    pub longest_period: Option<f64>,
    /// Every period tried, in the order tried.
    pub trials: Vec<Trial>,
}

impl RateSearch {
    /// The lowest control rate that met the bounds, Hz.
    pub fn lowest_rate(&self) -> Option<f64> {
        self.longest_period.map(|p| 1.0 / p)
    }
}

/// Bisects the control period T = k·step over k ∈ [1, ⌊max_period/step⌋] for
/// the longest T whose run of `scenario` meets `bounds`. Assumes that a
/// controller that works at T works at every shorter period (bisection
/// cannot see a window of failure between passing periods); it ends on a
/// passing k whose k + 1 failed (or k = k_max), and every run is in `trials`.
pub fn lowest_control_rate(
    scenario: &Scenario,
    bounds: Bounds,
    max_period: f64,
) -> Result<RateSearch, RunError> {
    let mut trials = Vec::new();
    let mut attempt = |k: u64| -> Result<bool, RunError> {
        let mut s = scenario.clone();
        s.control_period = k as f64 * s.step;
        let violation = bounds.violation(&run_scenario::<f64>(&s, &mut NoRows)?.metrics);
        let ok = violation.is_none();
        trials.push(Trial {
            period: s.control_period,
            violation,
        });
        Ok(ok)
    };
    // At most 10⁷ candidate periods (also keeps k_max + 1 from overflowing).
    let k_max = ((max_period / scenario.step).floor().min(1e7) as u64).max(1);
    if !attempt(1)? {
        return Ok(RateSearch {
            longest_period: None,
            trials,
        });
    }
    let (mut good, mut bad) = (1u64, k_max + 1);
    if attempt(k_max)? {
        good = k_max;
    } else {
        bad = k_max;
    }
    while bad - good > 1 {
        let mid = good + (bad - good) / 2;
        if attempt(mid)? {
            good = mid;
        } else {
            bad = mid;
        }
    }
    Ok(RateSearch {
        longest_period: Some(good as f64 * scenario.step),
        trials,
    })
}
