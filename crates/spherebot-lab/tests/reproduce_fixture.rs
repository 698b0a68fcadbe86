//! `spherebot reproduce` keeps its numbers: every metric of every run of
//! section 4 and section 5, bit for bit, against the summaries recorded in
//! `tests/fixtures/reproduce/` (written by `spherebot reproduce` at commit
//! b9e8b81, before the controllers took their references per update: the
//! files are that run's `summary.json` and `section-5/summary.json`,
//! unedited). The comparison is of the JSON text, which prints every float
//! in its shortest round-trip form, so a one-ulp change fails it. The
//! `robust` preset's group (and LQI in it) is not part of the recording.

#[path = "../../spherebot-sim/tests/common/mod.rs"]
mod common;

use spherebot_lab::reproduce::reproduce;
use spherebot_lab::summary::summary_json;
use std::path::Path;

fn check(scenario: &str, fixture: &str) {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let s = common::shipped_scenario(scenario);
    let runs = reproduce(&s).unwrap();
    // The presets beyond the paper's two came later; the paper's are pinned.
    let mut summary = summary_json(&s.name, &runs);
    if let Some(p) = summary["presets"].as_object_mut() {
        p.remove("robust");
    }
    let now = serde_json::to_string_pretty(&summary).unwrap() + "\n";
    let recorded =
        std::fs::read_to_string(root.join("tests/fixtures/reproduce").join(fixture)).unwrap();
    if now != recorded {
        let first = now
            .lines()
            .zip(recorded.lines())
            .enumerate()
            .find(|(_, (a, b))| a != b);
        panic!("{scenario}: metrics differ from {fixture}; first difference (line, now, recorded): {first:?}");
    }
}

#[test]
fn section4_metrics_are_the_recorded_ones() {
    check("paper-section-4.toml", "section-4.summary.json");
}

#[test]
fn section5_metrics_are_the_recorded_ones() {
    check("paper-section-5.toml", "section-5.summary.json");
}
