//! The figure model: what a figure shows — runs, lines, panels, titles,
//! bins and points — as plain data, with no drawing. The paper's figures
//! ([`crate::paper`]), a sweep's ([`crate::sweep`]) and the tuner's
//! ([`crate::tune`]) are built as these; [`crate::render`] draws them.

use crate::axes::{span, usable};
use plotters::style::RGBColor;
use spherebot_sim::run::Row;

/// One run to plot.
#[derive(Clone, Copy, Debug)]
pub struct Series<'a> {
    /// The controller's name in legends ("UESMC", "NNSMC", "PID", …); runs
    /// with the same label get the same colour.
    pub label: &'a str,
    /// The logged rows, in time order; may be empty or end early.
    pub rows: &'a [Row],
    /// Whether `estimate` is the controller's own Ξ̂ (plotted in Fig. 9)
    /// rather than a copy of the true Ξ.
    pub has_estimate: bool,
    /// When the run diverged, s (`RunLog::diverged`); every time-series
    /// figure marks it with a vertical line.
    pub diverged: Option<f64>,
}

/// The line style of a [`Line`].
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Dash {
    Solid,
    Dashed,
    Dotted,
}

/// A polyline of (x, y) points with no unusable point in it.
pub(crate) type Segment = Vec<(f64, f64)>;

/// One legend entry and its polyline, already split at bad samples.
#[derive(Clone, Debug, PartialEq)]
pub(crate) struct Line {
    pub label: String,
    pub color: RGBColor,
    pub dash: Dash,
    /// Stroke width, pixels.
    pub width: u32,
    pub segments: Vec<Segment>,
}

impl Line {
    /// A line of `segments`.
    pub fn new(
        label: String,
        color: RGBColor,
        dash: Dash,
        width: u32,
        segments: Vec<Segment>,
    ) -> Line {
        Line {
            label,
            color,
            dash,
            width,
            segments,
        }
    }

    /// The legend's text: the label, marked "(no data)" for a line with
    /// nothing to draw.
    pub fn legend(&self) -> String {
        if self.segments.is_empty() {
            format!("{} (no data)", self.label)
        } else {
            self.label.clone()
        }
    }
}

/// One panel of a time-series figure: lines against t.
#[derive(Clone, Debug, PartialEq)]
pub(crate) struct Panel {
    pub caption: String,
    pub y_desc: String,
    pub lines: Vec<Line>,
}

impl Panel {
    /// The smallest and largest value of every line; `None` when no line
    /// has a point.
    pub fn value_span(&self) -> Option<(f64, f64)> {
        span(
            self.lines
                .iter()
                .flat_map(|l| l.segments.iter().flatten().map(|p| p.1)),
        )
    }
}

/// A vertical line across both panels of a [`Figure`] at the time a run
/// diverged, in the run's colour, with a label.
#[derive(Clone, Debug, PartialEq)]
pub(crate) struct Marker {
    /// s, inside the figure's time axis.
    pub t: f64,
    pub label: String,
    pub color: RGBColor,
}

/// A time-series figure: two panels, one above the other, over one time axis.
#[derive(Clone, Debug, PartialEq)]
pub(crate) struct Figure {
    /// The file name without extension.
    pub stem: &'static str,
    pub title: String,
    pub panels: [Panel; 2],
    /// The time axis, s.
    pub x_range: (f64, f64),
    /// Where runs diverged (drawn in both panels).
    pub markers: Vec<Marker>,
}

/// One run's path in the x–y plane.
#[derive(Clone, Debug, PartialEq)]
pub(crate) struct Path {
    pub label: String,
    pub color: RGBColor,
    /// (t, x, y, heading ψ), every one usable.
    pub points: Vec<(f64, f64, f64, f64)>,
}

/// The top view of 3D runs: each path, with the heading as arrows.
#[derive(Clone, Debug, PartialEq)]
pub(crate) struct TopView {
    pub stem: &'static str,
    pub title: String,
    pub paths: Vec<Path>,
    /// Time between two heading arrows, s.
    pub arrow_every: f64,
    /// Lines of (x, y) drawn under the paths, without arrows, listed in
    /// the legend after them: a path to follow, an estimated pose.
    pub references: Vec<Line>,
}

impl TopView {
    /// The region to show before the equal scales: every point (of the
    /// references too), and at least x in [0, 0.1] m, y in [−0.05, 0.05] m.
    pub fn extent(&self) -> ((f64, f64), (f64, f64)) {
        let (mut x0, mut x1, mut y0, mut y1) = (0.0f64, 0.1f64, -0.05f64, 0.05f64);
        for p in self.paths.iter().flat_map(|p| &p.points) {
            (x0, x1, y0, y1) = (x0.min(p.1), x1.max(p.1), y0.min(p.2), y1.max(p.2));
        }
        for p in self
            .references
            .iter()
            .flat_map(|l| l.segments.iter().flatten())
        {
            (x0, x1, y0, y1) = (x0.min(p.0), x1.max(p.0), y0.min(p.1), y1.max(p.1));
        }
        ((x0, x1), (y0, y1))
    }
}

/// A histogram of succeeded and failed runs, stacked.
#[derive(Clone, Debug, PartialEq)]
pub(crate) struct Histogram {
    pub stem: String,
    pub title: String,
    pub caption: String,
    pub x_desc: String,
    /// (lo, hi) of the bins.
    pub range: (f64, f64),
    /// Per bin: (succeeded, failed).
    pub bins: Vec<(u32, u32)>,
}

/// One point per run, succeeded and failed runs told apart.
#[derive(Clone, Debug, PartialEq)]
pub(crate) struct Scatter {
    pub stem: String,
    pub title: String,
    pub caption: String,
    pub x_desc: String,
    pub y_desc: String,
    /// (x, y, succeeded), every coordinate usable.
    pub points: Vec<(f64, f64, bool)>,
}

/// A figure of a sweep.
#[derive(Clone, Debug, PartialEq)]
pub(crate) enum SweepFigure {
    Histogram(Histogram),
    Scatter(Scatter),
}

/// The cost of each evaluation of a tuning and the best so far.
#[derive(Clone, Debug, PartialEq)]
pub(crate) struct Convergence {
    pub stem: &'static str,
    pub title: String,
    pub caption: String,
    /// (index, cost, best cost so far) of the evaluations with a finite cost.
    pub points: Vec<(f64, f64, f64)>,
    /// The evaluation axis.
    pub x_range: (f64, f64),
    /// The value axis.
    pub y_range: (f64, f64),
    /// The value axis's label.
    pub y_label: &'static str,
}

/// Distinct colours for the runs (black is kept for references).
pub(crate) const PALETTE: [RGBColor; 10] = [
    RGBColor(31, 119, 180),
    RGBColor(214, 39, 40),
    RGBColor(44, 160, 44),
    RGBColor(255, 127, 14),
    RGBColor(148, 103, 189),
    RGBColor(140, 86, 75),
    RGBColor(227, 119, 194),
    RGBColor(23, 190, 207),
    RGBColor(188, 189, 34),
    RGBColor(127, 127, 127),
];

/// The colour of references and of the truth.
pub(crate) const BLACK: RGBColor = RGBColor(0, 0, 0);

/// The colour of each run: one per distinct label, in order of appearance.
pub(crate) fn colours(runs: &[Series]) -> Vec<RGBColor> {
    let mut labels: Vec<&str> = Vec::new();
    runs.iter()
        .map(|s| {
            let i = labels
                .iter()
                .position(|l| *l == s.label)
                .unwrap_or_else(|| {
                    labels.push(s.label);
                    labels.len() - 1
                });
            PALETTE[i % PALETTE.len()]
        })
        .collect()
}

/// The polyline of `f` over `rows`, broken wherever t or the value is unusable.
pub(crate) fn segments(rows: &[Row], f: impl Fn(&Row) -> f64) -> Vec<Segment> {
    let mut out = Vec::new();
    let mut current: Segment = Vec::new();
    for row in rows {
        let (t, v) = (row.t, f(row));
        if usable(t) && usable(v) {
            current.push((t, v));
        } else if !current.is_empty() {
            out.push(std::mem::take(&mut current));
        }
    }
    if !current.is_empty() {
        out.push(current);
    }
    out
}

/// A constant `value` over `x_range`; nothing for an unusable value.
pub(crate) fn constant(x_range: (f64, f64), value: f64) -> Vec<Segment> {
    if usable(value) {
        vec![vec![(x_range.0, value), (x_range.1, value)]]
    } else {
        Vec::new()
    }
}

/// One [`Marker`] per run of `runs` (coloured `colour`) that diverged at a
/// time inside `x_range`: "<label> diverged at <t> s".
pub(crate) fn divergences(
    runs: &[Series],
    colour: &[RGBColor],
    x_range: (f64, f64),
) -> Vec<Marker> {
    runs.iter()
        .zip(colour)
        .filter_map(|(s, &color)| {
            let t = s.diverged.filter(|t| usable(*t))?;
            (x_range.0..=x_range.1).contains(&t).then(|| Marker {
                t,
                label: format!("{} diverged at {t:.3} s", s.label),
                color,
            })
        })
        .collect()
}

/// The smallest and largest usable t of any run; `None` without one.
pub(crate) fn time_span(runs: &[Series]) -> Option<(f64, f64)> {
    span(runs.iter().flat_map(|s| s.rows.iter().map(|r| r.t)))
}

/// The rows of the run that lasted longest (the true Ξ and its reference
/// do not depend on the controller); empty without runs.
pub(crate) fn longest<'a>(runs: &[Series<'a>]) -> &'a [Row] {
    runs.iter().map(|s| s.rows).fold(
        &[][..],
        |best, rows| {
            if rows.len() > best.len() {
                rows
            } else {
                best
            }
        },
    )
}

/// `what (subtitle)`, or `what` for a blank subtitle.
pub(crate) fn title(what: &str, subtitle: &str) -> String {
    let subtitle = subtitle.trim();
    if subtitle.is_empty() {
        what.to_string()
    } else {
        format!("{what} ({subtitle})")
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn rows(n: usize) -> Vec<Row> {
        (0..n).map(|i| Row::zero(i as f64)).collect()
    }

    #[test]
    fn bad_samples_break_the_line() {
        let mut rows = rows(5);
        rows[2].x[0] = f64::NAN;
        rows[4].x[0] = 1e300;
        let segs = segments(&rows, |r| r.x[0]);
        assert_eq!(segs, vec![vec![(0.0, 0.0), (1.0, 0.0)], vec![(3.0, 0.0)]]);
        // A bad time stamp breaks it too.
        let mut rows = self::rows(4);
        rows[1].t = f64::INFINITY;
        assert_eq!(segments(&rows, |r| r.x[0]).len(), 2);
        assert!(segments(&[], |r| r.x[0]).is_empty());
    }

    #[test]
    fn a_line_without_data_says_so_in_its_legend() {
        let empty = Line::new("PID".into(), BLACK, Dash::Solid, 2, Vec::new());
        assert_eq!(empty.legend(), "PID (no data)");
        let one = Line::new(
            "PID".into(),
            BLACK,
            Dash::Solid,
            2,
            constant((0.0, 1.0), 2.0),
        );
        assert_eq!(one.legend(), "PID");
        assert!(constant((0.0, 1.0), f64::NAN).is_empty());
    }

    #[test]
    fn panel_span_covers_every_line() {
        let panel = Panel {
            caption: String::new(),
            y_desc: String::new(),
            lines: vec![
                Line::new(
                    "a".into(),
                    BLACK,
                    Dash::Solid,
                    1,
                    constant((0.0, 1.0), -2.0),
                ),
                Line::new(
                    "b".into(),
                    BLACK,
                    Dash::Solid,
                    1,
                    vec![vec![(0.0, 1.0), (1.0, 5.0)]],
                ),
                Line::new("c".into(), BLACK, Dash::Solid, 1, Vec::new()),
            ],
        };
        assert_eq!(panel.value_span(), Some((-2.0, 5.0)));
        let empty = Panel {
            lines: Vec::new(),
            ..panel
        };
        assert_eq!(empty.value_span(), None);
    }

    #[test]
    fn same_label_same_colour() {
        let r = rows(3);
        let s = |label| Series {
            label,
            rows: &r,
            has_estimate: false,
            diverged: None,
        };
        let c = colours(&[s("UESMC"), s("PID"), s("UESMC"), s("LQI")]);
        assert_eq!(c[0], c[2]);
        assert_ne!(c[0], c[1]);
        assert_ne!(c[3], c[0]);
        assert_ne!(c[3], c[1]);
        assert!(!c.contains(&BLACK));
    }

    #[test]
    fn time_span_and_longest_run() {
        let (a, mut b) = (rows(3), rows(5));
        b[4].t = f64::NAN;
        let runs = [
            Series {
                label: "a",
                rows: &a,
                has_estimate: false,
                diverged: None,
            },
            Series {
                label: "b",
                rows: &b,
                has_estimate: false,
                diverged: Some(2.5),
            },
        ];
        assert_eq!(time_span(&runs), Some((0.0, 3.0)));
        assert_eq!(longest(&runs).len(), 5);
        assert_eq!(time_span(&[]), None);
        assert!(longest(&[]).is_empty());
    }

    #[test]
    fn a_marker_per_run_that_diverged_inside_the_axis() {
        let r = rows(3);
        let s = |label, diverged| Series {
            label,
            rows: &r,
            has_estimate: false,
            diverged,
        };
        let runs = [
            s("UESMC", Some(1.08)),
            s("PID", None),
            s("LQI", Some(7.0)),
            s("NNSMC", Some(f64::NAN)),
        ];
        let markers = divergences(&runs, &colours(&runs), (0.0, 5.0));
        assert_eq!(markers.len(), 1, "{markers:?}");
        assert_eq!(markers[0].t, 1.08);
        assert_eq!(markers[0].label, "UESMC diverged at 1.080 s");
        assert_eq!(markers[0].color, PALETTE[0]);
    }

    #[test]
    fn titles() {
        assert_eq!(title("Fig. 6", " paper gains "), "Fig. 6 (paper gains)");
        assert_eq!(title("Fig. 6", "  "), "Fig. 6");
    }
}
