//! A sweep file as a document: the scenario without its `[sweep]` table, the
//! swept keys with their distributions, the checks made before any run, and
//! setting a dotted key in the document.

use super::distribution::{inline, Distribution};
use super::error::SweepError;
use spherebot_sim::error::one_line;
use spherebot_sim::rng::{run_seed, Xoshiro256};
use spherebot_sim::scenario::{ineffective_keys, Ineffective, Scenario, ScenarioError};
use std::path::Path;
use toml::{Table, Value};

/// A scenario error without its (meaningless, re-serialised) line number.
pub(super) fn scenario_problem(e: &ScenarioError) -> String {
    match e.key() {
        Some(k) => format!("{k}: {}", e.message()),
        None => e.message().to_string(),
    }
}

/// One swept key.
#[derive(Clone, Debug, PartialEq)]
pub struct Parameter {
    /// The dotted key, e.g. `robot.shell_mass`.
    pub key: String,
    /// How it is drawn.
    pub distribution: Distribution,
}

/// A scenario document without its `[sweep]` table, and the distributions
/// of that table (in key order).
#[derive(Clone, Debug)]
pub struct Sweep {
    base: Table,
    parameters: Vec<Parameter>,
    central: Scenario,
    text: String,
}

impl Sweep {
    /// Parses a scenario file with a `[sweep]` table and checks it before
    /// any run: every distribution's parameters; the scenario without the
    /// table; each key alone at every value of
    /// [`Distribution::checked_values`] (its support); all keys together at
    /// their central values.
    pub fn from_toml_str(text: &str) -> Result<Sweep, SweepError> {
        let mut doc: Table = match toml::from_str(text) {
            Ok(doc) => doc,
            // The scenario parser gives the better message (line, key).
            Err(e) => {
                return Err(SweepError::plain(match Scenario::from_toml_str(text) {
                    Err(se) => se.to_string(),
                    Ok(_) => e.message().to_string(),
                }))
            }
        };
        let table = match doc.remove("sweep") {
            Some(Value::Table(t)) => t,
            Some(other) => {
                return Err(SweepError::plain(format!(
                    "sweep: must be a table of \"dotted.key\" = {{ distribution = parameters }} (got {})",
                    inline(&other)
                )))
            }
            None => {
                return Err(SweepError::plain(
                    "no [sweep] table: nothing to vary (see scenarios/sweep-example.toml)",
                ))
            }
        };
        // The scenario's own errors, with the lines of the file when the
        // text without its [sweep] section is the same document.
        let without = without_sweep_section(text);
        let same = toml::from_str::<Table>(&without).is_ok_and(|t| t == doc);
        let base_error = |e: ScenarioError| {
            if same {
                Scenario::from_toml_str(&without).map_or_else(|e| e.to_string(), |_| String::new())
            } else {
                scenario_problem(&e)
            }
        };
        let plain = scenario_of(&doc).map_err(|e| SweepError::plain(base_error(e)))?;
        let mut parameters = Vec::new();
        flatten("", &table, &mut parameters)?;
        // An index into a schedule the file leaves at its default
        // ("disturbance.rolling_friction.2.1") indexes the default's breakpoints.
        if let Ok(full) = toml::from_str::<Table>(&plain.to_toml()) {
            for p in &parameters {
                fill_indexed_default(&mut doc, &full, &p.key);
            }
        }
        if parameters.is_empty() {
            return Err(SweepError::plain(
                "[sweep] is empty: nothing to vary (see scenarios/sweep-example.toml)",
            ));
        }
        let central = check(&doc, &parameters)?;
        Ok(Sweep {
            base: doc,
            parameters,
            central,
            text: text.to_string(),
        })
    }

    /// Reads and checks a sweep file; errors are one line starting with the
    /// file's name (and line, when known).
    pub fn from_file(path: &Path) -> Result<Sweep, String> {
        let name = path.display().to_string();
        let text = spherebot_sim::files::read_text_at_most(path, spherebot_sim::files::INPUT_LIMIT)
            .map_err(|e| format!("{name}: {e}"))?;
        Self::from_toml_str(&text).map_err(|e| {
            let e = e.to_string();
            match e.strip_prefix("line ").and_then(|r| r.split_once(": ")) {
                Some((line, rest)) => format!("{name}:{line}: {rest}"),
                None => format!("{name}: {e}"),
            }
        })
    }

    /// Sets `key` to `value` in every run (a command-line override, e.g.
    /// `controller.kind`) and checks the sweep again; a swept key cannot be
    /// fixed.
    pub fn with_fixed(mut self, key: &str, value: impl Into<Value>) -> Result<Sweep, SweepError> {
        if self.parameters.iter().any(|p| p.key == key) {
            return Err(SweepError::key(
                key,
                "is swept, so it cannot also be fixed on the command line",
            ));
        }
        set_path(&mut self.base, key, value.into())
            .map_err(|m| SweepError::plain(format!("{key}: {m}")))?;
        scenario_of(&self.base).map_err(|e| SweepError::plain(scenario_problem(&e)))?;
        self.central = check(&self.base, &self.parameters)?;
        Ok(self)
    }

    /// The keys the file gives (outside `[sweep]`) that have no effect on
    /// its runs, as [`ineffective_keys`] of the scenario at the central values.
    pub fn ineffective(&self) -> Vec<Ineffective> {
        let swept = |k: &str| self.parameters.iter().any(|p| p.key == k);
        ineffective_keys(&self.base, &self.central)
            .into_iter()
            .filter(|i| !swept(&i.key))
            .collect()
    }

    /// The swept keys, in key order (the order of the values of
    /// [`Sweep::sample`] and of the columns of `runs.csv`).
    pub fn parameters(&self) -> &[Parameter] {
        &self.parameters
    }

    /// The scenario with every swept key at its central value.
    pub fn central(&self) -> &Scenario {
        &self.central
    }

    /// The text of the file the sweep was read from (its provenance is this
    /// text's hash).
    pub fn text(&self) -> &str {
        &self.text
    }

    /// The values of run `index`, one per parameter.
    pub fn sample(&self, seed: u64, index: u64) -> Vec<Value> {
        let rs = run_seed(seed, index);
        self.parameters
            .iter()
            .map(|p| p.distribution.sample(&mut Xoshiro256::for_key(rs, &p.key)))
            .collect()
    }

    /// [`Sweep::scenario`], the error with the dotted key at fault when known.
    pub fn scenario_checked(&self, values: &[Value]) -> Result<Scenario, (Option<String>, String)> {
        let mut doc = self.base.clone();
        for (p, v) in self.parameters.iter().zip(values) {
            set_path(&mut doc, &p.key, v.clone())
                .map_err(|m| (Some(p.key.clone()), format!("{}: {m}", p.key)))?;
        }
        scenario_of(&doc).map_err(|e| (e.key().map(String::from), scenario_problem(&e)))
    }

    /// The scenario with the parameters at `values`, or why it is rejected
    /// (one line, `key: problem`).
    pub fn scenario(&self, values: &[Value]) -> Result<Scenario, String> {
        let mut doc = self.base.clone();
        for (p, v) in self.parameters.iter().zip(values) {
            set_path(&mut doc, &p.key, v.clone()).map_err(|m| format!("{}: {m}", p.key))?;
        }
        scenario_of(&doc).map_err(|e| scenario_problem(&e))
    }
}

/// `text` with its `[sweep]` section (header to the next header) blanked,
/// keeping the line numbers of the rest.
fn without_sweep_section(text: &str) -> String {
    let mut inside = false;
    text.lines()
        .map(|l| {
            let t = l.trim_start();
            if t.starts_with('[') {
                let name = t.trim_start_matches('[').split(']').next().unwrap_or("");
                let name = name.trim().trim_matches('"');
                inside = name == "sweep" || name.starts_with("sweep.");
            }
            if inside {
                ""
            } else {
                l
            }
        })
        .collect::<Vec<_>>()
        .join("\n")
}

/// Collects the distributions of `[sweep]`, descending into tables that TOML
/// nested from unquoted dotted keys.
fn flatten(prefix: &str, table: &Table, out: &mut Vec<Parameter>) -> Result<(), SweepError> {
    for (k, v) in table {
        let key = if prefix.is_empty() {
            k.clone()
        } else {
            format!("{prefix}.{k}")
        };
        let nested = match v {
            Value::Table(t) => !t.is_empty() && t.values().all(Value::is_table),
            _ => false,
        };
        if nested {
            if let Value::Table(t) = v {
                flatten(&key, t, out)?;
            }
        } else if out.iter().any(|p| p.key == key) {
            return Err(SweepError::key(&key, "given twice"));
        } else {
            out.push(Parameter {
                distribution: Distribution::parse(&key, v)?,
                key,
            });
        }
    }
    out.sort_by(|a, b| a.key.cmp(&b.key));
    Ok(())
}

/// When `key` indexes an array (a numeric segment) that `doc` does not
/// have, copies that array from `full`, the same scenario with every key
/// written out.
fn fill_indexed_default(doc: &mut Table, full: &Table, key: &str) {
    let segments: Vec<&str> = key.split('.').collect();
    let Some(first_index) = segments.iter().position(|s| s.parse::<usize>().is_ok()) else {
        return;
    };
    let prefix = &segments[..first_index];
    let lookup = |t: &Table| -> Option<Value> {
        let (last, tables) = prefix.split_last()?;
        let mut node = t;
        for seg in tables {
            node = node.get(*seg)?.as_table()?;
        }
        node.get(*last).cloned()
    };
    if lookup(doc).is_none() {
        if let Some(value) = lookup(full) {
            let _ = set_path(doc, &prefix.join("."), value);
        }
    }
}

/// Serialises a document and parses it as a scenario.
fn scenario_of(doc: &Table) -> Result<Scenario, ScenarioError> {
    let text = toml::to_string(doc).unwrap_or_else(|e| {
        // Not expected for a document parsed from TOML: let the scenario
        // parser report it as a syntax error.
        format!(
            "= \"cannot write the document back: {}\"",
            one_line(&e.to_string())
        )
    });
    Scenario::from_toml_str(&text)
}

/// The checks of [`Sweep::from_toml_str`] after the base scenario's; the
/// scenario at the central values.
fn check(base: &Table, parameters: &[Parameter]) -> Result<Scenario, SweepError> {
    let blame = |p: &Parameter, v: &Value, e: &ScenarioError| {
        SweepError::key(
            &p.key,
            format!(
                "{}: the scenario rejects the value {}: {}",
                p.distribution.describe(),
                inline(v),
                scenario_problem(e)
            ),
        )
    };
    for p in parameters {
        for v in p.distribution.checked_values() {
            let mut doc = base.clone();
            set_path(&mut doc, &p.key, v.clone()).map_err(|m| SweepError::key(&p.key, m))?;
            scenario_of(&doc).map_err(|e| blame(p, &v, &e))?;
        }
    }
    let mut doc = base.clone();
    for p in parameters {
        set_path(&mut doc, &p.key, p.distribution.central())
            .map_err(|m| SweepError::key(&p.key, m))?;
    }
    let central = scenario_of(&doc).map_err(|e| {
        let p = e
            .key()
            .and_then(|k| parameters.iter().find(|p| p.key == k))
            .unwrap_or(&parameters[0]);
        SweepError::key(
            &p.key,
            format!(
                "with every swept key at its central value, the scenario is rejected: {}",
                scenario_problem(&e)
            ),
        )
    })?;
    // A swept key that changes nothing gives identical runs (a flat scatter
    // that reads as "insensitive"); unless what decides its effect is swept too.
    let deciders = ["plant.kind", "controller.kind", "estimation.enabled"];
    if !parameters
        .iter()
        .any(|p| deciders.contains(&p.key.as_str()))
    {
        let ineffective = ineffective_keys(&doc, &central);
        for p in parameters {
            let hit = ineffective.iter().find(|i| {
                i.key != "controller.gains"
                    && (p.key == i.key || p.key.starts_with(&format!("{}.", i.key)))
            });
            if let Some(i) = hit {
                return Err(SweepError::key(
                    &p.key,
                    format!(
                        "has no effect on any run, {}: every run would be the same",
                        i.reason
                    ),
                ));
            }
        }
    }
    Ok(central)
}

/// Sets the value at the dotted `key` in `doc`, creating tables on the way;
/// a numeric segment indexes an existing array. (Also how the Python
/// package applies overrides by dotted key.)
pub fn set_path(doc: &mut Table, key: &str, value: Value) -> Result<(), String> {
    let segments: Vec<&str> = key.split('.').collect();
    if segments.iter().any(|s| s.is_empty()) {
        return Err("empty segment in the dotted key".into());
    }
    if !doc.contains_key(segments[0]) && segments.get(1).is_some_and(|n| n.parse::<usize>().is_ok())
    {
        return Err(format!(
            "{} is not in the scenario: an index needs an existing array",
            segments[0]
        ));
    }
    let mut node = doc
        .entry(segments[0])
        .or_insert_with(|| Value::Table(Table::new()));
    for (depth, seg) in segments.iter().enumerate().skip(1) {
        let path = segments[..depth].join(".");
        node = match node {
            Value::Table(t) => {
                let next_is_index = segments
                    .get(depth + 1)
                    .is_some_and(|n| n.parse::<usize>().is_ok());
                if next_is_index && !t.contains_key(*seg) {
                    return Err(format!(
                        "{path}.{seg} is not in the scenario: an index needs an existing array"
                    ));
                }
                t.entry(*seg).or_insert_with(|| Value::Table(Table::new()))
            }
            Value::Array(a) => {
                let len = a.len();
                match seg.parse::<usize>() {
                    Ok(i) if i < len => &mut a[i],
                    _ => {
                        return Err(format!(
                            "{path} is an array of {len}: {seg:?} is not an index below {len}"
                        ))
                    }
                }
            }
            other => {
                return Err(format!(
                    "{path} is {}, not a table: it has no key {seg:?}",
                    inline(other)
                ))
            }
        };
    }
    *node = value;
    Ok(())
}
