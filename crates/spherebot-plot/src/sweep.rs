//! Figures of a Monte-Carlo sweep (`spherebot sweep`), PNG and SVG, built
//! as figure models from a [`SweepSource`]: the lab's sweep table as the
//! CLI hands it over, or plain columns ([`SweepRuns`]). The plot reads no
//! lab type: it depends on the engine alone.
//!
//! | file stem | what |
//! | --- | --- |
//! | `hist_<metric>` | histogram of a metric of [`HISTOGRAM_METRICS`] over the finished runs, succeeded and failed runs stacked |
//! | `scatter_<key>` | each numeric swept key (with its unit) against a metric (`iae_x1` unless chosen: `sweep --scatter METRIC`), one point per run, failed runs as red crosses |
//!
//! Every title names the scenario and the controller (with its gain
//! preset where it has one), so an LQI sweep's figures say LQI. Bins:
//! ⌈√n⌉ of equal width (at most 40) between the smallest and the largest
//! value. Non-finite values and values beyond ±1e12 are left out (the
//! caption says how many).

use crate::axes::{padded_range, span, usable};
use crate::figure::{Histogram, Scatter, SweepFigure};
use crate::render;
use spherebot_sim::scenario::ControllerKind;
use std::path::{Path, PathBuf};

pub use crate::render::SWEEP_SIZE;

/// The metrics drawn as histograms.
pub const HISTOGRAM_METRICS: [&str; 5] = [
    "iae_x1",
    "max_abs_e6_after_6s",
    "x1_final",
    "iae_e6",
    "max_abs_tau_x",
];

/// The metric every swept key is plotted against by default.
pub const SCATTER_METRIC: &str = "iae_x1";

/// What the sweep figures read of a sweep, one entry per finished run.
pub trait SweepSource {
    /// The scenario's name.
    fn scenario(&self) -> &str;
    /// The controller's name as the provenance writes it (`uesmc`, `lqi`).
    fn controller(&self) -> &str;
    /// The gain preset's name as the provenance writes it (`paper`).
    fn preset(&self) -> &str;
    /// Runs asked for: more than finished when the sweep was interrupted.
    fn requested(&self) -> u64;
    /// Whether each finished run succeeded.
    fn success(&self) -> &[bool];
    /// The swept keys, in column order.
    fn keys(&self) -> &[String];
    /// The distribution of key `column`, as written.
    fn distribution(&self, column: usize) -> &str;
    /// The metric `name` of each finished run (`None`: null, or no such metric).
    fn metric_values(&self, name: &str) -> Vec<Option<f64>>;
    /// The value of key `column` in each finished run (`None`: not a number).
    fn key_values(&self, column: usize) -> Vec<Option<f64>>;
}

/// A sweep as plain columns, one entry per finished run.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct SweepRuns {
    /// The scenario's name.
    pub scenario: String,
    /// The controller's name (`uesmc`, `lqi`, …).
    pub controller: String,
    /// The gain preset's name.
    pub preset: String,
    /// Runs asked for.
    pub requested: u64,
    /// Whether each finished run succeeded.
    pub success: Vec<bool>,
    /// The swept keys, in column order.
    pub keys: Vec<String>,
    /// The distribution of each key, as written.
    pub distributions: Vec<String>,
    /// Each key's value per run (`None`: not a number), in the keys' order.
    pub key_values: Vec<Vec<Option<f64>>>,
    /// Metrics by name, a value per run (`None`: null); a metric not
    /// listed has no value in any run.
    pub metrics: Vec<(String, Vec<Option<f64>>)>,
}

impl SweepSource for SweepRuns {
    fn scenario(&self) -> &str {
        &self.scenario
    }
    fn controller(&self) -> &str {
        &self.controller
    }
    fn preset(&self) -> &str {
        &self.preset
    }
    fn requested(&self) -> u64 {
        self.requested
    }
    fn success(&self) -> &[bool] {
        &self.success
    }
    fn keys(&self) -> &[String] {
        &self.keys
    }
    fn distribution(&self, column: usize) -> &str {
        self.distributions.get(column).map_or("", String::as_str)
    }
    fn metric_values(&self, name: &str) -> Vec<Option<f64>> {
        self.metrics
            .iter()
            .find(|(m, _)| m == name)
            .map_or_else(|| vec![None; self.success.len()], |(_, v)| v.clone())
    }
    fn key_values(&self, column: usize) -> Vec<Option<f64>> {
        self.key_values
            .get(column)
            .cloned()
            .unwrap_or_else(|| vec![None; self.success.len()])
    }
}

/// Writes the histograms and scatter plots of a sweep as PNG and SVG into
/// `dir` (created if missing) and returns the paths written, the swept keys
/// against [`SCATTER_METRIC`]. Errors are one line naming the file that failed.
pub fn write_sweep_figures(dir: &Path, result: &dyn SweepSource) -> Result<Vec<PathBuf>, String> {
    write_sweep_figures_against(dir, result, SCATTER_METRIC)
}

/// [`write_sweep_figures`] with the swept keys against the metric `scatter`
/// (a name of `spherebot_sim::metrics::METRICS`).
pub fn write_sweep_figures_against(
    dir: &Path,
    result: &dyn SweepSource,
    scatter: &str,
) -> Result<Vec<PathBuf>, String> {
    render::prepare(dir)?;
    render::write_each(dir, &sweep_figures(result, scatter))
}

/// A swept key's axis label: the key and its unit, when it has one.
fn key_label(key: &str) -> String {
    match spherebot_sim::scenario::key_unit(key) {
        Some(unit) => format!("{key} ({unit})"),
        None => key.to_string(),
    }
}

/// A metric's axis label: its name and its unit from the metric table.
fn axis_label(name: &str) -> String {
    match spherebot_sim::metrics::METRICS
        .iter()
        .find(|m| m.name == name)
        .map(|m| m.unit)
    {
        Some(unit) if unit != "-" => format!("{name} ({unit})"),
        _ => name.to_string(),
    }
}

/// A swept key as a file-name part: `robot.shell_mass` stays, other
/// characters than letters, digits, `-`, `_`, `.` become `_`.
fn file_part(key: &str) -> String {
    key.chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() || matches!(c, '-' | '_' | '.') {
                c
            } else {
                '_'
            }
        })
        .collect()
}

/// Who ran: the controller's label and, for a controller with the paper's
/// gains, the preset (`UESMC, corrected gains`; `LQI`); a swept kind or
/// preset says so.
fn controller_note(result: &dyn SweepSource) -> String {
    let swept = |key: &str| result.keys().iter().any(|k| k == key);
    if swept("controller.kind") {
        return "controller swept".into();
    }
    let Some(kind) = ControllerKind::from_name(result.controller()) else {
        return result.controller().to_string();
    };
    // PID reads the same gains in every preset, LQI none: no preset in their titles.
    let has_preset = kind.reads_preset();
    match (has_preset, swept("controller.gains")) {
        (false, _) => kind.label().into(),
        (true, true) => format!("{}, gains swept", kind.label()),
        (true, false) => format!("{}, {} gains", kind.label(), result.preset()),
    }
}

/// The histograms of [`HISTOGRAM_METRICS`] then a scatter plot per numeric
/// swept key.
pub(crate) fn sweep_figures(result: &dyn SweepSource, scatter: &str) -> Vec<SweepFigure> {
    let ok: Vec<bool> = result.success().to_vec();
    let n = ok.len();
    let failed = ok.iter().filter(|s| !**s).count();
    let runs_note = if (n as u64) < result.requested() {
        format!(
            "{n} of {} runs (interrupted), {failed} failed",
            result.requested()
        )
    } else {
        format!("{n} runs, {failed} failed")
    };
    let who = controller_note(result);
    let mut out = Vec::new();
    for metric in HISTOGRAM_METRICS {
        let values = result.metric_values(metric);
        let tagged: Vec<(f64, bool)> = values
            .iter()
            .zip(&ok)
            .filter_map(|(v, s)| v.filter(|v| usable(*v)).map(|v| (v, *s)))
            .collect();
        let left_out = n - tagged.len();
        let (range, bins) = bin(&tagged);
        out.push(SweepFigure::Histogram(Histogram {
            stem: format!("hist_{metric}"),
            title: format!("Sweep {} ({who}): {metric}", result.scenario()),
            caption: caption(&runs_note, left_out),
            x_desc: axis_label(metric),
            range,
            bins,
        }));
    }
    let y = result.metric_values(scatter);
    for (column, key) in result.keys().iter().enumerate() {
        let x = result.key_values(column);
        if x.iter().all(Option::is_none) {
            continue; // not a numeric key
        }
        let points: Vec<(f64, f64, bool)> = x
            .iter()
            .zip(&y)
            .zip(&ok)
            .filter_map(|((x, y), s)| match (x, y) {
                (Some(x), Some(y)) if usable(*x) && usable(*y) => Some((*x, *y, *s)),
                _ => None,
            })
            .collect();
        let left_out = n - points.len();
        out.push(SweepFigure::Scatter(Scatter {
            stem: format!("scatter_{}", file_part(key)),
            title: format!(
                "Sweep {} ({who}): {scatter} against {key}",
                result.scenario()
            ),
            caption: caption(
                &format!("{runs_note}; {}", result.distribution(column)),
                left_out,
            ),
            x_desc: key_label(key),
            y_desc: axis_label(scatter),
            points,
        }));
    }
    out
}

fn caption(note: &str, left_out: usize) -> String {
    if left_out == 0 {
        note.to_string()
    } else {
        format!("{note}; {left_out} without a finite value left out")
    }
}

/// ⌈√n⌉ equal bins (1 to 40) over the values' range; a flat or empty set
/// gets a range around its value.
fn bin(values: &[(f64, bool)]) -> ((f64, f64), Vec<(u32, u32)>) {
    if values.is_empty() {
        return ((0.0, 1.0), vec![(0, 0)]);
    }
    let (lo, hi) = padded_range(span(values.iter().map(|v| v.0)), 0.0);
    let count = ((values.len() as f64).sqrt().ceil() as usize).clamp(1, 40);
    let mut bins = vec![(0u32, 0u32); count];
    for &(v, ok) in values {
        let i = (((v - lo) / (hi - lo)) * count as f64).floor();
        let i = (i.max(0.0) as usize).min(count - 1);
        if ok {
            bins[i].0 += 1;
        } else {
            bins[i].1 += 1;
        }
    }
    ((lo, hi), bins)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bins_count_every_value_once() {
        let values: Vec<(f64, bool)> = (0..100).map(|i| (f64::from(i), i % 10 != 0)).collect();
        let ((lo, hi), bins) = bin(&values);
        assert_eq!((lo, hi), (0.0, 99.0));
        assert_eq!(bins.len(), 10);
        assert_eq!(bins.iter().map(|(a, b)| a + b).sum::<u32>(), 100);
        assert_eq!(bins.iter().map(|(_, b)| b).sum::<u32>(), 10);
        // The largest value falls in the last bin.
        assert!(bins[9].0 + bins[9].1 >= 1);
        let ((lo, hi), bins) = bin(&[(2.0, true), (2.0, false)]);
        assert!(lo < 2.0 && hi > 2.0);
        assert_eq!(bins.len(), 2);
        assert_eq!(bins.iter().map(|(a, b)| a + b).sum::<u32>(), 2);
        assert_eq!(bin(&[]).1, vec![(0, 0)]);
    }

    #[test]
    fn each_bin_holds_the_values_of_its_interval() {
        // 0, 1, …, 15: 4 bins of width 3.75 over [0, 15], the last closed.
        let values: Vec<(f64, bool)> = (0..16).map(|i| (f64::from(i), i != 3)).collect();
        let ((lo, hi), bins) = bin(&values);
        assert_eq!((lo, hi), (0.0, 15.0));
        // [0, 3.75): 0 1 2 3 (3 failed); [3.75, 7.5): 4–7; [7.5, 11.25): 8–11;
        // [11.25, 15]: 12–15.
        assert_eq!(bins, [(3, 1), (4, 0), (4, 0), (4, 0)]);
    }

    #[test]
    fn file_parts_are_safe() {
        assert_eq!(file_part("robot.shell_mass"), "robot.shell_mass");
        assert_eq!(file_part("a/b c"), "a_b_c");
    }

    /// Swept keys carry their unit on the scatter's x axis; a key without
    /// one (a seed) is its name.
    #[test]
    fn sweep_scatter_axes_have_units() {
        assert_eq!(key_label("robot.shell_mass"), "robot.shell_mass (kg)");
        assert_eq!(key_label("initial.x1"), "initial.x1 (rad)");
        assert_eq!(
            key_label("disturbance.rolling_friction.2.1"),
            "disturbance.rolling_friction.2.1 (N·m)"
        );
        assert_eq!(
            key_label("disturbance.rolling_friction.2.0"),
            "disturbance.rolling_friction.2.0 (s)"
        );
        assert_eq!(key_label("sensor.seed"), "sensor.seed");
    }

    #[test]
    fn metric_axes_carry_their_unit() {
        assert_eq!(axis_label("iae_x1"), "iae_x1 (rad·s)");
        assert_eq!(axis_label("not_a_metric"), "not_a_metric");
    }
}
