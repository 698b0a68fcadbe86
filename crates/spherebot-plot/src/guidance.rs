//! The figures of path following (`[guidance]`, docs/GUIDANCE.md), built
//! as the other figures' models and drawn by the same code path:
//!
//! | file stem | what |
//! | --- | --- |
//! | `guidance_top_view` | the path (black, dashed), each run's true pose (solid, heading arrows) and the pose the guidance law was given (dashed), x–y at equal scales |
//! | `cross_track` | (a) the true pose's signed cross-track error from the path, (b) the lean setpoint λd against the shaft's tilt λ |
//!
//! A run without guidance rows is left out of both; a bad sample breaks
//! its line, as everywhere.

use crate::axes::{time_range, usable};
use crate::figure::{
    colours, constant, divergences, segments, time_span, title, Dash, Figure, Line, Panel, Path,
    Segment, Series, TopView, BLACK,
};
use crate::render;
use spherebot_sim::guidance::PathShape;
use spherebot_sim::run::Row;
use std::path::{Path as FilePath, PathBuf};

/// The file stems written by [`write_guidance_figures`], each as `.png` and `.svg`.
pub const GUIDANCE_STEMS: [&str; 2] = ["guidance_top_view", "cross_track"];

/// Time between two heading arrows on the top view, s.
pub const ARROW_EVERY: f64 = 5.0;

/// Points a circle is drawn with (one every 1°, the start repeated).
const CIRCLE_POINTS: usize = 361;

/// Writes the path-following figures ([`GUIDANCE_STEMS`]) of the guided
/// `runs` on `path` as PNG and SVG into `dir` (created if missing) and
/// returns the paths written. `subtitle` goes into both titles.
///
/// Errors are one line naming the file (or folder) that failed.
pub fn write_guidance_figures(
    dir: &FilePath,
    subtitle: &str,
    path: &PathShape,
    runs: &[Series],
) -> Result<Vec<PathBuf>, String> {
    render::prepare(dir)?;
    let (top, cross) = guidance_figures(subtitle, path, runs);
    let mut written = render::write(dir, &top)?.to_vec();
    written.extend(render::write(dir, &cross)?);
    Ok(written)
}

/// The path as a polyline: a polyline's own points, a circle every 1°
/// from its rightmost point; unusable points break it.
pub(crate) fn path_line(path: &PathShape) -> Vec<Segment> {
    let points: Vec<(f64, f64)> = match path {
        PathShape::Polyline(points) => points.iter().map(|p| (p[0], p[1])).collect(),
        PathShape::Circle { centre, radius, .. } => (0..CIRCLE_POINTS)
            .map(|i| {
                let a = std::f64::consts::TAU * i as f64 / (CIRCLE_POINTS - 1) as f64;
                (centre[0] + radius * a.cos(), centre[1] + radius * a.sin())
            })
            .collect(),
    };
    let mut out = Vec::new();
    let mut current: Segment = Vec::new();
    for p in points {
        if usable(p.0) && usable(p.1) {
            current.push(p);
        } else if !current.is_empty() {
            out.push(std::mem::take(&mut current));
        }
    }
    if !current.is_empty() {
        out.push(current);
    }
    out
}

/// The (x, y) polyline of `f` over `rows` (`None`: no point), broken at
/// unusable points.
fn xy(rows: &[Row], f: impl Fn(&Row) -> Option<(f64, f64)>) -> Vec<Segment> {
    let mut out = Vec::new();
    let mut current: Segment = Vec::new();
    for p in rows.iter().map(f) {
        match p {
            Some((x, y)) if usable(x) && usable(y) => current.push((x, y)),
            _ if !current.is_empty() => out.push(std::mem::take(&mut current)),
            _ => {}
        }
    }
    if !current.is_empty() {
        out.push(current);
    }
    out
}

/// The top view and the cross-track figure ([`GUIDANCE_STEMS`]) of the
/// runs with guidance rows.
pub(crate) fn guidance_figures(
    subtitle: &str,
    path: &PathShape,
    runs: &[Series],
) -> (TopView, Figure) {
    let runs: Vec<Series> = runs
        .iter()
        .filter(|s| s.rows.iter().any(|r| r.guidance.is_some()))
        .copied()
        .collect();
    let colour = colours(&runs);
    let mut references = vec![Line::new(
        "path".into(),
        BLACK,
        Dash::Dashed,
        2,
        path_line(path),
    )];
    let mut paths = Vec::new();
    let x_range = time_range(time_span(&runs));
    let mut cross = vec![Line::new(
        "on the path".into(),
        BLACK,
        Dash::Dotted,
        1,
        constant(x_range, 0.0),
    )];
    let mut lean = Vec::new();
    for (s, &c) in runs.iter().zip(&colour) {
        paths.push(Path {
            label: format!("{} true pose", s.label),
            color: c,
            points: s
                .rows
                .iter()
                .filter_map(|r| {
                    r.pose
                        .map(|p| (r.t, p.position[0], p.position[1], p.heading))
                })
                .filter(|&(t, x, y, h)| usable(t) && usable(x) && usable(y) && usable(h))
                .collect(),
        });
        references.push(Line::new(
            format!("{} pose given to the law", s.label),
            c,
            Dash::Dashed,
            2,
            xy(s.rows, |r| {
                r.guidance.map(|g| (g.estimated[0], g.estimated[1]))
            }),
        ));
        cross.push(Line::new(
            s.label.into(),
            c,
            Dash::Solid,
            2,
            segments(s.rows, |r| r.guidance.map_or(f64::NAN, |g| g.cross_track)),
        ));
        lean.push(Line::new(
            format!("{} tilt λ", s.label),
            c,
            Dash::Solid,
            2,
            segments(s.rows, |r| r.pose.map_or(f64::NAN, |p| p.tilt)),
        ));
        lean.push(Line::new(
            format!("{} lean setpoint λd", s.label),
            c,
            Dash::Dashed,
            2,
            segments(s.rows, |r| r.setpoint[0]),
        ));
    }
    let top = TopView {
        stem: GUIDANCE_STEMS[0],
        title: title("Top view: path, true and estimated pose", subtitle),
        paths,
        arrow_every: ARROW_EVERY,
        references,
    };
    let figure = Figure {
        stem: GUIDANCE_STEMS[1],
        title: title("Path following: cross-track error and lean", subtitle),
        panels: [
            Panel {
                caption: "(a) Cross-track error of the true pose (left of the path +)".into(),
                y_desc: "cross-track (m)".into(),
                lines: cross,
            },
            Panel {
                caption: "(b) Shaft tilt λ (solid) and the law's lean setpoint λd (dashed)".into(),
                y_desc: "rad".into(),
                lines: lean,
            },
        ],
        x_range,
        markers: divergences(&runs, &colour, x_range),
    };
    (top, figure)
}

#[cfg(test)]
mod tests {
    use super::*;
    use spherebot_sim::log::GuidanceRow;
    use spherebot_sim::run::Pose;

    /// A robot 0.1 m left of the line y = 0 driving +x at 0.5 m/s, its
    /// estimate 0.02 m behind, every 10 ms for `n` rows.
    fn guided(n: usize) -> Vec<Row> {
        (0..n)
            .map(|i| {
                let mut r = Row::zero(0.01 * i as f64);
                let x = 0.5 * r.t;
                r.setpoint = [-0.01, 2.857];
                r.pose = Some(Pose {
                    position: [x, 0.1],
                    heading: 0.0,
                    tilt: 0.005,
                });
                r.guidance = Some(GuidanceRow {
                    estimated: [x - 0.02, 0.1, 0.0],
                    cross_track: 0.1,
                    progress: x,
                    heading_error: 0.0,
                });
                r
            })
            .collect()
    }

    fn series<'a>(label: &'a str, rows: &'a [Row]) -> Series<'a> {
        Series {
            label,
            rows,
            has_estimate: false,
            diverged: None,
        }
    }

    fn labels(lines: &[Line]) -> Vec<&str> {
        lines.iter().map(|l| l.label.as_str()).collect()
    }

    #[test]
    fn a_circle_is_closed_and_on_its_radius() {
        let circle = PathShape::Circle {
            centre: [0.0, 2.0],
            radius: 2.0,
            clockwise: false,
        };
        let line = path_line(&circle);
        assert_eq!(line.len(), 1);
        let pts = &line[0];
        assert_eq!(pts.len(), CIRCLE_POINTS);
        for p in pts {
            let r = (p.0.powi(2) + (p.1 - 2.0).powi(2)).sqrt();
            assert!((r - 2.0).abs() < 1e-12, "{r}");
        }
        let (a, b) = (pts[0], pts[pts.len() - 1]);
        assert!((a.0 - b.0).abs() < 1e-12 && (a.1 - b.1).abs() < 1e-12);
        // It passes through the start (0, 0), the bottom of the circle, to 1°.
        let nearest = pts
            .iter()
            .map(|p| (p.0.powi(2) + p.1.powi(2)).sqrt())
            .fold(f64::INFINITY, f64::min);
        assert!(nearest < 2.0 * 0.5f64.to_radians(), "{nearest}");
    }

    #[test]
    fn a_polyline_is_its_points_and_a_bad_point_breaks_it() {
        let corner = PathShape::Polyline(vec![[0.0, 0.0], [4.0, 0.0], [4.0, 30.0]]);
        assert_eq!(
            path_line(&corner),
            vec![vec![(0.0, 0.0), (4.0, 0.0), (4.0, 30.0)]]
        );
        let bad = PathShape::Polyline(vec![[0.0, 0.0], [1.0, 0.0], [f64::NAN, 0.0], [2.0, 1.0]]);
        assert_eq!(
            path_line(&bad),
            vec![vec![(0.0, 0.0), (1.0, 0.0)], vec![(2.0, 1.0)]]
        );
    }

    /// The top view holds the path, each run's true pose and its estimate;
    /// the cross-track figure each run's error and its lean against the
    /// setpoint. Runs without guidance rows are left out.
    #[test]
    fn both_figures_have_every_guided_run() {
        let (a, b) = (guided(101), guided(51));
        let plain = vec![Row::zero(0.0); 10];
        let line = PathShape::Polyline(vec![[0.0, 0.0], [30.0, 0.0]]);
        let (top, cross) = guidance_figures(
            "robust gains",
            &line,
            &[
                series("UESMC", &a),
                series("plain", &plain),
                series("NNSMC", &b),
            ],
        );
        assert_eq!(top.stem, GUIDANCE_STEMS[0]);
        assert_eq!(cross.stem, GUIDANCE_STEMS[1]);
        assert!(top.title.ends_with("(robust gains)"), "{}", top.title);
        let paths: Vec<&str> = top.paths.iter().map(|p| p.label.as_str()).collect();
        assert_eq!(paths, ["UESMC true pose", "NNSMC true pose"]);
        assert_eq!(top.paths[0].points.len(), 101);
        assert_eq!(
            labels(&top.references),
            [
                "path",
                "UESMC pose given to the law",
                "NNSMC pose given to the law"
            ]
        );
        // The estimate is the rows' (x − 0.02, 0.1).
        let est = &top.references[1].segments[0];
        assert_eq!(est.len(), 101);
        assert!((est[100].0 - (0.5 - 0.02)).abs() < 1e-12 && est[100].1 == 0.1);
        // The extent covers the path (to x = 30) and the poses, the
        // estimate starting 0.02 m behind the origin.
        let ((x0, x1), (y0, y1)) = top.extent();
        assert_eq!((x0, x1), (-0.02, 30.0));
        assert!(y0 <= -0.05 && y1 >= 0.1);
        assert_eq!(cross.x_range, (0.0, 1.0));
        assert_eq!(
            labels(&cross.panels[0].lines),
            ["on the path", "UESMC", "NNSMC"]
        );
        assert_eq!(cross.panels[0].value_span(), Some((0.0, 0.1)));
        assert_eq!(
            labels(&cross.panels[1].lines),
            [
                "UESMC tilt λ",
                "UESMC lean setpoint λd",
                "NNSMC tilt λ",
                "NNSMC lean setpoint λd"
            ]
        );
        assert_eq!(cross.panels[1].value_span(), Some((-0.01, 0.005)));
    }

    #[test]
    fn bad_samples_break_the_lines_and_no_run_leaves_the_path() {
        let mut a = guided(5);
        a[2].guidance.as_mut().unwrap().estimated[0] = f64::NAN;
        a[3].guidance.as_mut().unwrap().cross_track = f64::INFINITY;
        a[1].pose.as_mut().unwrap().position[1] = 1e300;
        let line = PathShape::Polyline(vec![[0.0, 0.0], [1.0, 0.0]]);
        let (top, cross) = guidance_figures("", &line, &[series("UESMC", &a)]);
        assert_eq!(top.references[1].segments.len(), 2);
        assert_eq!(top.paths[0].points.len(), 4);
        assert_eq!(cross.panels[0].lines[1].segments.len(), 2);
        let (top, cross) = guidance_figures("", &line, &[]);
        assert_eq!(labels(&top.references), ["path"]);
        assert!(top.paths.is_empty());
        assert_eq!(cross.x_range, (0.0, 1.0));
        assert!(cross.panels[1].lines.is_empty());
    }
}
