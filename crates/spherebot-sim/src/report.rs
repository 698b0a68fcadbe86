//! What every report file says about where it came from ([`Provenance`]),
//! and `metrics.json` ([`MetricsReport`]).

use crate::metrics::Metrics;
use crate::scenario::Scenario;
use serde::ser::SerializeMap;
use serde::{Deserialize, Serialize};
use sha2::{Digest, Sha256};
use std::collections::BTreeMap;
use std::path::Path;

/// The scenario a report was made from.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Source {
    /// Its `name`.
    pub name: String,
    /// SHA-256 of the file's bytes, hex (null for a scenario built in code).
    pub sha256: Option<String>,
}

/// Which version, scenario, controller, gains and seed produced a file.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Provenance {
    /// The spherebot version.
    pub spherebot: String,
    /// The scenario.
    pub scenario: Source,
    /// `[controller] kind` of the run (after command-line options).
    pub controller: String,
    /// `[controller] gains`: the gain preset.
    pub preset: String,
    /// `[controller.overrides]` applied on top (in name order, as applied).
    pub overrides: BTreeMap<String, f64>,
    /// The seed: the sweep's `--seed` for a sweep, `[sensor] seed` for a run.
    pub seed: u64,
}

/// SHA-256 of `bytes`, lower-case hex.
pub fn sha256_hex(bytes: &[u8]) -> String {
    Sha256::digest(bytes)
        .iter()
        .map(|b| format!("{b:02x}"))
        .collect()
}

impl Provenance {
    /// For `scenario`, whose file held `source` (`None` for a scenario
    /// built in code), with `seed`.
    pub fn new(scenario: &Scenario, source: Option<&[u8]>, seed: u64) -> Provenance {
        Provenance {
            spherebot: env!("CARGO_PKG_VERSION").to_string(),
            scenario: Source {
                name: scenario.name.clone(),
                sha256: source.map(sha256_hex),
            },
            controller: scenario.controller.kind.name().to_string(),
            preset: scenario.controller.gains.name().to_string(),
            overrides: scenario
                .controller
                .overrides
                .iter()
                .map(|&(n, v)| (n.to_string(), v))
                .collect(),
            seed,
        }
    }

    /// For `scenario` read from the file `path` (hashed here; an unreadable
    /// file gives no hash), with `seed`.
    pub fn of_file(scenario: &Scenario, path: &Path, seed: u64) -> Provenance {
        Self::new(scenario, std::fs::read(path).ok().as_deref(), seed)
    }

    /// The same source for one run of a comparison: its controller, preset,
    /// overrides and sensor seed.
    pub fn for_run(&self, run: &Scenario) -> Provenance {
        Provenance {
            controller: run.controller.kind.name().to_string(),
            preset: run.controller.gains.name().to_string(),
            overrides: run
                .controller
                .overrides
                .iter()
                .map(|&(n, v)| (n.to_string(), v))
                .collect(),
            seed: run.sensor.seed,
            ..self.clone()
        }
    }
}

/// `metrics.json`: every metric at the top level, then `provenance`.
#[derive(Clone, Debug, Serialize)]
pub struct MetricsReport<'a> {
    /// The metrics.
    #[serde(flatten)]
    pub metrics: &'a Metrics,
    /// Where they came from.
    pub provenance: Provenance,
}

impl<'a> MetricsReport<'a> {
    /// metrics.json of a firmware image's run, as the SITLs write it: this
    /// report and the image that ran under `firmware` (its ELF's SHA-256,
    /// features, controller, preset, period and, where the emulator read
    /// it, its identity line).
    pub fn with_firmware(
        &self,
        identity: &crate::run::Identity,
        line: Option<&str>,
    ) -> Result<serde_json::Value, String> {
        let mut value = serde_json::to_value(self).map_err(|e| format!("metrics.json: {e}"))?;
        let mut firmware = serde_json::json!({
            "sha256": identity.sha256,
            "features": identity.features,
            "controller": identity.controller.name(),
            "preset": identity.preset.name(),
            "period": identity.period,
        });
        if let (Some(line), Some(f)) = (line, firmware.as_object_mut()) {
            f.insert("identity".into(), line.into());
        }
        if let Some(m) = value.as_object_mut() {
            m.insert("firmware".into(), firmware);
        }
        Ok(value)
    }

    /// The report of `metrics` from `provenance`.
    pub fn new(provenance: Provenance, metrics: &'a Metrics) -> Self {
        Self {
            metrics,
            provenance,
        }
    }
}

/// A map written in the order of its entries.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Ordered<V>(pub Vec<(String, V)>);

impl<V: Serialize> Serialize for Ordered<V> {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        let mut map = s.serialize_map(Some(self.0.len()))?;
        for (k, v) in &self.0 {
            map.serialize_entry(k, v)?;
        }
        map.end()
    }
}
