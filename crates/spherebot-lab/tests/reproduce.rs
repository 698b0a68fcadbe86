//! Section 4 comparison: the paper's ordering where it holds with the
//! corrected preset, and the summary's shape.

#[path = "../../spherebot-sim/tests/common/mod.rs"]
mod common;

use spherebot_core::Preset;
use spherebot_lab::reproduce::{reproduce, Run};
use spherebot_lab::summary::{summary_json, summary_markdown};
use spherebot_sim::metrics::METRIC_NAMES;
use spherebot_sim::scenario::{ControllerKind, Scenario};

fn find(runs: &[Run], c: ControllerKind, p: Preset) -> &Run {
    runs.iter()
        .find(|r| r.controller == c && r.preset == p)
        .expect("every pair is run")
}

/// The claims of section 4 that hold with ERRATA's corrected gains: UESMC
/// converges faster than PID (Fig. 6a) and rejects the friction ramps
/// better (Fig. 6b), and estimates Ξx better than NNSMC (Fig. 9a).
#[test]
fn corrected_uesmc_beats_the_baselines_where_the_paper_says() {
    let runs = reproduce(&Scenario::section4()).unwrap();
    // Three controllers under three presets, and LQI with the robust one.
    assert_eq!(runs.len(), 10);
    let p = Preset::Corrected;
    let u = &find(&runs, ControllerKind::Uesmc, p).metrics;
    let n = &find(&runs, ControllerKind::Nnsmc, p).metrics;
    let pid = &find(&runs, ControllerKind::Pid, p).metrics;
    eprintln!("iae_x1: uesmc {} pid {}", u.iae_x1, pid.iae_x1);
    eprintln!(
        "iae_e6_after_6s: uesmc {:?} pid {:?}",
        u.iae_e6_after_6s, pid.iae_e6_after_6s
    );
    eprintln!(
        "max_abs_e6_after_6s: uesmc {:?} nnsmc {:?}",
        u.max_abs_e6_after_6s, n.max_abs_e6_after_6s
    );
    eprintln!(
        "iae_xi_x_err: uesmc {:?} nnsmc {:?}",
        u.iae_xi_x_err, n.iae_xi_x_err
    );
    assert!(u.iae_x1 < pid.iae_x1);
    assert!(u.iae_e6_after_6s.unwrap() < pid.iae_e6_after_6s.unwrap());
    assert!(u.max_abs_e6_after_6s.unwrap() < n.max_abs_e6_after_6s.unwrap());
    assert!(u.iae_xi_x_err.unwrap() < n.iae_xi_x_err.unwrap());
    assert_eq!(pid.iae_xi_x_err, None);

    let json = summary_json("paper-section-4", &runs);
    for preset in Preset::ALL {
        let order: Vec<&String> = json["presets"][preset.name()]
            .as_object()
            .unwrap()
            .keys()
            .collect();
        let want: &[&str] = if preset == Preset::Robust {
            &["uesmc", "nnsmc", "pid", "lqi"]
        } else {
            &["uesmc", "nnsmc", "pid"]
        };
        assert_eq!(order, want);
        for &c in want {
            for m in METRIC_NAMES {
                assert!(
                    json["presets"][preset.name()][c].get(m).is_some(),
                    "{preset:?} {c} {m}"
                );
            }
        }
    }
    let md = summary_markdown("paper-section-4", &runs);
    assert!(md.contains("| `iae_x1` |") && md.contains("## Gains: `corrected`"));
}

/// The comparison pipeline writes every run's CSV and metrics, the
/// summaries with their provenance, all at once when committed.
#[test]
fn the_comparison_pipeline_writes_its_files_on_commit() {
    use spherebot_sim::report::Provenance;
    let dir = common::temp_dir("compare");
    let mut s = Scenario::section4();
    s.duration = 0.05;
    let provenance = Provenance::new(&s, Some(b"duration = 0.05\n"), 1);
    let done =
        spherebot_lab::comparison::compare(&s, &dir, &provenance, &|_| "\nextra\n".into()).unwrap();
    // Nothing is in place before the commit.
    assert!(!dir.join("summary.json").exists());
    // UESMC, NNSMC, PID × paper, corrected, robust, and LQI.
    assert_eq!(done.runs.len(), 10);
    assert!(done.markdown.ends_with("\nextra\n"));
    done.commit(Vec::new()).unwrap();
    for stem in ["uesmc-paper", "nnsmc-corrected", "pid-paper"] {
        let csv = std::fs::read_to_string(dir.join(format!("{stem}.csv"))).unwrap();
        assert_eq!(csv.lines().count(), 7, "{stem}");
        let m: serde_json::Value = serde_json::from_str(
            &std::fs::read_to_string(dir.join(format!("{stem}.metrics.json"))).unwrap(),
        )
        .unwrap();
        let (controller, preset) = stem.split_once('-').unwrap();
        assert_eq!(m["provenance"]["controller"], controller);
        assert_eq!(m["provenance"]["preset"], preset);
        assert_eq!(
            m["provenance"]["scenario"]["sha256"],
            spherebot_sim::report::sha256_hex(b"duration = 0.05\n")
        );
        assert!(m["iae_x1"].is_number());
    }
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("summary.json")).unwrap()).unwrap();
    assert_eq!(
        summary["provenance"]["spherebot"],
        env!("CARGO_PKG_VERSION")
    );
    assert!(std::fs::read_to_string(dir.join("summary.md"))
        .unwrap()
        .ends_with("\nextra\n"));
    std::fs::remove_dir_all(&dir).unwrap();
}
