//! The side-by-side summary of a comparison: `summary.json` and `summary.md`.

use crate::reproduce::{Run, CONTROLLERS};
use serde::Serialize;
use serde_json::Value;
use spherebot_core::Preset;
use spherebot_sim::metrics::Metrics;
use spherebot_sim::metrics::{DIVERGED, METRICS};
use spherebot_sim::report::{Ordered, Provenance};

/// `summary.json` of a comparison: the metrics of every run, preset by
/// preset, controller by controller, and (when written by a command) where
/// they came from.
#[derive(Clone, Debug, Serialize)]
pub struct ComparisonSummary<'a> {
    /// The scenario's `name`.
    pub scenario: &'a str,
    /// `{ preset: { controller: metrics } }`.
    pub presets: Ordered<Ordered<&'a Metrics>>,
    /// The runs that diverged, `preset/controller` (left out when none did):
    /// their metrics are integrated up to the divergence only, not
    /// comparable with the others'.
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub diverged: Vec<String>,
    /// Where the runs came from.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub provenance: Option<Provenance>,
}

impl<'a> ComparisonSummary<'a> {
    /// The summary of `runs` of `scenario`.
    pub fn new(scenario: &'a str, runs: &'a [Run]) -> Self {
        let presets = Preset::ALL
            .iter()
            .map(|&preset| {
                let table = runs
                    .iter()
                    .filter(|r| r.preset == preset)
                    .map(|r| (r.controller.name().to_string(), &r.metrics))
                    .collect();
                (preset.name().to_string(), Ordered(table))
            })
            .collect();
        let diverged = runs
            .iter()
            .filter(|r| r.log.diverged.is_some())
            .map(|r| format!("{}/{}", r.preset.name(), r.controller.name()))
            .collect();
        Self {
            scenario,
            presets: Ordered(presets),
            diverged,
            provenance: None,
        }
    }
}

/// [`ComparisonSummary`] of `runs` as JSON (no provenance).
pub fn summary_json(scenario: &str, runs: &[Run]) -> Value {
    serde_json::to_value(ComparisonSummary::new(scenario, runs)).unwrap_or(Value::Null)
}

/// A metric value as a table cell: 4 significant digits, `—` for null.
fn cell(v: &Value) -> String {
    match v {
        Value::Null => "—".into(),
        Value::Bool(b) => b.to_string(),
        Value::Number(n) => match n.as_f64() {
            Some(x) if n.is_u64() || n.is_i64() => format!("{x}"),
            Some(x) => format!("{x:.4e}"),
            None => n.to_string(),
        },
        Value::Object(o) => format!(
            "t = {} s: {}",
            o.get("t").map(cell).unwrap_or_default(),
            o.get("reason").and_then(Value::as_str).unwrap_or("")
        ),
        other => other.to_string(),
    }
}

/// One Markdown table per preset: a row per metric, a column per controller.
pub fn summary_markdown(scenario: &str, runs: &[Run]) -> String {
    let json = summary_json(scenario, runs);
    let mut out = format!("# Summary: {scenario}\n");
    for preset in Preset::ALL {
        let table = &json["presets"][preset.name()];
        let Some(cols) = table.as_object() else {
            continue;
        };
        if cols.is_empty() {
            continue;
        }
        let names: Vec<&String> = cols.keys().collect();
        // A run that diverged: marked in its header, its numbers (integrated
        // up to the divergence) in parentheses, out of the comparison.
        let diverged_at = |n: &str| cols[n][DIVERGED].get("t").and_then(Value::as_f64);
        out += &format!("\n## Gains: `{}`\n\n| metric |", preset.name());
        for n in &names {
            match diverged_at(n) {
                Some(t) => out += &format!(" {} ✗ diverged at {t:.3} s |", n.to_uppercase()),
                None => out += &format!(" {} |", n.to_uppercase()),
            }
        }
        out += "\n|---|";
        out += &"---:|".repeat(names.len());
        out += "\n";
        // The path metrics only where a run has them (3D runs).
        let rows = METRICS
            .iter()
            .filter(|m| !m.path || names.iter().any(|n| cols[n.as_str()].get(m.name).is_some()))
            .map(|m| m.name)
            .chain([DIVERGED]);
        for metric in rows {
            out += &format!("| `{metric}` |");
            for n in &names {
                let v = &cols[n.as_str()][metric];
                match diverged_at(n) {
                    Some(_) if metric != DIVERGED && !v.is_null() => {
                        out += &format!(" ({}) |", cell(v));
                    }
                    _ => out += &format!(" {} |", cell(v)),
                }
            }
            out += "\n";
        }
        if names.iter().any(|n| diverged_at(n).is_some()) {
            out += "\n✗ A run that diverged: its numbers, in parentheses, cover only the time up to the divergence and are not comparable with the others'.\n";
        }
    }
    out
}

/// Section 5's headline for `summary.md`: the largest inclination at the
/// obstacle (`obstacle_x1_peak`) per preset and controller, beside the
/// paper's (Fig. 10a).
pub fn obstacle_headline(runs: &[Run]) -> String {
    let mut headline = String::from(
        "\n## Section 5: largest inclination at the obstacle, obstacle_x1_peak (rad)\n\n\
         | gains | UESMC | NNSMC | PID |\n|---|---:|---:|---:|\n\
         | paper's experiment (Fig. 10a) | -1.0e-3 | -2.2e-3 | -4.8e-3 |\n",
    );
    for preset in Preset::ALL {
        headline += &format!("| `{}` (simulated) |", preset.name());
        for c in CONTROLLERS {
            let peak = runs
                .iter()
                .find(|r| r.preset == preset && r.controller == c)
                .and_then(|r| r.metrics.obstacle_x1_peak);
            headline += &match peak {
                Some(p) => format!(" {p:.2e} |"),
                None => " — |".to_string(),
            };
        }
        headline += "\n";
    }
    headline
}
