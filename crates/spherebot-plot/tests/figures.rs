//! Every figure is written, as a PNG of the right size that is not blank and
//! as an SVG that carries its title; bad data does not panic.

use spherebot_plot::{write_figures, Series, SIZE, STEMS};
use spherebot_sim::run::Row;
use std::collections::HashSet;
use std::path::{Path, PathBuf};
use std::time::{SystemTime, UNIX_EPOCH};

/// A fresh folder under the system temp dir, unique per test and process.
fn temp_dir(name: &str) -> PathBuf {
    let nanos = SystemTime::now()
        .duration_since(UNIX_EPOCH)
        .map(|d| d.as_nanos())
        .unwrap_or(0);
    let dir = std::env::temp_dir().join(format!(
        "spherebot-plot-{name}-{}-{nanos}",
        std::process::id()
    ));
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// 2001 rows (every 10 ms over 20 s) of decaying sinusoids; `k` varies the
/// run: decay rate, frequency and amplitude.
fn synthetic(k: f64) -> Vec<Row> {
    (0..=2000)
        .map(|i| {
            let t = i as f64 * 0.01;
            let decay = (-(0.3 + 0.2 * k) * t).exp();
            let wiggle = decay * ((1.5 + k) * t).cos();
            let xi_y = if t < 6.0 {
                0.5
            } else if t < 7.0 {
                0.5 + (t - 6.0)
            } else if t < 13.0 {
                1.5
            } else if t < 14.0 {
                1.5 - (t - 13.0)
            } else {
                0.5
            };
            let x3d = 0.525 * (1.0 - (-5.0 * t).exp()) + 0.02 * k * decay;
            let x7d = 0.06 + 0.1 * (xi_y - 0.5) + 0.01 * k * decay;
            let mut x = [0.0; 8];
            x[0] = 0.1 * wiggle * (1.0 + k);
            x[1] = -0.1 * wiggle;
            x[2] = x3d + 0.2 * wiggle;
            x[3] = 0.3 * wiggle;
            x[4] = 0.5 * t;
            x[5] = 0.5 * (1.0 - decay) + 0.05 * k * wiggle;
            x[6] = x7d - 0.1 * wiggle;
            x[7] = 0.2 * wiggle;
            Row {
                t,
                x,
                torque: [3.6887 + 2.0 * wiggle, xi_y + wiggle * k],
                disturbance: [3.6887, xi_y],
                setpoint: [0.0, 0.5],
                estimate: [3.6887 * (1.0 - decay), xi_y * (1.0 - 0.5 * decay)],
                pendulum_reference: [x3d, x7d],
                true_reference: [0.525, 0.06 + 0.1 * (xi_y - 0.5)],
                faults: Default::default(),
                pose: None,
                guidance: None,
            }
        })
        .collect()
}

fn expected_files(dir: &Path) -> Vec<PathBuf> {
    STEMS
        .iter()
        .flat_map(|s| ["png", "svg"].map(|e| dir.join(format!("{s}.{e}"))))
        .collect()
}

/// Decodes a PNG and checks its size and that something was drawn on it.
fn check_png(path: &Path) {
    let file = std::fs::File::open(path).unwrap();
    let mut decoder = png::Decoder::new(file);
    decoder.set_transformations(png::Transformations::EXPAND);
    let mut reader = decoder.read_info().unwrap();
    let mut buf = vec![0; reader.output_buffer_size()];
    let info = reader.next_frame(&mut buf).unwrap();
    assert_eq!((info.width, info.height), SIZE, "{}", path.display());
    let channels = info.color_type.samples();
    assert!(channels >= 3, "{}: {:?}", path.display(), info.color_type);
    let pixels: Vec<[u8; 3]> = buf[..info.buffer_size()]
        .chunks_exact(channels)
        .map(|p| [p[0], p[1], p[2]])
        .collect();
    let distinct: HashSet<[u8; 3]> = pixels.iter().copied().collect();
    assert!(
        distinct.len() > 2,
        "{}: {} colours",
        path.display(),
        distinct.len()
    );
    let drawn = pixels.iter().filter(|p| **p != [255, 255, 255]).count();
    let fraction = drawn as f64 / pixels.len() as f64;
    assert!(fraction > 0.01, "{}: only {fraction} drawn", path.display());
    // Coloured (not grey) pixels: the runs' lines are there.
    let coloured = pixels
        .iter()
        .filter(|p| p.iter().max().unwrap() - p.iter().min().unwrap() > 60)
        .count();
    assert!(
        coloured > 500,
        "{}: {coloured} coloured pixels",
        path.display()
    );
}

fn check_svg(path: &Path, title_parts: &[&str]) {
    let text = std::fs::read_to_string(path).unwrap();
    assert!(!text.is_empty(), "{}", path.display());
    assert!(text.contains("<svg"), "{}", path.display());
    for part in title_parts {
        assert!(text.contains(part), "{}: no {part:?}", path.display());
    }
}

#[test]
fn every_figure_is_written_and_drawn() {
    let (a, b, c) = (synthetic(0.0), synthetic(1.0), synthetic(2.0));
    let runs = [
        Series {
            label: "UESMC",
            rows: &a,
            has_estimate: true,
            diverged: None,
        },
        Series {
            label: "NNSMC",
            rows: &b,
            has_estimate: true,
            diverged: None,
        },
        Series {
            label: "PID",
            rows: &c,
            has_estimate: false,
            diverged: None,
        },
    ];
    let dir = temp_dir("all");
    let written = write_figures(&dir, "paper gains", &runs).unwrap();
    let expected = expected_files(&dir);
    assert_eq!(written, expected);
    let titles = [
        "Tracking of the spherical shell",
        "Pendulum in the balance subsystem",
        "Pendulum in the velocity subsystem",
        "Uncertainty estimation",
        "Control torques",
    ];
    for (stem, title) in STEMS.iter().zip(titles) {
        check_png(&dir.join(format!("{stem}.png")));
        check_svg(&dir.join(format!("{stem}.svg")), &[title, "paper gains"]);
    }
    // Legends carry the labels.
    let fig7 = std::fs::read_to_string(dir.join("fig7_balance_pendulum.svg")).unwrap();
    for label in ["UESMC x3d", "NNSMC x3", "PID x3d", "reference (true Ξx)"] {
        assert!(fig7.contains(label), "fig7 legend lacks {label:?}");
    }
    let fig9 = std::fs::read_to_string(dir.join("fig9_estimates.svg")).unwrap();
    assert!(fig9.contains("UESMC estimate") && fig9.contains("true Ξy"));
    assert!(!fig9.contains("PID estimate"), "PID has no estimator");
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn nan_diverged_and_empty_runs_do_not_panic() {
    let mut bad = synthetic(1.0);
    for row in bad.iter_mut().skip(300).step_by(7) {
        row.x = [f64::NAN; 8];
        row.estimate[0] = f64::INFINITY;
        row.torque = [f64::NEG_INFINITY, f64::NAN];
    }
    bad.truncate(900); // diverged at 9 s
    bad[899].x[0] = 1e200;
    let mut flat = synthetic(0.0);
    for row in &mut flat {
        row.x = [0.25; 8];
        row.torque = [0.0; 2];
        row.estimate = [1.0, 1.0];
    }
    let all_nan: Vec<Row> = synthetic(2.0)
        .into_iter()
        .map(|mut r| {
            r.x = [f64::NAN; 8];
            r.t = if r.t > 1.0 { f64::NAN } else { r.t };
            r
        })
        .collect();
    let runs = [
        Series {
            label: "diverging",
            rows: &bad,
            has_estimate: true,
            diverged: None,
        },
        Series {
            label: "empty",
            rows: &[],
            has_estimate: true,
            diverged: None,
        },
        Series {
            label: "flat",
            rows: &flat,
            has_estimate: true,
            diverged: None,
        },
        Series {
            label: "all NaN",
            rows: &all_nan,
            has_estimate: false,
            diverged: None,
        },
    ];
    let dir = temp_dir("bad");
    let written = write_figures(&dir, "bad data", &runs).unwrap();
    assert_eq!(written, expected_files(&dir));
    for path in &written {
        assert!(std::fs::metadata(path).unwrap().len() > 0);
    }
    check_png(&dir.join("fig6_shell_tracking.png"));
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn no_runs_at_all_still_gives_empty_axes() {
    let dir = temp_dir("none");
    let written = write_figures(&dir, "", &[]).unwrap();
    assert_eq!(written.len(), 2 * STEMS.len());
    let empty: [Series; 1] = [Series {
        label: "UESMC",
        rows: &[],
        has_estimate: true,
        diverged: None,
    }];
    write_figures(&dir, "empty", &empty).unwrap();
    let svg = std::fs::read_to_string(dir.join("torques.svg")).unwrap();
    assert!(svg.contains("UESMC (no data)"));
    // Both panels say there is nothing to show.
    assert_eq!(svg.matches("no finite data to show").count(), 2, "{svg}");
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn io_failure_is_one_line_naming_the_file() {
    let dir = temp_dir("io");
    // A file where the figures' folder should be.
    let blocker = dir.join("not-a-folder");
    std::fs::write(&blocker, b"x").unwrap();
    let rows = synthetic(0.0);
    let runs = [Series {
        label: "UESMC",
        rows: &rows,
        has_estimate: true,
        diverged: None,
    }];
    let e = write_figures(&blocker, "x", &runs).unwrap_err();
    assert!(e.contains("not-a-folder") && !e.contains('\n'), "{e}");
    // A folder where one figure's file should be.
    let out = dir.join("out");
    std::fs::create_dir_all(out.join("fig9_estimates.svg")).unwrap();
    let e = write_figures(&out, "x", &runs).unwrap_err();
    assert!(e.contains("fig9_estimates.svg") && !e.contains('\n'), "{e}");
    std::fs::remove_dir_all(&dir).ok();
}

/// A 3D run's path figures: both written, drawn and titled; a NaN pose and
/// runs without poses do not panic.
#[test]
fn path_figures_are_written_and_drawn() {
    use spherebot_plot::{write_path_figures, PATH_STEMS};
    use spherebot_sim::run::Pose;
    let mut rows = synthetic(0.0);
    for (i, r) in rows.iter_mut().enumerate() {
        let t = r.t;
        r.pose = Some(Pose {
            position: [0.08 * t, 0.01 * t * t],
            heading: (0.02 * t).atan(),
            tilt: if i == 700 { f64::NAN } else { 0.1 * (t).sin() },
        });
    }
    let plain = synthetic(1.0);
    let dir = temp_dir("path");
    let runs = [
        Series {
            label: "UESMC",
            rows: &rows,
            has_estimate: false,
            diverged: None,
        },
        Series {
            label: "PID",
            rows: &plain,
            has_estimate: false,
            diverged: None,
        },
    ];
    let written = write_path_figures(&dir, "corrected gains", 0.5, &runs).unwrap();
    assert_eq!(written.len(), 4);
    for stem in PATH_STEMS {
        check_png(&dir.join(format!("{stem}.png")));
    }
    check_svg(&dir.join("top_view.svg"), &["Top view", "corrected gains"]);
    check_svg(&dir.join("tilt_vs_x1.svg"), &["tilt", "corrected gains"]);
    let _ = std::fs::remove_dir_all(&dir);
}

/// A sweep of `n` runs of `controller` over one swept key, every metric
/// `metric(i)` (`None`: null), run i failed when i % 5 = 0.
fn sweep_table(
    controller: spherebot_sim::scenario::ControllerKind,
    n: u32,
    metric: impl Fn(u32) -> Option<f64>,
) -> spherebot_plot::sweep::SweepRuns {
    use spherebot_sim::metrics::METRICS;
    spherebot_plot::sweep::SweepRuns {
        scenario: "robustness".into(),
        controller: controller.name().into(),
        preset: "paper".into(),
        requested: u64::from(n),
        success: (0..n).map(|i| i % 5 != 0).collect(),
        keys: vec!["robot.shell_mass".into()],
        distributions: vec!["uniform(1, 2)".into()],
        key_values: vec![(0..n)
            .map(|i| Some(1.0 + f64::from(i) / f64::from(n)))
            .collect()],
        metrics: METRICS
            .iter()
            .map(|m| (m.name.to_string(), (0..n).map(&metric).collect()))
            .collect(),
    }
}

/// A sweep's figures name the controller (LQI has no gain preset), and
/// are all written with their stems.
#[test]
fn sweep_figures_name_the_controller() {
    use spherebot_plot::sweep::{write_sweep_figures, HISTOGRAM_METRICS};
    use spherebot_sim::scenario::ControllerKind;
    let dir = temp_dir("sweep-lqi");
    let lqi = sweep_table(ControllerKind::Lqi, 30, |i| Some(0.1 * f64::from(i)));
    let written = write_sweep_figures(&dir, &lqi).unwrap();
    assert_eq!(written.len(), 2 * (HISTOGRAM_METRICS.len() + 1));
    let hist = std::fs::read_to_string(dir.join("hist_iae_x1.svg")).unwrap();
    assert!(hist.contains("Sweep robustness (LQI): iae_x1"), "{hist}");
    assert!(hist.contains("succeeded (24)") && hist.contains("failed (6)"));
    assert!(!hist.contains("no finite data"));
    let scatter = std::fs::read_to_string(dir.join("scatter_robot.shell_mass.svg")).unwrap();
    assert!(scatter.contains("(LQI): iae_x1 against robot.shell_mass"));
    let uesmc = sweep_table(ControllerKind::Uesmc, 4, |_| Some(1.0));
    write_sweep_figures(&dir, &uesmc).unwrap();
    let hist = std::fs::read_to_string(dir.join("hist_x1_final.svg")).unwrap();
    assert!(
        hist.contains("Sweep robustness (UESMC, paper gains)"),
        "{hist}"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

/// Metrics that are all null, NaN or infinite: every figure is still
/// written, says it has no data and how many runs were left out.
#[test]
fn a_sweep_without_finite_metrics_says_so() {
    use spherebot_plot::sweep::write_sweep_figures;
    use spherebot_sim::scenario::ControllerKind;
    let dir = temp_dir("sweep-nan");
    let table = sweep_table(ControllerKind::Pid, 6, |i| match i % 3 {
        0 => None,
        1 => Some(f64::NAN),
        _ => Some(f64::INFINITY),
    });
    let written = write_sweep_figures(&dir, &table).unwrap();
    for path in written
        .iter()
        .filter(|p| p.extension().is_some_and(|e| e == "svg"))
    {
        let svg = std::fs::read_to_string(path).unwrap();
        assert!(svg.contains("no finite data to show"), "{}", path.display());
        assert!(
            svg.contains("6 without a finite value left out"),
            "{}",
            path.display()
        );
    }
    let _ = std::fs::remove_dir_all(&dir);
}

/// A guided run's figures: both written, drawn and titled, on a polyline
/// and on a circle; a NaN estimate and a run without guidance do not panic.
#[test]
fn guidance_figures_are_written_and_drawn() {
    use spherebot_plot::{write_guidance_figures, GUIDANCE_STEMS};
    use spherebot_sim::guidance::PathShape;
    use spherebot_sim::log::GuidanceRow;
    use spherebot_sim::run::Pose;
    // Round the circle of radius 2 about (0, 2) at 0.5 m/s, 0.1 m outside
    // it, the estimate drifting 1 cm/s inwards.
    let mut rows = synthetic(0.0);
    for (i, r) in rows.iter_mut().enumerate() {
        let (t, a) = (r.t, 0.25 * r.t);
        let (rho, est) = (2.1, 2.1 - 0.01 * r.t);
        r.setpoint = [0.0875, 2.857];
        r.pose = Some(Pose {
            position: [rho * a.sin(), 2.0 - rho * a.cos()],
            heading: a,
            tilt: 0.0875 * (1.0 - (-t).exp()),
        });
        r.guidance = Some(GuidanceRow {
            estimated: [
                if i == 900 { f64::NAN } else { est * a.sin() },
                2.0 - est * a.cos(),
                a,
            ],
            cross_track: -0.1,
            progress: 2.0 * a,
            heading_error: 0.0,
        });
    }
    let plain = synthetic(1.0);
    let runs = [
        Series {
            label: "UESMC",
            rows: &rows,
            has_estimate: false,
            diverged: None,
        },
        Series {
            label: "PID",
            rows: &plain,
            has_estimate: false,
            diverged: None,
        },
    ];
    for (name, path) in [
        (
            "circle",
            PathShape::Circle {
                centre: [0.0, 2.0],
                radius: 2.0,
                clockwise: false,
            },
        ),
        (
            "corner",
            PathShape::Polyline(vec![[0.0, 0.0], [4.0, 0.0], [4.0, 30.0]]),
        ),
    ] {
        let dir = temp_dir(&format!("guidance-{name}"));
        let written = write_guidance_figures(&dir, "robust gains", &path, &runs).unwrap();
        assert_eq!(written.len(), 2 * GUIDANCE_STEMS.len());
        for stem in GUIDANCE_STEMS {
            check_png(&dir.join(format!("{stem}.png")));
        }
        check_svg(
            &dir.join("guidance_top_view.svg"),
            &[
                "true and estimated pose",
                "robust gains",
                "pose given to the law",
            ],
        );
        check_svg(
            &dir.join("cross_track.svg"),
            &["cross-track", "robust gains", "lean setpoint"],
        );
        let _ = std::fs::remove_dir_all(&dir);
    }
}

/// Every time-series figure (Figs. 6–11, the torques, the 3D tilt and
/// heading panels) marks the time a run diverged, in both panels, with a
/// label naming the run and the time; a run that did not diverge gets no
/// mark.
#[test]
fn figures_mark_where_a_run_diverged() {
    use spherebot_plot::{write_path_figures, write_section5_figures};
    use spherebot_sim::run::Pose;
    let mut fell = synthetic(1.0);
    fell.truncate(901); // diverged at 9 s
    for r in &mut fell {
        r.pose = Some(Pose {
            position: [0.08 * r.t, 0.0],
            heading: 0.0,
            tilt: 0.1,
        });
    }
    let held = synthetic(0.0);
    let runs = [
        Series {
            label: "UESMC",
            rows: &fell,
            has_estimate: true,
            diverged: Some(9.0),
        },
        Series {
            label: "PID",
            rows: &held,
            has_estimate: false,
            diverged: None,
        },
    ];
    let dir = temp_dir("diverged");
    let mut written = write_figures(&dir, "paper gains", &runs).unwrap();
    // The obstacle at 8 s: 9 s is inside Fig. 10's window (7 s to 12 s).
    written.extend(write_section5_figures(&dir, "paper gains", 8.0, &runs).unwrap());
    written.extend(write_path_figures(&dir, "paper gains", 0.5, &runs).unwrap());
    let mut checked = 0;
    for path in written
        .iter()
        .filter(|p| p.extension().is_some_and(|e| e == "svg"))
        .filter(|p| !p.ends_with("top_view.svg"))
    {
        let svg = std::fs::read_to_string(path).unwrap();
        assert_eq!(
            svg.matches("UESMC diverged at 9.000 s").count(),
            2,
            "{}: one mark per panel",
            path.display()
        );
        assert!(!svg.contains("PID diverged"), "{}", path.display());
        checked += 1;
    }
    assert_eq!(checked, STEMS.len() + 2 + 1);
    // Outside Fig. 10's window (obstacle at 2 s: 1 s to 6 s) there is no mark.
    let far = temp_dir("diverged-far");
    write_section5_figures(&far, "", 2.0, &runs).unwrap();
    let fig10 = std::fs::read_to_string(far.join("fig10_obstacle.svg")).unwrap();
    assert!(!fig10.contains("diverged at"), "{fig10}");
    let fig11 = std::fs::read_to_string(far.join("fig11_velocity_error.svg")).unwrap();
    assert_eq!(fig11.matches("UESMC diverged at 9.000 s").count(), 2);
    std::fs::remove_dir_all(&dir).ok();
    std::fs::remove_dir_all(&far).ok();
}
