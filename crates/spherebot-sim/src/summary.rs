//! The side-by-side summary of a comparison: `summary.json` and `summary.md`.

use crate::metrics::METRIC_NAMES;
use crate::reproduce::Run;
use serde_json::{Map, Value};
use spherebot_core::Preset;

/// `{ "scenario": name, "presets": { preset: { controller: metrics } } }`.
pub fn summary_json(scenario: &str, runs: &[Run]) -> Value {
    let mut presets = Map::new();
    for preset in Preset::ALL {
        let mut table = Map::new();
        for r in runs.iter().filter(|r| r.preset == preset) {
            let m = serde_json::to_value(&r.metrics).unwrap_or(Value::Null);
            table.insert(r.controller.name().to_string(), m);
        }
        presets.insert(preset.name().to_string(), Value::Object(table));
    }
    let mut top = Map::new();
    top.insert("scenario".into(), Value::String(scenario.to_string()));
    top.insert("presets".into(), Value::Object(presets));
    Value::Object(top)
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
        out += &format!("\n## Gains: `{}`\n\n| metric |", preset.name());
        for n in &names {
            out += &format!(" {} |", n.to_uppercase());
        }
        out += "\n|---|";
        out += &"---:|".repeat(names.len());
        out += "\n";
        for metric in METRIC_NAMES {
            out += &format!("| `{metric}` |");
            for n in &names {
                out += &format!(" {} |", cell(&cols[n.as_str()][metric]));
            }
            out += "\n";
        }
    }
    out
}
