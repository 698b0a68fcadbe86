//! The paper's figures, built as [`Figure`]s from a run's rows: Figs. 6–9
//! and the torques of section 4, Figs. 10–11 of section 5 (the obstacle),
//! and the path figures of a 3D run; and the functions that write them.

use crate::axes::{time_range, usable};
use crate::figure::{
    colours, constant, divergences, longest, segments, time_span, title, Dash, Figure, Line, Panel,
    Path, Series, TopView, BLACK,
};
use crate::render;
use spherebot_sim::run::{Pose, Row};
use std::path::{Path as FilePath, PathBuf};

/// The file stems written by [`write_figures`], each as `.png` and `.svg`.
pub const STEMS: [&str; 5] = [
    "fig6_shell_tracking",
    "fig7_balance_pendulum",
    "fig8_velocity_pendulum",
    "fig9_estimates",
    "torques",
];

/// The file stems written by [`write_section5_figures`], each as `.png` and `.svg`.
pub const SECTION5_STEMS: [&str; 2] = ["fig10_obstacle", "fig11_velocity_error"];

/// The file stems written by [`write_path_figures`], each as `.png` and `.svg`.
pub const PATH_STEMS: [&str; 2] = ["top_view", "tilt_vs_x1"];

/// Writes every figure of section 4 as PNG and SVG into `dir` (created if
/// missing) and returns the paths written. `subtitle` goes into every
/// title (e.g. "paper gains"). The references x1d, x6d are the rows'
/// setpoints.
///
/// Errors are one line naming the file (or folder) that failed.
pub fn write_figures(
    dir: &FilePath,
    subtitle: &str,
    runs: &[Series],
) -> Result<Vec<PathBuf>, String> {
    render::prepare(dir)?;
    render::write_each(dir, &section4(subtitle, runs))
}

/// Fig. 10's window around the obstacle: from this long before the first
/// pulse, s ...
pub const OBSTACLE_BEFORE: f64 = 1.0;
/// ... to this long after it, s.
pub const OBSTACLE_AFTER: f64 = 4.0;

/// Writes the figures of the section-5 experiment as PNG and SVG into `dir`:
/// Fig. 10, the shell around the obstacle (the first pulse, at `obstacle`
/// s) from 1 s before to 4 s after — (a)
/// x1's deviation from its straight course x1(t0) + x2(t0)·(t − t0), the
/// curve whose largest value is the metric `obstacle_x1_peak`, (b) x6 with
/// θ̇d — and Fig. 11, the velocity error e6 = x6 − θ̇d (a) and the velocity
/// torque τy (b) over the whole run.
pub fn write_section5_figures(
    dir: &FilePath,
    subtitle: &str,
    obstacle: f64,
    runs: &[Series],
) -> Result<Vec<PathBuf>, String> {
    render::prepare(dir)?;
    render::write_each(dir, &section5(subtitle, obstacle, runs))
}

/// Writes the figures of 3D runs (rows with a pose) as PNG and SVG into
/// `dir`: `top_view`, the path of the shell's centre in the x–y plane with
/// the heading as arrows every `arrow_every` seconds; `tilt_vs_x1`, (a) the
/// paper's x1 (a rolling coordinate) against the shaft's tilt λ that an IMU
/// on the box sees, (b) the heading ψ. Runs without poses are skipped.
pub fn write_path_figures(
    dir: &FilePath,
    subtitle: &str,
    arrow_every: f64,
    runs: &[Series],
) -> Result<Vec<PathBuf>, String> {
    render::prepare(dir)?;
    let (top, tilt) = path_figures(subtitle, arrow_every, runs);
    let mut written = render::write(dir, &top)?.to_vec();
    written.extend(render::write(dir, &tilt)?);
    Ok(written)
}

/// One solid line per run of `f`, in the runs' colours.
fn per_run(
    runs: &[Series],
    colour: &[plotters::style::RGBColor],
    f: &dyn Fn(&Row) -> f64,
) -> Vec<Line> {
    runs.iter()
        .zip(colour)
        .map(|(s, &c)| Line::new(s.label.into(), c, Dash::Solid, 2, segments(s.rows, f)))
        .collect()
}

/// Formats a velocity for a legend: short, no trailing zeros.
fn short(v: f64) -> String {
    let s = format!("{v:.4}");
    let s = s.trim_end_matches('0').trim_end_matches('.');
    if s == "-0" {
        "0".into()
    } else {
        s.into()
    }
}

/// The setpoint `index` (0: x1d, 1: x6d = θ̇d) of `rows` as a dashed black
/// line, labelled with its value when it is constant over `range`.
fn setpoint_line(rows: &[Row], range: (f64, f64), index: usize) -> Line {
    let (name, unit) = [("x1d", "rad"), ("x6d", "rad/s")][index.min(1)];
    let first = rows.first().map(|r| r.setpoint[index]);
    match first {
        Some(v) if rows.iter().all(|r| r.setpoint[index] == v) => Line::new(
            format!("reference {name} = {} {unit}", short(v)),
            BLACK,
            Dash::Dashed,
            2,
            constant(range, v),
        ),
        _ => Line::new(
            format!("reference {name}"),
            BLACK,
            Dash::Dashed,
            2,
            segments(rows, |r| r.setpoint[index]),
        ),
    }
}

/// Figs. 6–9 and the torques (in [`STEMS`] order), over the runs' common
/// time axis.
pub(crate) fn section4(subtitle: &str, runs: &[Series]) -> Vec<Figure> {
    let colour = colours(runs);
    let x_range = time_range(time_span(runs));
    let per_run = |f: &dyn Fn(&Row) -> f64| per_run(runs, &colour, f);
    let markers = divergences(runs, &colour, x_range);

    // Fig. 6: the shell.
    let mut shell_position = per_run(&|r| r.x[0]);
    shell_position.push(setpoint_line(longest(runs), x_range, 0));
    let mut shell_velocity = per_run(&|r| r.x[5]);
    shell_velocity.push(setpoint_line(longest(runs), x_range, 1));
    let fig6 = Figure {
        stem: STEMS[0],
        title: title("Fig. 6: Tracking of the spherical shell", subtitle),
        panels: [
            Panel {
                caption: "(a) Shell position x1, balance subsystem".into(),
                y_desc: "x1 (rad)".into(),
                lines: shell_position,
            },
            Panel {
                caption: "(b) Shell velocity x6, velocity subsystem".into(),
                y_desc: "x6 (rad/s)".into(),
                lines: shell_velocity,
            },
        ],
        x_range,
        markers: markers.clone(),
    };

    // Figs. 7 and 8: the pendulum against the references.
    let pendulum = |stem: &'static str, what: &str, sub: &str, state: usize, axis: usize| {
        let (x, xd) = (format!("x{}", state + 1), format!("x{}d", state + 1));
        let xi = ["Ξx", "Ξy"][axis];
        let mut tracking: Vec<Line> = Vec::new();
        for (s, &c) in runs.iter().zip(&colour) {
            tracking.push(Line::new(
                format!("{} {x}", s.label),
                c,
                Dash::Solid,
                2,
                segments(s.rows, |r| r.x[state]),
            ));
        }
        for (s, &c) in runs.iter().zip(&colour) {
            tracking.push(Line::new(
                format!("{} {xd}", s.label),
                c,
                Dash::Dashed,
                2,
                segments(s.rows, |r| r.pendulum_reference[axis]),
            ));
        }
        tracking.push(Line::new(
            format!("reference (true {xi})"),
            BLACK,
            Dash::Dotted,
            2,
            segments(longest(runs), |r| r.true_reference[axis]),
        ));
        let error = per_run(&|r| r.x[state] - r.pendulum_reference[axis]);
        Figure {
            stem,
            title: title(what, subtitle),
            panels: [
                Panel {
                    caption: format!("(a) Pendulum position {x}, {sub} subsystem"),
                    y_desc: format!("{x} (rad)"),
                    lines: tracking,
                },
                Panel {
                    caption: format!("(b) Tracking error {x} − {xd} (own reference)"),
                    y_desc: format!("{x} − {xd} (rad)"),
                    lines: error,
                },
            ],
            x_range,
            markers: markers.clone(),
        }
    };
    let fig7 = pendulum(
        STEMS[1],
        "Fig. 7: Pendulum in the balance subsystem",
        "balance",
        2,
        0,
    );
    let fig8 = pendulum(
        STEMS[2],
        "Fig. 8: Pendulum in the velocity subsystem",
        "velocity",
        6,
        1,
    );

    // Fig. 9: the estimates against the truth, the truth dashed on top (an
    // estimate that tracks it would hide a solid line drawn under it).
    let estimates = |axis: usize| -> Vec<Line> {
        let xi = ["Ξx", "Ξy"][axis];
        let mut lines = Vec::new();
        for (s, &c) in runs.iter().zip(&colour).filter(|(s, _)| s.has_estimate) {
            lines.push(Line::new(
                format!("{} estimate", s.label),
                c,
                Dash::Solid,
                3,
                segments(s.rows, |r| r.estimate[axis]),
            ));
        }
        lines.push(Line::new(
            format!("true {xi}"),
            BLACK,
            Dash::Dashed,
            2,
            segments(longest(runs), |r| r.disturbance[axis]),
        ));
        lines
    };
    let fig9 = Figure {
        stem: STEMS[3],
        title: title("Fig. 9: Uncertainty estimation", subtitle),
        panels: [
            Panel {
                caption: "(a) Estimate of Ξx (eccentric torque), balance subsystem".into(),
                y_desc: "Ξx (N·m)".into(),
                lines: estimates(0),
            },
            Panel {
                caption: "(b) Estimate of Ξy (rolling friction), velocity subsystem".into(),
                y_desc: "Ξy (N·m)".into(),
                lines: estimates(1),
            },
        ],
        x_range,
        markers: markers.clone(),
    };

    let torques = Figure {
        stem: STEMS[4],
        title: title("Control torques", subtitle),
        panels: [
            Panel {
                caption: "(a) Balance torque τx".into(),
                y_desc: "τx (N·m)".into(),
                lines: per_run(&|r| r.torque[0]),
            },
            Panel {
                caption: "(b) Velocity torque τy".into(),
                y_desc: "τy (N·m)".into(),
                lines: per_run(&|r| r.torque[1]),
            },
        ],
        x_range,
        markers,
    };

    vec![fig6, fig7, fig8, fig9, torques]
}

/// Figs. 10 (around the first pulse, at `obstacle` s) and 11 (over the
/// whole run), in [`SECTION5_STEMS`] order.
pub(crate) fn section5(subtitle: &str, obstacle: f64, runs: &[Series]) -> Vec<Figure> {
    let window = (obstacle - OBSTACLE_BEFORE, obstacle + OBSTACLE_AFTER);
    let inside: Vec<Vec<Row>> = runs
        .iter()
        .map(|s| {
            s.rows
                .iter()
                .filter(|r| r.t >= window.0 && r.t <= window.1)
                .copied()
                .collect()
        })
        .collect();
    let zoomed: Vec<Series> = runs
        .iter()
        .zip(&inside)
        .map(|(s, rows)| Series { rows, ..*s })
        .collect();
    let colour = colours(runs);
    let zoom_range = time_range(time_span(&zoomed));
    let full_range = time_range(time_span(runs));

    // x1's deviation from the straight course it was on when the obstacle
    // came, as `obstacle_x1_peak` measures it: PID's ~1 rad offset and every
    // run's rolling would otherwise hide the millimetre-scale bump.
    let x1: Vec<Line> = zoomed
        .iter()
        .zip(&colour)
        .map(|(s, &c)| {
            let at = s.rows.iter().find(|r| r.t >= obstacle - 1e-9);
            let (x1_0, x2_0) = at.map_or((f64::NAN, f64::NAN), |r| (r.x[0], r.x[1]));
            Line::new(
                s.label.into(),
                c,
                Dash::Solid,
                2,
                segments(s.rows, |r| r.x[0] - (x1_0 + x2_0 * (r.t - obstacle))),
            )
        })
        .collect();
    let mut x6 = per_run(&zoomed, &colour, &|r| r.x[5]);
    x6.push(setpoint_line(longest(&zoomed), zoom_range, 1));
    let fig10 = Figure {
        stem: SECTION5_STEMS[0],
        title: title("Fig. 10: Passing the obstacle", subtitle),
        panels: [
            Panel {
                caption: "(a) x1 − (x1(t0) + x2(t0)·(t − t0)): the shell's deviation from its course, t0 the first pulse".into(),
                y_desc: "x1 − course (rad)".into(),
                lines: x1,
            },
            Panel {
                caption: "(b) Shell velocity x6, velocity subsystem".into(),
                y_desc: "x6 (rad/s)".into(),
                lines: x6,
            },
        ],
        x_range: zoom_range,
        markers: divergences(&zoomed, &colour, zoom_range),
    };
    // The zero line first, under the runs (UESMC's error sits on it).
    let mut e6 = vec![Line::new(
        "zero error".into(),
        BLACK,
        Dash::Dashed,
        1,
        constant(full_range, 0.0),
    )];
    e6.extend(per_run(runs, &colour, &|r| r.x[5] - r.setpoint[1]));
    let fig11 = Figure {
        stem: SECTION5_STEMS[1],
        title: title("Fig. 11: Velocity tracking error of the shell", subtitle),
        panels: [
            Panel {
                caption: "(a) Shell velocity error x6 − x6d".into(),
                y_desc: "x6 − x6d (rad/s)".into(),
                lines: e6,
            },
            Panel {
                caption: "(b) Velocity torque τy".into(),
                y_desc: "τy (N·m)".into(),
                lines: per_run(runs, &colour, &|r| r.torque[1]),
            },
        ],
        x_range: full_range,
        markers: divergences(runs, &colour, full_range),
    };
    vec![fig10, fig11]
}

/// The top view and the tilt figure ([`PATH_STEMS`]) of the runs with poses.
pub(crate) fn path_figures(subtitle: &str, arrow_every: f64, runs: &[Series]) -> (TopView, Figure) {
    let runs: Vec<Series> = runs
        .iter()
        .filter(|s| s.rows.iter().any(|r| r.pose.is_some()))
        .copied()
        .collect();
    let colour = colours(&runs);
    let pose = |f: fn(&Pose) -> f64| move |r: &Row| r.pose.as_ref().map_or(f64::NAN, f);
    let mut a = Vec::new();
    let mut b = Vec::new();
    for (s, &c) in runs.iter().zip(&colour) {
        a.push(Line::new(
            format!("{} x1", s.label),
            c,
            Dash::Solid,
            2,
            segments(s.rows, |r| r.x[0]),
        ));
        a.push(Line::new(
            format!("{} tilt λ", s.label),
            c,
            Dash::Dashed,
            2,
            segments(s.rows, pose(|p| p.tilt)),
        ));
        // ψ unwrapped: a heading turning through ±π is one line, not a
        // full-height jump at every wrap.
        let unwrapped = unwrap_heading(s.rows);
        b.push(Line::new(
            s.label.into(),
            c,
            Dash::Solid,
            2,
            segments(&unwrapped, pose(|p| p.heading)),
        ));
    }
    let x_range = time_range(time_span(&runs));
    let tilt = Figure {
        stem: PATH_STEMS[1],
        title: title("The paper's x1 against the shaft's tilt", subtitle),
        panels: [
            Panel {
                caption: "(a) x1 (rolling coordinate, solid) and tilt λ (dashed)".into(),
                y_desc: "rad".into(),
                lines: a,
            },
            Panel {
                caption: "(b) Heading ψ, unwrapped (a turn through ±π is no jump)".into(),
                y_desc: "ψ (rad)".into(),
                lines: b,
            },
        ],
        x_range,
        markers: divergences(&runs, &colour, x_range),
    };
    let paths = runs
        .iter()
        .zip(&colour)
        .map(|(s, &color)| Path {
            label: s.label.into(),
            color,
            points: s
                .rows
                .iter()
                .filter_map(|r| {
                    r.pose
                        .map(|p| (r.t, p.position[0], p.position[1], p.heading))
                })
                .filter(|&(t, x, y, h)| usable(t) && usable(x) && usable(y) && usable(h))
                .collect(),
        })
        .collect();
    let top = TopView {
        stem: PATH_STEMS[0],
        title: title("Top view: the path and the heading", subtitle),
        paths,
        arrow_every,
        references: Vec::new(),
    };
    (top, tilt)
}

/// The rows with each pose's heading ψ made continuous: a step of more
/// than π between two rows is taken as a wrap, and 2π added or taken away.
fn unwrap_heading(rows: &[Row]) -> Vec<Row> {
    use std::f64::consts::{PI, TAU};
    let mut previous: Option<(f64, f64)> = None; // (wrapped, unwrapped)
    rows.iter()
        .map(|r| {
            let mut r = *r;
            if let Some(p) = r.pose.as_mut().filter(|p| usable(p.heading)) {
                let unwrapped = match previous {
                    Some((wrapped, out)) => {
                        let step = (p.heading - wrapped + PI).rem_euclid(TAU) - PI;
                        out + step
                    }
                    None => p.heading,
                };
                previous = Some((p.heading, unwrapped));
                p.heading = unwrapped;
            }
            r
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// `n` rows every 10 ms with x1 = t, x6 = 0.5, setpoint θ̇d = 0.5.
    fn rows(n: usize) -> Vec<Row> {
        (0..n)
            .map(|i| {
                let mut r = Row::zero(i as f64 * 0.01);
                r.x[0] = r.t;
                r.x[5] = 0.5;
                r.setpoint = [0.0, 0.5];
                r.estimate = [1.0, 2.0];
                r
            })
            .collect()
    }

    fn series<'a>(label: &'a str, rows: &'a [Row], has_estimate: bool) -> Series<'a> {
        Series {
            label,
            rows,
            has_estimate,
            diverged: None,
        }
    }

    fn labels(lines: &[Line]) -> Vec<&str> {
        lines.iter().map(|l| l.label.as_str()).collect()
    }

    #[test]
    fn short_numbers() {
        assert_eq!(short(0.5), "0.5");
        assert_eq!(short(1.0), "1");
        assert_eq!(short(-0.0), "0");
        assert_eq!(short(0.123456), "0.1235");
    }

    #[test]
    fn section4_has_every_figure_every_run_and_the_references() {
        let (a, b, c) = (rows(101), rows(51), rows(201));
        let runs = [
            series("UESMC", &a, true),
            series("PID", &b, false),
            series("LQI", &c, false),
        ];
        let figures = section4("robust gains", &runs);
        let stems: Vec<&str> = figures.iter().map(|f| f.stem).collect();
        assert_eq!(stems, STEMS);
        for f in &figures {
            assert!(f.title.ends_with("(robust gains)"), "{}", f.title);
            assert_eq!(f.x_range, (0.0, 2.0), "{}: the longest run's span", f.stem);
        }
        assert_eq!(
            labels(&figures[0].panels[0].lines),
            ["UESMC", "PID", "LQI", "reference x1d = 0 rad"]
        );
        assert_eq!(
            labels(&figures[0].panels[1].lines),
            ["UESMC", "PID", "LQI", "reference x6d = 0.5 rad/s"]
        );
        assert_eq!(
            labels(&figures[1].panels[0].lines),
            [
                "UESMC x3",
                "PID x3",
                "LQI x3",
                "UESMC x3d",
                "PID x3d",
                "LQI x3d",
                "reference (true Ξx)"
            ]
        );
        // Only the runs with an estimator in Fig. 9.
        assert_eq!(
            labels(&figures[3].panels[1].lines),
            ["UESMC estimate", "true Ξy"]
        );
        // Each run's line has its points: x1 = t over its own rows.
        let x1 = &figures[0].panels[0].lines[1];
        assert_eq!(x1.segments.len(), 1);
        assert_eq!(x1.segments[0].len(), 51);
        assert_eq!(x1.segments[0][50], (0.5, 0.5));
    }

    #[test]
    fn a_varying_setpoint_is_drawn_not_labelled() {
        let mut a = rows(11);
        a[5].setpoint[1] = 0.7;
        let figures = section4("", &[series("UESMC", &a, true)]);
        let reference = figures[0].panels[1].lines.last().unwrap();
        assert_eq!(reference.label, "reference x6d");
        assert_eq!(reference.segments[0].len(), 11);
        assert_eq!(figures[0].title, "Fig. 6: Tracking of the spherical shell");
    }

    #[test]
    fn no_runs_give_empty_panels_over_a_unit_axis() {
        for f in section4("", &[]) {
            assert_eq!(f.x_range, (0.0, 1.0));
            for p in &f.panels {
                assert!(p.lines.iter().all(|l| l.segments.is_empty()), "{}", f.stem);
            }
        }
        let empty = [series("NNSMC", &[], true)];
        let figures = section4("", &empty);
        assert_eq!(figures[4].panels[0].lines[0].legend(), "NNSMC (no data)");
    }

    #[test]
    fn section5_zooms_fig10_on_the_window() {
        let a = rows(1001);
        let figures = section5("", 5.0, &[series("UESMC", &a, true)]);
        assert_eq!(figures[0].stem, SECTION5_STEMS[0]);
        let (lo, hi) = figures[0].x_range;
        assert!(
            (lo - 4.0).abs() < 1e-9 && (hi - 9.0).abs() < 1e-9,
            "{lo} {hi}"
        );
        assert_eq!(figures[1].x_range, (0.0, 10.0));
        // x1 = t with x2 = 0: the course is x1(t0) = 5, so -1 at the window's
        // start and 4 at its end.
        let x1 = &figures[0].panels[0].lines[0].segments[0];
        assert!((x1[0].1 + 1.0).abs() < 1e-9 && (x1.last().unwrap().1 - 4.0).abs() < 1e-9);
        // A window without rows leaves empty lines, not a panic.
        let empty = section5("", 51.0, &[series("UESMC", &a, true)]);
        assert!(empty[0].panels[0].lines[0].segments.is_empty());
        assert_eq!(empty[0].x_range, (0.0, 1.0));
    }

    /// Fig. 10a is what `obstacle_x1_peak` measures: a shell rolling at a
    /// steady x2 = 1 rad/s (x1 = t) deviates from its course by nothing, and a
    /// bump of 0.003 rad on top of it shows as exactly 0.003.
    #[test]
    fn fig10a_is_detrended_like_obstacle_x1_peak() {
        let mut a = rows(1001);
        for r in &mut a {
            r.x[1] = 1.0;
            if (5.5..5.6).contains(&r.t) {
                r.x[0] += 0.003;
            }
        }
        let figures = section5("", 5.0, &[series("UESMC", &a, true)]);
        let x1 = &figures[0].panels[0].lines[0].segments[0];
        let peak = x1.iter().map(|p| p.1.abs()).fold(0.0, f64::max);
        assert!((peak - 0.003).abs() < 1e-9, "{peak}");
        assert!(x1.iter().filter(|p| p.0 < 5.5).all(|p| p.1.abs() < 1e-9));
        let panel = &figures[0].panels[0];
        assert!(
            panel.caption.contains("x1(t0) + x2(t0)·(t − t0)"),
            "{}",
            panel.caption
        );
        assert_eq!(panel.y_desc, "x1 − course (rad)");
    }

    /// The truth is drawn last (on top) in Fig. 9, the zero line first
    /// (under the runs) in Fig. 11.
    #[test]
    fn fig9_truth_is_on_top_and_fig11_zero_line_under() {
        let a = rows(101);
        let fig9 = &section4("", &[series("UESMC", &a, true)])[3];
        let lines = &fig9.panels[0].lines;
        assert_eq!(labels(lines), ["UESMC estimate", "true Ξx"]);
        assert_eq!(lines[1].dash, Dash::Dashed);
        let fig11 = &section5("", 0.5, &[series("UESMC", &a, true)])[1];
        assert_eq!(labels(&fig11.panels[0].lines), ["zero error", "UESMC"]);
    }

    /// A heading turning steadily through ±π is drawn as one continuous
    /// line: no step between two rows is larger than the turn per row.
    #[test]
    fn heading_panel_is_unwrapped_at_the_pi_wraps() {
        let mut a = rows(1001);
        for r in a.iter_mut() {
            // 2 rad/s for 10 s: 20 rad, six wraps.
            let psi = 2.0 * r.t;
            let wrapped = (psi + std::f64::consts::PI).rem_euclid(std::f64::consts::TAU)
                - std::f64::consts::PI;
            r.pose = Some(Pose {
                position: [0.0, 0.0],
                heading: wrapped,
                tilt: 0.0,
            });
        }
        let (_, tilt) = path_figures("", 0.5, &[series("UESMC", &a, false)]);
        let heading = &tilt.panels[1].lines[0].segments;
        assert_eq!(heading.len(), 1);
        let points = &heading[0];
        assert!(points.windows(2).all(|w| (w[1].1 - w[0].1).abs() < 0.021));
        assert!((points.last().unwrap().1 - 20.0).abs() < 1e-9);
    }

    #[test]
    fn path_figures_skip_runs_without_poses_and_bad_poses() {
        let mut a = rows(5);
        for (i, r) in a.iter_mut().enumerate() {
            r.pose = Some(Pose {
                position: [0.1 * i as f64, 0.0],
                heading: 0.0,
                tilt: 0.0,
            });
        }
        a[2].pose.as_mut().unwrap().position[1] = f64::NAN;
        let b = rows(5);
        let (top, tilt) = path_figures(
            "",
            0.5,
            &[series("UESMC", &a, false), series("PID", &b, false)],
        );
        assert_eq!(top.paths.len(), 1);
        assert_eq!(top.paths[0].points.len(), 4);
        assert_eq!(top.extent(), ((0.0, 0.4), (-0.05, 0.05)));
        assert_eq!(labels(&tilt.panels[0].lines), ["UESMC x1", "UESMC tilt λ"]);
    }
}
