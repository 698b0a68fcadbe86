//! Metrics of one run, accumulated at every integration step (not from the
//! CSV rows), written as `metrics.json`.
//!
//! Integrals (IAE, total variation) use the trapezoid rule over the steps.

use crate::log::{Divergence, Row};
use serde::Serialize;

/// Half-width of the band around x1d (`[reference] lean`) used for `settle_x1`, rad.
pub const X1_BAND: f64 = 0.01;
/// Half-width of the band around θ̇d used for `settle_e6`, as a fraction of |θ̇d|.
pub const E6_BAND_FRACTION: f64 = 0.05;
/// The time after which the `_after_6s` metrics are taken: the first friction ramp (section 4).
pub const RAMP_START: f64 = 6.0;

/// `diverged` in `metrics.json`: `false`, or the time and reason.
#[derive(Clone, Debug, PartialEq, Serialize)]
#[serde(untagged)]
pub enum DivergedField {
    /// The run went through (always `false`).
    No(bool),
    /// The run stopped early.
    Yes {
        /// When, s.
        t: f64,
        /// Why.
        reason: String,
    },
}

/// The metrics of one run, SI units; `None` is written as `null`.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Metrics {
    /// ∫|e1| dt, e1 = x1 − x1d(t) (x1d of `[reference] lean`, 0 by default), rad·s.
    pub iae_x1: f64,
    /// x1 at the end, rad.
    pub x1_final: f64,
    /// min x1, rad.
    pub x1_min: f64,
    /// max x1, rad.
    pub x1_max: f64,
    /// Time after which |x1 − x1d| ≤ 0.01 rad for good (its last entry into
    /// the band); 0 if it never left; null if it is outside at the end.
    pub settle_x1: Option<f64>,
    /// ∫|e6| dt with e6 = x6 − θ̇d(t), rad.
    pub iae_e6: f64,
    /// ∫_{t ≥ 6 s} |e6| dt, rad; null if the run ended before 6 s.
    pub iae_e6_after_6s: Option<f64>,
    /// e6 at the end, rad/s.
    pub e6_final: f64,
    /// max_{t ≥ 6 s} |e6|, rad/s; null if the run ended before 6 s.
    pub max_abs_e6_after_6s: Option<f64>,
    /// As `settle_x1`, for |e6| ≤ 5 % of |θ̇d|, s.
    pub settle_e6: Option<f64>,
    /// x3 − x3* at the end, x3* the equilibrium angle of (16) with the TRUE Ξx, rad.
    pub x3_err_final: f64,
    /// x7 − x7* at the end (true Ξy), rad.
    pub x7_err_final: f64,
    /// ∫|x3 − x3*| dt, rad·s.
    pub iae_x3_err: f64,
    /// ∫|x7 − x7*| dt, rad·s.
    pub iae_x7_err: f64,
    /// Ξ̂x − Ξx at the end, N·m (null without an estimator).
    pub xi_x_err_final: Option<f64>,
    /// Ξ̂y − Ξy at the end, N·m.
    pub xi_y_err_final: Option<f64>,
    /// ∫|Ξ̂x − Ξx| dt, N·m·s.
    pub iae_xi_x_err: Option<f64>,
    /// ∫|Ξ̂y − Ξy| dt, N·m·s.
    pub iae_xi_y_err: Option<f64>,
    /// max |Ξ̂y − Ξy|, N·m.
    pub max_abs_xi_y_err: Option<f64>,
    /// max |τx|, N·m.
    pub max_abs_tau_x: f64,
    /// max |τy|, N·m.
    pub max_abs_tau_y: f64,
    /// Total variation of τx per second, Σ|Δτx| / duration, N·m/s: the chattering measure.
    pub tv_tau_x: f64,
    /// Total variation of τy per second, N·m/s.
    pub tv_tau_y: f64,
    /// The obstacle's effect on the balance (the headline number of section
    /// 5): the deviation of x1 from its straight-line course at t0,
    /// x1 − (x1(t0) + x2(t0)·(t − t0)), of largest magnitude over
    /// [t0, t0 + 3 s], t0 the start of the first disturbance pulse, rad; null
    /// without pulses. The extrapolation removes a slow drift that was there
    /// before the obstacle (PID's creeping offset).
    pub obstacle_x1_peak: Option<f64>,
    /// The deepest shell-rate dip there: min e6 over [t0, t0 + 3 s], rad/s.
    pub obstacle_e6_min: Option<f64>,
    /// Controller samples at which the asin guard of (16) fired.
    pub asin_clamps: u64,
    /// Controller samples at which the output was held.
    pub faults: u64,
    /// The path of a 3D run (absent from `metrics.json` on the decoupled
    /// plant; the path metrics of [`METRICS`]).
    #[serde(flatten, skip_serializing_if = "Option::is_none")]
    pub path: Option<PathMetrics>,
    /// `false`, or the time and reason the run stopped.
    pub diverged: DivergedField,
    /// The on-board chain's errors (`[hardware]`, `[estimation]`); left out
    /// of the file when both are off, so the paper's runs write what they did.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub onboard: Option<crate::onboard::OnboardReport>,
}

/// The path of a 3D run against the commanded straight line along the
/// initial heading (+x) through the start.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct PathMetrics {
    /// The length of the path of the shell's centre, m.
    pub path_length: f64,
    /// ψ at the end (the heading drift from the commanded +x), rad.
    pub heading_final: f64,
    /// max |ψ|, rad.
    pub heading_max: f64,
    /// ψ at the end per metre of path, rad/m (0 for no path).
    pub heading_drift_per_metre: f64,
    /// y at the end minus y at the start: the lateral deviation from the line, m.
    pub lateral_deviation_final: f64,
    /// max |y − y(0)|, m.
    pub lateral_deviation_max: f64,
    /// max |λ|, the shaft's tilt, rad.
    pub tilt_max: f64,
    /// max |λ| over t ≥ 6 s, rad; null if the run ended before 6 s.
    pub tilt_max_after_6s: Option<f64>,
    /// Path following only (`[guidance]`, null otherwise): the RMS of the
    /// true pose's cross-track error from the path, m.
    pub cross_track_rms: Option<f64>,
    /// max |cross-track error|, m.
    pub cross_track_max: Option<f64>,
    /// max |cross-track error| over t ≥ 15 s, m (null for a shorter run).
    pub cross_track_max_after_15s: Option<f64>,
    /// The RMS of the true heading minus the path's tangent, rad.
    pub heading_error_rms: Option<f64>,
    /// The arc length along the path at the end, m.
    pub path_progress: Option<f64>,
    /// |estimated − true| position at the end, m.
    pub pose_error_final: Option<f64>,
    /// Estimated minus true heading at the end, rad.
    pub heading_estimate_error_final: Option<f64>,
}

/// The time after which `cross_track_max_after_15s` is taken, s: the
/// start-up transient (lean loop, speed ramp, approach) is over.
pub const GUIDANCE_SETTLE: f64 = 15.0;

/// What [`Accumulator`] keeps of a guided run.
#[derive(Clone, Copy, Debug, Default)]
pub(crate) struct GuidanceAccumulator {
    samples: u64,
    cross_track_square: f64,
    heading_error_square: f64,
    cross_track_max: f64,
    after: Option<f64>,
    last: Option<(crate::log::GuidanceRow, [f64; 2], f64)>,
}

/// What [`Accumulator`] keeps of the path.
#[derive(Clone, Copy, Debug)]
pub(crate) struct PathAccumulator {
    pub(crate) start: [f64; 2],
    pub(crate) last: [f64; 2],
    pub(crate) length: f64,
    pub(crate) heading_max: f64,
    pub(crate) lateral_max: f64,
    pub(crate) tilt_max: f64,
    pub(crate) tilt_max_after: Option<f64>,
}

/// One number of [`Metrics`]: its name (the key of `metrics.json`, the
/// column of `runs.csv`), unit, meaning and value. [`METRICS`] is the one
/// list the CSV columns, JSON keys, `summary.md` and docs/METRICS.md come from.
#[derive(Clone, Copy, Debug)]
pub struct MetricInfo {
    /// The key, e.g. `iae_x1`.
    pub name: &'static str,
    /// SI unit, `-` for a count.
    pub unit: &'static str,
    /// What it measures, one sentence.
    pub meaning: &'static str,
    /// Its value in a run's metrics (`None`: null); counts as exact floats.
    pub value: fn(&Metrics) -> Option<f64>,
    /// Whether it is a count (written as an integer).
    pub count: bool,
    /// Whether it is a path metric of a 3D run ([`PathMetrics`]): absent
    /// from a decoupled run's `metrics.json` and comparison summaries, an
    /// empty cell in `runs.csv`, null statistics in a sweep's `summary.json`.
    pub path: bool,
    /// Whether it is a path-following metric: null unless the run follows
    /// a path (`[guidance]`).
    pub guided: bool,
}

macro_rules! metric {
    ($name:ident, $unit:expr, $meaning:expr, opt) => {
        MetricInfo {
            name: stringify!($name),
            unit: $unit,
            meaning: $meaning,
            value: |m| m.$name,
            count: false,
            path: false,
            guided: false,
        }
    };
    ($name:ident, $unit:expr, $meaning:expr, num) => {
        MetricInfo {
            name: stringify!($name),
            unit: $unit,
            meaning: $meaning,
            value: |m| Some(m.$name),
            count: false,
            path: false,
            guided: false,
        }
    };
    ($name:ident, $unit:expr, $meaning:expr, count) => {
        MetricInfo {
            name: stringify!($name),
            unit: $unit,
            meaning: $meaning,
            value: |m| Some(m.$name as f64),
            count: true,
            path: false,
            guided: false,
        }
    };
    ($name:ident, $unit:expr, $meaning:expr, guided) => {
        MetricInfo {
            name: stringify!($name),
            unit: $unit,
            meaning: $meaning,
            value: |m| m.path.and_then(|p| p.$name),
            count: false,
            path: true,
            guided: true,
        }
    };
    ($name:ident, $unit:expr, $meaning:expr, path) => {
        MetricInfo {
            name: stringify!($name),
            unit: $unit,
            meaning: $meaning,
            value: |m| m.path.map(|p| p.$name),
            count: false,
            path: true,
            guided: false,
        }
    };
}

/// Every numeric metric, in the order of `metrics.json` (`diverged`, not a
/// number, follows them; see [`METRIC_NAMES`]): the one table the columns
/// of `runs.csv`, the statistics of a sweep's `summary.json`, the rows of
/// `summary.md` and docs/METRICS.md come from. The path metrics (last)
/// apply to 3D runs only.
pub const METRICS: [MetricInfo; 42] = [
    metric!(iae_x1, "rad·s", "∫|e1| dt, e1 = x1 − x1d(t) (x1d of [reference] lean, 0 by default).", num),
    metric!(x1_final, "rad", "x1 at the end.", num),
    metric!(x1_min, "rad", "The smallest x1.", num),
    metric!(x1_max, "rad", "The largest x1.", num),
    metric!(settle_x1, "s", "Time after which |x1 − x1d| ≤ 0.01 rad for good (its last entry into the band); 0 if it never left; null if outside at the end.", opt),
    metric!(iae_e6, "rad", "∫|e6| dt, e6 = x6 − θ̇d(t).", num),
    metric!(iae_e6_after_6s, "rad", "∫|e6| dt over t ≥ 6 s (the friction ramps); null if the run ended before 6 s.", opt),
    metric!(e6_final, "rad/s", "e6 at the end.", num),
    metric!(max_abs_e6_after_6s, "rad/s", "max |e6| over t ≥ 6 s; null if the run ended before 6 s.", opt),
    metric!(settle_e6, "s", "As settle_x1, for |e6| ≤ 5 % of |θ̇d|.", opt),
    metric!(x3_err_final, "rad", "x3 − x3* at the end, x3* the equilibrium angle of (16) with the true Ξx.", num),
    metric!(x7_err_final, "rad", "x7 − x7* at the end, with the true Ξy.", num),
    metric!(iae_x3_err, "rad·s", "∫|x3 − x3*| dt.", num),
    metric!(iae_x7_err, "rad·s", "∫|x7 − x7*| dt.", num),
    metric!(xi_x_err_final, "N·m", "Ξ̂x − Ξx at the end; null without an estimator.", opt),
    metric!(xi_y_err_final, "N·m", "Ξ̂y − Ξy at the end; null without an estimator.", opt),
    metric!(iae_xi_x_err, "N·m·s", "∫|Ξ̂x − Ξx| dt; null without an estimator.", opt),
    metric!(iae_xi_y_err, "N·m·s", "∫|Ξ̂y − Ξy| dt; null without an estimator.", opt),
    metric!(max_abs_xi_y_err, "N·m", "max |Ξ̂y − Ξy|; null without an estimator.", opt),
    metric!(max_abs_tau_x, "N·m", "max |τx|.", num),
    metric!(max_abs_tau_y, "N·m", "max |τy|.", num),
    metric!(tv_tau_x, "N·m/s", "Total variation of τx per second, Σ|Δτx| / duration: the chattering measure.", num),
    metric!(tv_tau_y, "N·m/s", "Total variation of τy per second.", num),
    metric!(obstacle_x1_peak, "rad", "Largest deviation of x1 from its straight-line course x1(t0) + x2(t0)·(t − t0) over [t0, t0 + 3 s], t0 the start of the first pulse (section 5's headline number); null without pulses or for a run that diverged.", opt),
    metric!(obstacle_e6_min, "rad/s", "The deepest shell-rate dip min e6 over [t0, t0 + 3 s]; null as obstacle_x1_peak.", opt),
    metric!(asin_clamps, "-", "Controller samples at which the asin guard of (16) fired.", count),
    metric!(faults, "-", "Controller samples at which the output was held (non-finite numbers).", count),
    metric!(path_length, "m", "3D plant only: the length of the path of the shell's centre.", path),
    metric!(heading_final, "rad", "3D plant only: the heading ψ at the end, the drift from the commanded +x (ψ: the direction ⟂ the shaft's horizontal projection, from +x towards +y, unwrapped: continuous from 0, a robot that turned round once reads near ±2π).", path),
    metric!(heading_max, "rad", "3D plant only: max |ψ| (unwrapped).", path),
    metric!(heading_drift_per_metre, "rad/m", "3D plant only: heading_final / path_length (0 for no path).", path),
    metric!(lateral_deviation_final, "m", "3D plant only: y at the end minus y at the start, the deviation from the commanded line along +x through the start.", path),
    metric!(lateral_deviation_max, "m", "3D plant only: max |y − y(0)|.", path),
    metric!(tilt_max, "rad", "3D plant only: max |λ|, the main shaft's tilt out of the horizontal (what the box IMU sees; x1 is a rolling coordinate).", path),
    MetricInfo {
        name: "tilt_max_after_6s",
        unit: "rad",
        meaning: "3D plant only: max |λ| over t ≥ 6 s, once a start from switch-on has settled; null if the run ended before 6 s.",
        value: |m| m.path.and_then(|p| p.tilt_max_after_6s),
        count: false,
        path: true,
        guided: false,
    },
    metric!(cross_track_rms, "m", "Path following only ([guidance]; null otherwise): the RMS over the run of the true pose's distance from the path (trajectory.csv px, py against the path itself).", guided),
    metric!(cross_track_max, "m", "Path following only: the largest distance from the path.", guided),
    metric!(cross_track_max_after_15s, "m", "Path following only: the largest distance from the path over t ≥ 15 s (after the start-up); null for a shorter run.", guided),
    metric!(heading_error_rms, "rad", "Path following only: the RMS of the true heading minus the path's tangent at the projection, in (−π, π].", guided),
    metric!(path_progress, "m", "Path following only: the arc length along the path at the end (on a circle, from the start's bearing, turns counted).", guided),
    metric!(pose_error_final, "m", "Path following only: the distance between the position the guidance law was given (dead reckoning through [estimation], else the truth) and the true one at the end.", guided),
    metric!(heading_estimate_error_final, "rad", "Path following only: the heading the law was given minus the true heading at the end (both unwrapped).", guided),
];

/// docs/METRICS.md: every metric of [`METRICS`] with its unit and meaning
/// (a test checks that the file is this text).
pub fn metrics_markdown() -> String {
    let mut out = String::from(
        "# Metrics\n\n\
         Every run's numbers, as keys of `metrics.json`, columns of a sweep's \
         `runs.csv` (after `run, seed`, the swept keys and `success, failure, \
         reason`), rows of `summary.md` and entries of a sweep's `summary.json`. \
         They are accumulated at every integration step (not from the CSV rows); \
         integrals use the trapezoid rule. `null` (an empty CSV cell) means the \
         metric does not apply to the run. The metrics marked \"3D plant only\" \
         (`[plant] kind = \"3d\"`, docs/PLANT3D.md) are absent from a decoupled \
         run's `metrics.json` and comparison summaries (so those of \
         `spherebot reproduce` stay as they were), empty cells in its \
         `runs.csv` row and null statistics in a sweep of decoupled runs.\n\n\
         This page is generated from the metric table in \
         `crates/spherebot-sim/src/metrics.rs` (`METRICS`); a test fails when \
         it drifts (`SPHEREBOT_BLESS=1 cargo test --release -p spherebot-sim \
         --test docs` rewrites it).\n\n\
         | metric | unit | meaning |\n|---|---|---|\n",
    );
    for m in METRICS {
        out += &format!(
            "| `{}` | {} | {} |\n",
            m.name,
            m.unit,
            m.meaning.replace('|', "\\|")
        );
    }
    out += &format!(
        "| `{DIVERGED}` | - | `false`, or the time and reason the run stopped early (in `runs.csv`: the reason). |\n"
    );
    out
}

/// The last key of `metrics.json` and column of `runs.csv`: `false`, or the
/// time and reason the run stopped.
pub const DIVERGED: &str = "diverged";

/// The window after the first pulse over which the obstacle metrics are taken, s.
pub const OBSTACLE_WINDOW: f64 = 3.0;

/// The keys every run's `metrics.json` has, in order: the metrics of
/// [`METRICS`] but the path metrics, then `diverged` (a 3D run's file has
/// the path metrics before `diverged`).
pub const METRIC_NAMES: [&str; 28] = [
    "iae_x1",
    "x1_final",
    "x1_min",
    "x1_max",
    "settle_x1",
    "iae_e6",
    "iae_e6_after_6s",
    "e6_final",
    "max_abs_e6_after_6s",
    "settle_e6",
    "x3_err_final",
    "x7_err_final",
    "iae_x3_err",
    "iae_x7_err",
    "xi_x_err_final",
    "xi_y_err_final",
    "iae_xi_x_err",
    "iae_xi_y_err",
    "max_abs_xi_y_err",
    "max_abs_tau_x",
    "max_abs_tau_y",
    "tv_tau_x",
    "tv_tau_y",
    "obstacle_x1_peak",
    "obstacle_e6_min",
    "asin_clamps",
    "faults",
    "diverged",
];

/// ∫|v| dt by the trapezoid rule over samples that arrive one by one.
#[derive(Clone, Copy, Debug, Default)]
pub struct Iae {
    pub(crate) last: Option<(f64, f64)>,
    /// The integral so far.
    pub value: f64,
}

impl Iae {
    /// Adds the sample v(t).
    pub fn push(&mut self, t: f64, v: f64) {
        let a = v.abs();
        if let Some((t0, a0)) = self.last {
            self.value += 0.5 * (a0 + a) * (t - t0);
        }
        self.last = Some((t, a));
    }
}

/// The time after which |v| ≤ band for good.
#[derive(Clone, Copy, Debug, Default)]
pub struct Settle {
    /// Time of the first sample inside the band after the last one outside.
    pub(crate) entered: Option<f64>,
    pub(crate) outside_now: bool,
}

impl Settle {
    /// Adds the sample v(t).
    pub fn push(&mut self, t: f64, v: f64, band: f64) {
        let outside = v.abs() > band;
        if outside {
            self.entered = None;
        } else if self.outside_now || self.entered.is_none() {
            self.entered = Some(t);
        }
        self.outside_now = outside;
    }

    /// The settling time; `None` if outside at the last sample.
    pub fn time(&self) -> Option<f64> {
        if self.outside_now {
            None
        } else {
            self.entered
        }
    }
}

/// Builds [`Metrics`] from the rows of every integration step.
#[derive(Clone, Debug)]
pub struct Accumulator {
    pub(crate) has_estimate: bool,
    pub(crate) start: Option<f64>,
    pub(crate) last: Option<Row>,
    pub(crate) iae_x1: Iae,
    pub(crate) x1_range: (f64, f64),
    pub(crate) settle_x1: Settle,
    pub(crate) iae_e6: Iae,
    pub(crate) iae_e6_after: Iae,
    /// max |e6| since 6 s; None until a sample at t ≥ 6 s.
    pub(crate) max_e6_after: Option<f64>,
    pub(crate) settle_e6: Settle,
    pub(crate) iae_x3: Iae,
    pub(crate) iae_x7: Iae,
    pub(crate) iae_xi: [Iae; 2],
    pub(crate) max_xi_y: f64,
    pub(crate) max_tau: [f64; 2],
    pub(crate) tv_tau: [f64; 2],
    /// t0 of the obstacle metrics, and x1(t0), the peak and the dip once seen.
    pub(crate) event: Option<f64>,
    /// (x1(t0), x2(t0)).
    pub(crate) event_x1: Option<(f64, f64)>,
    pub(crate) event_peak: f64,
    pub(crate) event_dip: f64,
    pub(crate) path: Option<PathAccumulator>,
    pub(crate) guidance: Option<GuidanceAccumulator>,
}

impl Accumulator {
    /// For a run whose rows carry their setpoint (x1d, θ̇d);
    /// `has_estimate` is false for controllers without an estimator (PID, none).
    pub fn new(has_estimate: bool) -> Self {
        Self {
            has_estimate,
            start: None,
            last: None,
            iae_x1: Iae::default(),
            x1_range: (f64::INFINITY, f64::NEG_INFINITY),
            settle_x1: Settle::default(),
            iae_e6: Iae::default(),
            iae_e6_after: Iae::default(),
            max_e6_after: None,
            settle_e6: Settle::default(),
            iae_x3: Iae::default(),
            iae_x7: Iae::default(),
            iae_xi: [Iae::default(); 2],
            max_xi_y: 0.0,
            max_tau: [0.0; 2],
            tv_tau: [0.0; 2],
            event: None,
            event_x1: None,
            event_peak: 0.0,
            event_dip: f64::INFINITY,
            path: None,
            guidance: None,
        }
    }

    /// Also measures the response to an event (an obstacle) starting at `t0`.
    pub fn with_event(mut self, t0: f64) -> Self {
        self.event = Some(t0);
        self
    }

    /// Adds one integration step's row.
    pub fn push(&mut self, r: &Row) {
        let t = r.t;
        self.start.get_or_insert(t);
        let x1 = r.x[0];
        let e1 = x1 - r.setpoint[0];
        self.iae_x1.push(t, e1);
        self.x1_range = (self.x1_range.0.min(x1), self.x1_range.1.max(x1));
        self.settle_x1.push(t, e1, X1_BAND);
        let [_, velocity] = r.setpoint;
        let e6 = r.x[5] - velocity;
        self.iae_e6.push(t, e6);
        if t >= RAMP_START {
            self.iae_e6_after.push(t, e6);
            self.max_e6_after = Some(self.max_e6_after.unwrap_or(0.0).max(e6.abs()));
        }
        let band = E6_BAND_FRACTION * velocity.abs();
        self.settle_e6.push(t, e6, band);
        self.iae_x3.push(t, r.x[2] - r.true_reference[0]);
        self.iae_x7.push(t, r.x[6] - r.true_reference[1]);
        for i in 0..2 {
            self.iae_xi[i].push(t, r.estimate[i] - r.disturbance[i]);
            self.max_tau[i] = self.max_tau[i].max(r.torque[i].abs());
            if let Some(prev) = &self.last {
                self.tv_tau[i] += (r.torque[i] - prev.torque[i]).abs();
            }
        }
        self.max_xi_y = self.max_xi_y.max((r.estimate[1] - r.disturbance[1]).abs());
        if let Some(t0) = self.event {
            if t >= t0 && t <= t0 + OBSTACLE_WINDOW {
                let (x1_0, x2_0) = *self.event_x1.get_or_insert((x1, r.x[1]));
                let deviation = x1 - (x1_0 + x2_0 * (t - t0));
                if deviation.abs() > self.event_peak.abs() {
                    self.event_peak = deviation;
                }
                self.event_dip = self.event_dip.min(e6);
            }
        }
        if let Some(pose) = &r.pose {
            let p = pose.position;
            let acc = self.path.get_or_insert(PathAccumulator {
                start: p,
                last: p,
                length: 0.0,
                heading_max: 0.0,
                lateral_max: 0.0,
                tilt_max: 0.0,
                tilt_max_after: None,
            });
            acc.length += (p[0] - acc.last[0]).hypot(p[1] - acc.last[1]);
            acc.last = p;
            acc.heading_max = acc.heading_max.max(pose.heading.abs());
            acc.lateral_max = acc.lateral_max.max((p[1] - acc.start[1]).abs());
            acc.tilt_max = acc.tilt_max.max(pose.tilt.abs());
            if t >= RAMP_START {
                acc.tilt_max_after = Some(acc.tilt_max_after.unwrap_or(0.0).max(pose.tilt.abs()));
            }
            if let Some(g) = &r.guidance {
                let a = self.guidance.get_or_insert_with(Default::default);
                let e = g.cross_track;
                a.samples += 1;
                a.cross_track_square += e * e;
                a.heading_error_square += g.heading_error * g.heading_error;
                a.cross_track_max = a.cross_track_max.max(e.abs());
                if t >= GUIDANCE_SETTLE {
                    a.after = Some(a.after.unwrap_or(0.0).max(e.abs()));
                }
                a.last = Some((*g, p, pose.heading));
            }
        }
        self.last = Some(*r);
    }

    /// The metrics, with the run's counters and divergence.
    pub fn finish(&self, asin_clamps: u64, faults: u64, diverged: Option<&Divergence>) -> Metrics {
        let last = self.last.unwrap_or(Row {
            x: [f64::NAN; 8],
            ..Row::zero(0.0)
        });
        let span = last.t - self.start.unwrap_or(0.0);
        let per_second = |v: f64| if span > 0.0 { v / span } else { 0.0 };
        let est = |v: f64| self.has_estimate.then_some(v);
        Metrics {
            iae_x1: self.iae_x1.value,
            x1_final: last.x[0],
            x1_min: self.x1_range.0,
            x1_max: self.x1_range.1,
            settle_x1: self.settle_x1.time(),
            iae_e6: self.iae_e6.value,
            iae_e6_after_6s: self.max_e6_after.map(|_| self.iae_e6_after.value),
            e6_final: last.x[5] - last.setpoint[1],
            max_abs_e6_after_6s: self.max_e6_after,
            settle_e6: self.settle_e6.time(),
            x3_err_final: last.x[2] - last.true_reference[0],
            x7_err_final: last.x[6] - last.true_reference[1],
            iae_x3_err: self.iae_x3.value,
            iae_x7_err: self.iae_x7.value,
            xi_x_err_final: est(last.estimate[0] - last.disturbance[0]),
            xi_y_err_final: est(last.estimate[1] - last.disturbance[1]),
            iae_xi_x_err: est(self.iae_xi[0].value),
            iae_xi_y_err: est(self.iae_xi[1].value),
            max_abs_xi_y_err: est(self.max_xi_y),
            max_abs_tau_x: self.max_tau[0],
            max_abs_tau_y: self.max_tau[1],
            tv_tau_x: per_second(self.tv_tau[0]),
            tv_tau_y: per_second(self.tv_tau[1]),
            // A run that diverged has no obstacle score (its window is cut
            // short, or never reached): null, not the 0 of an untouched peak.
            obstacle_x1_peak: self
                .event_x1
                .filter(|_| diverged.is_none())
                .map(|_| self.event_peak),
            obstacle_e6_min: self
                .event_x1
                .filter(|_| diverged.is_none())
                .map(|_| self.event_dip),
            asin_clamps,
            faults,
            diverged: match diverged {
                None => DivergedField::No(false),
                Some(d) => DivergedField::Yes {
                    t: d.t,
                    reason: d.reason(),
                },
            },
            path: self.path.map(|a| {
                let heading = last.pose.map_or(0.0, |p| p.heading);
                PathMetrics {
                    path_length: a.length,
                    heading_final: heading,
                    heading_max: a.heading_max,
                    heading_drift_per_metre: if a.length > 0.0 {
                        heading / a.length
                    } else {
                        0.0
                    },
                    lateral_deviation_final: a.last[1] - a.start[1],
                    lateral_deviation_max: a.lateral_max,
                    tilt_max: a.tilt_max,
                    tilt_max_after_6s: a.tilt_max_after,
                    ..self.guided()
                }
            }),
            onboard: None,
        }
    }
}

impl Accumulator {
    /// The path-following part of [`PathMetrics`] (every field null without guidance).
    fn guided(&self) -> PathMetrics {
        let g = self.guidance.filter(|g| g.samples > 0);
        let n = g.map_or(1.0, |g| g.samples as f64);
        let last = g.and_then(|g| g.last);
        PathMetrics {
            path_length: 0.0,
            heading_final: 0.0,
            heading_max: 0.0,
            heading_drift_per_metre: 0.0,
            lateral_deviation_final: 0.0,
            lateral_deviation_max: 0.0,
            tilt_max: 0.0,
            tilt_max_after_6s: None,
            cross_track_rms: g.map(|g| (g.cross_track_square / n).sqrt()),
            cross_track_max: g.map(|g| g.cross_track_max),
            cross_track_max_after_15s: g.and_then(|g| g.after),
            heading_error_rms: g.map(|g| (g.heading_error_square / n).sqrt()),
            path_progress: last.map(|(r, _, _)| r.progress),
            pose_error_final: last
                .map(|(r, p, _)| (r.estimated[0] - p[0]).hypot(r.estimated[1] - p[1])),
            heading_estimate_error_final: last.map(|(r, _, h)| r.estimated[2] - h),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn samples(h: f64, end: f64) -> impl Iterator<Item = f64> {
        (0..=((end / h).round() as usize)).map(move |k| k as f64 * h)
    }

    /// ∫₀² |t − 1| dt = 1 exactly (the trapezoid rule is exact on each linear
    /// piece when a sample falls on the kink at t = 1).
    #[test]
    fn iae_of_a_ramp_is_exact() {
        let mut iae = Iae::default();
        for t in samples(0.01, 2.0) {
            iae.push(t, t - 1.0);
        }
        assert!((iae.value - 1.0).abs() < 1e-12, "{}", iae.value);
    }

    /// A step of height 2 at t = 1 on [0, 3]: IAE = 4 up to one step's
    /// trapezoid at the jump (h·2/2); settles (into |v| ≤ 0.01) never — it
    /// ends outside; a step down to 0 settles at the step.
    #[test]
    fn step_iae_and_settling() {
        let h = 1e-3;
        let mut iae = Iae::default();
        let mut up = Settle::default();
        let mut down = Settle::default();
        for t in samples(h, 3.0) {
            let v = if t >= 1.0 - 1e-12 { 2.0 } else { 0.0 };
            iae.push(t, v);
            up.push(t, v, 0.01);
            down.push(t, 2.0 - v, 0.01);
        }
        assert!((iae.value - 4.0).abs() <= h + 1e-9, "{}", iae.value);
        assert_eq!(up.time(), None);
        assert!((down.time().unwrap() - 1.0).abs() <= h);
    }

    /// e^(−t/τ): IAE over [0, T] is τ(1 − e^(−T/τ)); it enters |v| ≤ 0.01 at τ ln 100.
    #[test]
    fn decaying_exponential_iae_and_settling() {
        let tau = 0.7;
        let h = 1e-4;
        let end = 10.0;
        let mut iae = Iae::default();
        let mut settle = Settle::default();
        for t in samples(h, end) {
            let v = (-t / tau).exp();
            iae.push(t, v);
            settle.push(t, v, 0.01);
        }
        let exact = tau * (1.0 - (-end / tau).exp());
        // Trapezoid error h²/12·∫|v''| = h²/(12τ) ≈ 1.2e-9.
        assert!((iae.value - exact).abs() < 2e-9, "{} vs {exact}", iae.value);
        let ts = tau * 100f64.ln();
        assert!(
            (settle.time().unwrap() - ts).abs() <= h,
            "{:?} vs {ts}",
            settle.time()
        );
    }

    /// An obstacle at t0 = 1 s on a drifting x1 = 0.2 + 0.01 t: the bump
    /// −0.05·sin(2π(t − 1)) on [1, 1.5) peaks at −0.05 at t = 1.25 once the
    /// drift (x2 = 0.01) is extrapolated out; e6 dips to −0.3 there. An earlier,
    /// larger excursion (before t0) and a later one (after t0 + 3 s) do not count.
    #[test]
    fn obstacle_metrics_measure_only_the_window() {
        let mut acc = Accumulator::new(true).with_event(1.0);
        for t in samples(1e-3, 6.0) {
            let bump = if (1.0..1.5).contains(&t) {
                (std::f64::consts::TAU * (t - 1.0)).sin()
            } else {
                0.0
            };
            let outside = if (0.5..=4.5).contains(&t) { 0.0 } else { 1.0 };
            let mut x = [0.0; 8];
            x[0] = 0.2 + 0.01 * t - 0.05 * bump + outside;
            x[1] = 0.01;
            x[5] = 0.5 - 0.3 * bump - outside;
            acc.push(&Row {
                x,
                setpoint: [0.0, 0.5],
                ..Row::zero(t)
            });
        }
        let m = acc.finish(0, 0, None);
        assert!(
            (m.obstacle_x1_peak.unwrap() + 0.05).abs() < 1e-9,
            "{:?}",
            m.obstacle_x1_peak
        );
        assert!(
            (m.obstacle_e6_min.unwrap() + 0.3).abs() < 1e-9,
            "{:?}",
            m.obstacle_e6_min
        );
        assert_eq!(
            Accumulator::new(true).finish(0, 0, None).obstacle_x1_peak,
            None
        );
    }

    /// A run that ends before the first ramp has no "after 6 s" metrics (null,
    /// not a perfect 0).
    #[test]
    fn after_6s_metrics_are_null_for_a_short_run() {
        let mut acc = Accumulator::new(true);
        for t in samples(0.01, 1.0) {
            let mut x = [0.0; 8];
            x[5] = 3.0;
            acc.push(&Row {
                x,
                setpoint: [0.0, 0.5],
                ..Row::zero(t)
            });
        }
        let m = acc.finish(0, 0, None);
        assert_eq!(m.max_abs_e6_after_6s, None);
        assert_eq!(m.iae_e6_after_6s, None);
        assert!((m.iae_e6 - 2.5).abs() < 1e-9);
    }

    /// The metric table, METRIC_NAMES and the JSON keys are one list: a
    /// decoupled run's keys are the table's but the path metrics, a 3D
    /// run's (rows with a pose) all of them, in the table's order, and
    /// every value is the table's.
    #[test]
    fn the_metric_table_names_every_json_key() {
        let names: Vec<&str> = METRICS
            .iter()
            .filter(|m| !m.path)
            .map(|m| m.name)
            .chain([DIVERGED])
            .collect();
        assert_eq!(names, METRIC_NAMES);
        // The path metrics come last in the table, as in the 3D file.
        assert!(METRICS.iter().skip_while(|m| !m.path).all(|m| m.path));
        let mut acc = Accumulator::new(true);
        acc.push(&Row::zero(0.0));
        let m = acc.finish(3, 4, None);
        let json = serde_json::to_value(&m).unwrap();
        let keys: Vec<&String> = json.as_object().unwrap().keys().collect();
        assert_eq!(keys, METRIC_NAMES);
        for info in METRICS {
            assert_eq!(json[info.name].as_f64(), (info.value)(&m), "{}", info.name);
        }
        let mut acc = Accumulator::new(true);
        for (k, (x, y, heading)) in [(0.0, 0.0, 0.0), (3.0, 4.0, 0.1), (3.0, 1.0, -0.4)]
            .into_iter()
            .enumerate()
        {
            acc.push(&Row {
                pose: Some(crate::log::Pose {
                    position: [x, y],
                    heading,
                    tilt: 0.1 * k as f64,
                }),
                ..Row::zero(k as f64)
            });
        }
        let m = acc.finish(0, 0, None);
        let json = serde_json::to_value(&m).unwrap();
        let keys: Vec<&str> = json
            .as_object()
            .unwrap()
            .keys()
            .map(String::as_str)
            .collect();
        let all: Vec<&str> = METRICS.iter().map(|m| m.name).chain([DIVERGED]).collect();
        assert_eq!(keys, all);
        for info in METRICS {
            assert_eq!(json[info.name].as_f64(), (info.value)(&m), "{}", info.name);
        }
        // The path: 5 m then 3 m; heading −0.4 at the end over 8 m; y ends at 1, peaks at 4.
        let p = m.path.unwrap();
        assert_eq!(
            (p.path_length, p.heading_final, p.heading_max),
            (8.0, -0.4, 0.4)
        );
        assert_eq!(p.heading_drift_per_metre, -0.05);
        assert_eq!(
            (p.lateral_deviation_final, p.lateral_deviation_max),
            (1.0, 4.0)
        );
        assert_eq!(p.tilt_max, 0.2);
        assert_eq!(p.tilt_max_after_6s, None);
        // From 6 s on only: the 0.5 at 5 s is not counted.
        let mut acc = Accumulator::new(true);
        for (t, tilt) in [(5.0, 0.5), (6.0, -0.1), (7.0, 0.2), (8.0, 0.05)] {
            acc.push(&Row {
                pose: Some(crate::log::Pose {
                    position: [0.0; 2],
                    heading: 0.0,
                    tilt,
                }),
                ..Row::zero(t)
            });
        }
        let p = acc.finish(0, 0, None).path.unwrap();
        assert_eq!((p.tilt_max, p.tilt_max_after_6s), (0.5, Some(0.2)));
    }

    /// Path following: cross-track 0.3 m until 15 s, then ±0.1 m alternating
    /// (RMS over 0..20 s by samples, max 0.3, max after 15 s 0.1), heading
    /// error 0.2 rad throughout; at the end the estimate is 3-4-5 off.
    #[test]
    fn guided_metrics_by_hand() {
        let mut acc = Accumulator::new(true);
        let mut n = 0;
        let mut square = 0.0;
        for k in 0..=20 {
            let t = k as f64;
            let e = if t < 15.0 {
                0.3
            } else if k % 2 == 0 {
                0.1
            } else {
                -0.1
            };
            n += 1;
            square += e * e;
            acc.push(&Row {
                pose: Some(crate::log::Pose {
                    position: [t, 0.0],
                    heading: 7.0,
                    tilt: 0.0,
                }),
                guidance: Some(crate::log::GuidanceRow {
                    estimated: [t + 3.0, 4.0, 7.5],
                    cross_track: e,
                    progress: t,
                    heading_error: -0.2,
                }),
                ..Row::zero(t)
            });
        }
        let p = acc.finish(0, 0, None).path.unwrap();
        assert!((p.cross_track_rms.unwrap() - (square / n as f64).sqrt()).abs() < 1e-15);
        assert_eq!(p.cross_track_max, Some(0.3));
        assert_eq!(p.cross_track_max_after_15s, Some(0.1));
        assert!((p.heading_error_rms.unwrap() - 0.2).abs() < 1e-15);
        assert_eq!(p.path_progress, Some(20.0));
        assert_eq!(p.pose_error_final, Some(5.0));
        assert_eq!(p.heading_estimate_error_final, Some(0.5));
        // The unwrapped heading is reported as it is (7 rad, past π).
        assert_eq!(p.heading_final, 7.0);
        // A 3D run without guidance: the path-following metrics are null.
        let mut plain = Accumulator::new(true);
        plain.push(&Row {
            pose: Some(crate::log::Pose {
                position: [0.0; 2],
                heading: 0.0,
                tilt: 0.0,
            }),
            ..Row::zero(0.0)
        });
        let p = plain.finish(0, 0, None).path.unwrap();
        assert_eq!((p.cross_track_rms, p.path_progress), (None, None));
    }

    /// A signal that never leaves the band settles at the first sample.
    #[test]
    fn always_inside_settles_at_the_start() {
        let mut s = Settle::default();
        for t in samples(0.1, 1.0) {
            s.push(t, 0.001, 0.01);
        }
        assert_eq!(s.time(), Some(0.0));
    }

    /// Total variation of a square wave τ = ±1 switching 10 times in 1 s is 20 N·m/s.
    #[test]
    fn total_variation_counts_each_switch() {
        let mut acc = Accumulator::new(false);
        for t in samples(1e-3, 1.0) {
            let k = (t * 10.0 + 1e-9).floor() as i64;
            let tau = if k % 2 == 0 { 1.0 } else { -1.0 };
            acc.push(&Row {
                torque: [tau, 0.0],
                ..Row::zero(t)
            });
        }
        let m = acc.finish(0, 0, None);
        assert!((m.tv_tau_x - 20.0).abs() < 1e-9, "{}", m.tv_tau_x);
        assert_eq!(m.iae_xi_x_err, None);
        assert_eq!(m.max_abs_tau_x, 1.0);
        let json = serde_json::to_value(&m).unwrap();
        for name in METRIC_NAMES {
            assert!(json.get(name).is_some(), "{name}");
        }
        assert_eq!(json["diverged"], serde_json::Value::Bool(false));
        assert_eq!(json.as_object().unwrap().len(), METRIC_NAMES.len());
    }
}
