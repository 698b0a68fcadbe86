//! `spherebot reproduce` on a shortened section-4 scenario writes every file,
//! each PNG decodes and is not blank, and summary.json has every key.

use spherebot_sim::metrics::METRIC_NAMES;
mod common;

use common::unique_temp;
use std::path::{Path, PathBuf};
use std::process::Command;

fn scenario_file() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scenarios/paper-section-4.toml")
}

/// A PNG that decodes to an image of more than two colours, with over 1 % of
/// its pixels different from the corner (background) colour.
fn assert_png_not_blank(path: &Path) {
    let decoder = png::Decoder::new(std::io::BufReader::new(std::fs::File::open(path).unwrap()));
    let mut reader = decoder.read_info().unwrap();
    let mut buf = vec![0; reader.output_buffer_size()];
    let info = reader.next_frame(&mut buf).unwrap();
    let bpp = info.line_size / info.width as usize;
    let px: Vec<&[u8]> = buf[..info.buffer_size()].chunks(bpp).collect();
    let background = px[0];
    let differing = px.iter().filter(|p| **p != background).count();
    let mut colours: Vec<&[u8]> = px.clone();
    colours.sort();
    colours.dedup();
    assert!(
        colours.len() > 2,
        "{}: {} colours",
        path.display(),
        colours.len()
    );
    assert!(
        differing * 100 > px.len(),
        "{}: {differing} of {} pixels",
        path.display(),
        px.len()
    );
}

#[test]
fn reproduce_writes_every_file() {
    let out = unique_temp("reproduce");
    let status = Command::new(env!("CARGO_BIN_EXE_spherebot"))
        .args(["reproduce", "--duration", "2", "--scenario"])
        .arg(scenario_file())
        .arg("--section5")
        .arg(scenario_file().with_file_name("paper-section-5.toml"))
        .arg("--out")
        .arg(&out)
        .output()
        .unwrap();
    assert!(
        status.status.success(),
        "{}",
        String::from_utf8_lossy(&status.stderr)
    );
    let stdout = String::from_utf8_lossy(&status.stdout);
    assert!(stdout.contains("| `iae_x1` |"), "{stdout}");
    for preset in ["paper", "corrected"] {
        for c in ["uesmc", "nnsmc", "pid"] {
            let csv = std::fs::read_to_string(out.join(format!("{c}-{preset}.csv"))).unwrap();
            // 2 s at one row per 10 ms, plus the header and t = 0.
            assert_eq!(csv.lines().count(), 1 + 201, "{c}-{preset}.csv");
            let m: serde_json::Value = serde_json::from_str(
                &std::fs::read_to_string(out.join(format!("{c}-{preset}.metrics.json"))).unwrap(),
            )
            .unwrap();
            for key in METRIC_NAMES {
                assert!(m.get(key).is_some(), "{c}-{preset}: {key}");
            }
        }
        for stem in spherebot_plot::STEMS {
            let png = out.join("figures").join(preset).join(format!("{stem}.png"));
            assert_png_not_blank(&png);
            let svg = std::fs::read_to_string(png.with_extension("svg")).unwrap();
            assert!(svg.contains("<svg"), "{stem}.svg");
        }
    }
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    for preset in ["paper", "corrected"] {
        for c in ["uesmc", "nnsmc", "pid"] {
            for key in METRIC_NAMES {
                assert!(
                    summary["presets"][preset][c].get(key).is_some(),
                    "{preset} {c} {key}"
                );
            }
        }
    }
    // LQI runs once, in the robust preset's group, and joins its figures
    // (all but Fig. 9: it has no estimator, like PID).
    assert!(out.join("lqi-robust.csv").is_file());
    assert!(out.join("lqi-robust.metrics.json").is_file());
    for stem in spherebot_plot::STEMS {
        let svg = out.join("figures/robust").join(format!("{stem}.svg"));
        assert_png_not_blank(&svg.with_extension("png"));
        let svg = std::fs::read_to_string(svg).unwrap();
        // Fig. 9 shows the estimators' runs only.
        let labels: &[&str] = if stem == "fig9_estimates" {
            &["UESMC estimate", "NNSMC estimate"]
        } else {
            &["UESMC", "NNSMC", "PID", "LQI"]
        };
        for label in labels {
            assert!(svg.contains(label), "robust {stem}: no {label}");
        }
        assert!(!svg.contains("LQI estimate") && !svg.contains("PID estimate"));
    }
    for key in METRIC_NAMES {
        assert!(
            summary["presets"]["robust"]["lqi"].get(key).is_some(),
            "robust lqi {key}"
        );
    }
    let md = std::fs::read_to_string(out.join("summary.md")).unwrap();
    assert!(md.contains("## Gains: `paper`") && md.contains("## Gains: `corrected`"));
    // The decoupled plant has no path: no path rows, no path figures.
    assert!(!md.contains("path_length"), "{md}");
    assert!(!out.join("figures/paper/top_view.png").exists());
    assert!(!out.join("path-following").exists() && !md.contains("## Path following"));

    // Section 5: the same files, Figs. 10 and 11, and the obstacle headline.
    let s5 = out.join("section-5");
    for preset in ["paper", "corrected"] {
        for c in ["uesmc", "nnsmc", "pid"] {
            assert!(s5.join(format!("{c}-{preset}.csv")).is_file());
            assert!(s5.join(format!("{c}-{preset}.metrics.json")).is_file());
        }
        for stem in spherebot_plot::SECTION5_STEMS {
            assert_png_not_blank(&s5.join("figures").join(preset).join(format!("{stem}.png")));
        }
    }
    for stem in spherebot_plot::SECTION5_STEMS {
        let svg = s5.join("figures/robust").join(format!("{stem}.svg"));
        let svg = std::fs::read_to_string(svg).unwrap();
        assert!(svg.contains("LQI"), "section 5 robust {stem}: no LQI");
    }
    let md5 = std::fs::read_to_string(s5.join("summary.md")).unwrap();
    assert!(md5.contains("largest inclination at the obstacle"), "{md5}");
    assert!(stdout.contains("obstacle_x1_peak"), "{stdout}");
    let _ = std::fs::remove_dir_all(&out);
}

#[test]
fn reproduce_rejects_a_bad_duration_in_one_line() {
    let out = unique_temp("reproduce-bad");
    let r = Command::new(env!("CARGO_BIN_EXE_spherebot"))
        .args(["reproduce", "--duration=-1", "--out"])
        .arg(&out)
        .arg("--scenario")
        .arg(scenario_file())
        .arg("--section5")
        .arg(scenario_file().with_file_name("paper-section-5.toml"))
        .output()
        .unwrap();
    assert_eq!(r.status.code(), Some(1));
    let err = String::from_utf8_lossy(&r.stderr);
    assert_eq!(err.lines().count(), 1, "{err}");
    assert!(err.contains("--duration"), "{err}");
}

/// `--plant 3d`: both sections on the 3D plant. Every run's metrics.json
/// and summary.md carry the path metrics, figures/<preset>/ the top view
/// and the tilt figure beside the paper's; and the runs are those of the
/// 3D scenario file with the same keys (scenarios/plant3d-section-4.toml is
/// section 4 with `[plant] kind = "3d"` and the paper's bodies), metric for
/// metric to rounding.
#[test]
fn reproduce_on_the_3d_plant_writes_the_path_figures() {
    let run = |out: &Path, scenario: &Path, plant: &[&str]| {
        let status = Command::new(env!("CARGO_BIN_EXE_spherebot"))
            .args(["reproduce", "--duration", "1"])
            .args(plant)
            .arg("--scenario")
            .arg(scenario)
            .arg("--section5")
            .arg(scenario_file().with_file_name("paper-section-5.toml"))
            .arg("--out")
            .arg(out)
            .output()
            .unwrap();
        assert!(
            status.status.success(),
            "{}",
            String::from_utf8_lossy(&status.stderr)
        );
    };
    let out = unique_temp("reproduce-3d");
    run(&out, &scenario_file(), &["--plant", "3d"]);
    let file = unique_temp("reproduce-3d-file");
    run(
        &file,
        &scenario_file().with_file_name("plant3d-section-4.toml"),
        &[],
    );
    let paths: Vec<&str> = spherebot_sim::metrics::METRICS
        .iter()
        .filter(|m| m.path)
        .map(|m| m.name)
        .collect();
    let guided: Vec<&str> = spherebot_sim::metrics::METRICS
        .iter()
        .filter(|m| m.guided)
        .map(|m| m.name)
        .collect();
    for dir in [out.to_path_buf(), out.join("section-5")] {
        for preset in ["paper", "corrected", "robust"] {
            for stem in spherebot_plot::PATH_STEMS {
                assert_png_not_blank(&dir.join("figures").join(preset).join(format!("{stem}.png")));
            }
        }
        let md = std::fs::read_to_string(dir.join("summary.md")).unwrap();
        for name in &paths {
            assert!(md.contains(&format!("| `{name}` |")), "{name}");
        }
    }
    // The path-following set: per path the CSV with the guidance columns,
    // the metrics with the cross-track, both figures, a row of summary.md.
    let md = std::fs::read_to_string(out.join("summary.md")).unwrap();
    assert!(md.contains("## Path following"), "{md}");
    let set = out.join("path-following");
    for name in spherebot_lab::reproduce::PATHS {
        assert!(md.contains(&format!("| {name} |")), "{name}: {md}");
        let csv = std::fs::read_to_string(set.join(format!("{name}.csv"))).unwrap();
        let header = csv.lines().next().unwrap();
        assert!(header.ends_with(&spherebot_sim::output::GUIDANCE_HEADER.join(",")));
        // --duration 1 shortens the path runs too: 101 rows and the header.
        assert_eq!(csv.lines().count(), 102, "{name}");
        let m: serde_json::Value = serde_json::from_str(
            &std::fs::read_to_string(set.join(format!("{name}.metrics.json"))).unwrap(),
        )
        .unwrap();
        for key in ["cross_track_rms", "cross_track_max", "path_progress"] {
            assert!(m[key].as_f64().is_some(), "{name} {key}");
        }
        for stem in spherebot_plot::GUIDANCE_STEMS {
            assert_png_not_blank(&set.join("figures").join(name).join(format!("{stem}.png")));
        }
    }
    let metrics = |dir: &Path, stem: &str| -> serde_json::Value {
        let mut m: serde_json::Value = serde_json::from_str(
            &std::fs::read_to_string(dir.join(format!("{stem}.metrics.json"))).unwrap(),
        )
        .unwrap();
        // Every metric at the top level; the provenance names the file.
        m.as_object_mut().unwrap().remove("provenance");
        m
    };
    for stem in ["uesmc-paper", "nnsmc-corrected", "pid-robust", "lqi-robust"] {
        let (a, b) = (metrics(&out, stem), metrics(&file, stem));
        for name in &paths {
            // The `_after_6s` metrics are null for these 1 s runs (by definition).
            let short = name.ends_with("_after_6s") && a[*name].is_null();
            if guided.contains(name) {
                // No [guidance] here: the path-following metrics are null.
                assert!(a[*name].is_null(), "{stem} {name}");
            } else {
                assert!(a[*name].as_f64().is_some() || short, "{stem} {name}");
            }
        }
        // To rounding: the file writes 2/3·Ms·R² as 0.06125, one ulp off the computed one.
        let (a, b) = (a.as_object().unwrap(), b.as_object().unwrap());
        assert_eq!(a.keys().collect::<Vec<_>>(), b.keys().collect::<Vec<_>>());
        for (k, v) in a {
            match (v.as_f64(), b[k].as_f64()) {
                (Some(x), Some(y)) => {
                    assert!(
                        (x - y).abs() <= 1e-9 * x.abs().max(1.0),
                        "{stem} {k}: {x} {y}"
                    )
                }
                _ => assert_eq!(v, &b[k], "{stem} {k}"),
            }
        }
    }
    let _ = std::fs::remove_dir_all(&out);
    let _ = std::fs::remove_dir_all(&file);
}
