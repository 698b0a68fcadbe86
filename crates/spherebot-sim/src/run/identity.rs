//! A firmware image's identity (the firmware's `SPHEREBOT_IDENTITY`
//! symbol: its controller, gain preset, period and cargo features, and the
//! SHA-256 of its ELF file) and a scenario checked against it before the
//! image runs in the loop ([`super::simulate_image`]): the SITL runs the
//! image as what it is. A scenario's `[controller] kind`, `gains` and
//! `control_period` that it leaves out take the image's values; one that
//! names another is refused. Either plant is run.

use crate::scenario::{ControllerKind, Scenario};
use sha2::{Digest, Sha256};
use spherebot_core::gains::Preset;

/// The symbol the firmware keeps its identity under.
pub const SYMBOL: &str = "SPHEREBOT_IDENTITY";

/// What the image says it is.
#[derive(Clone, Debug, PartialEq)]
pub struct Identity {
    /// The controller, as a scenario's `[controller] kind`.
    pub controller: ControllerKind,
    /// The gain preset, as a scenario's `[controller] gains`.
    pub preset: Preset,
    /// The loop's period, s.
    pub period: f64,
    /// The image's cargo features.
    pub features: Vec<String>,
    /// SHA-256 of the ELF file, lowercase hex.
    pub sha256: String,
}

impl Identity {
    /// The identity of the ELF file whose bytes are `elf` and whose
    /// `SPHEREBOT_IDENTITY` symbol holds `line`.
    pub fn of_image(line: &str, elf: &[u8]) -> Result<Identity, String> {
        let sha256 = Sha256::digest(elf)
            .iter()
            .map(|b| format!("{b:02x}"))
            .collect();
        Self::parse(line, sha256)
    }

    /// Parses the identity line (`spherebot-firmware controller=… preset=…
    /// period_ms=… features=…`).
    pub fn parse(line: &str, sha256: String) -> Result<Identity, String> {
        let mut words = line.split_whitespace();
        if words.next() != Some("spherebot-firmware") {
            return Err(format!("not a spherebot identity: {line:?}"));
        }
        let (mut controller, mut preset, mut period, mut features) = (None, None, None, None);
        for w in words {
            let (key, value) = w.split_once('=').ok_or(format!("bad word {w:?}"))?;
            match key {
                "controller" => controller = ControllerKind::from_name(value),
                "preset" => preset = Preset::from_name(value),
                "period_ms" => period = value.parse::<u32>().ok().map(|ms| f64::from(ms) / 1000.0),
                "features" => features = Some(value.split(',').map(str::to_string).collect()),
                _ => {}
            }
        }
        match (controller, preset, period, features) {
            (Some(controller), Some(preset), Some(period), Some(features)) => Ok(Identity {
                controller,
                preset,
                period,
                features,
                sha256,
            }),
            _ => Err(format!("incomplete: {line:?}")),
        }
    }

    /// `scenario` as this image runs it: the keys the scenario file (its
    /// TOML text `source`) leaves out take the image's values; a key that
    /// names another value is an error naming it. Either plant (`[plant]
    /// kind`, decoupled or 3D) is the run loop's.
    pub fn apply(&self, scenario: &mut Scenario, source: &str) -> Result<(), String> {
        let doc: toml::Table = source.parse().map_err(|e| format!("{e}"))?;
        let controller = doc.get("controller").and_then(|c| c.as_table());
        let named = |key: &str| controller.is_some_and(|c| c.contains_key(key));
        let image = self.features.join(",");
        if named("kind") {
            if scenario.controller.kind != self.controller {
                return Err(format!(
                    "[controller] kind = {:?}, but the image (features {image}) runs {:?}",
                    scenario.controller.kind.name(),
                    self.controller.name()
                ));
            }
        } else {
            scenario.controller.kind = self.controller;
        }
        if named("gains") {
            if scenario.controller.gains != self.preset {
                return Err(format!(
                    "[controller] gains = {:?}, but the image runs the {:?} preset",
                    scenario.controller.gains.name(),
                    self.preset.name()
                ));
            }
        } else {
            scenario.controller.gains = self.preset;
        }
        // The predictor over the computation delay: compiled in with the
        // feature delay-compensation.
        let predicts = self.features.iter().any(|f| f == "delay-compensation");
        if named("delay_compensation") {
            if scenario.controller.delay_compensation != predicts {
                return Err(format!(
                    "[controller] delay_compensation = {}, but the image (features {image}) {}",
                    scenario.controller.delay_compensation,
                    if predicts {
                        "predicts over its delay"
                    } else {
                        "has no predictor"
                    }
                ));
            }
        } else {
            scenario.controller.delay_compensation = predicts;
        }
        if controller.is_some_and(|c| {
            c.keys().any(|k| {
                !matches!(
                    k.as_str(),
                    "kind" | "gains" | "computation_delay" | "delay_compensation"
                )
            })
        }) {
            return Err(
                "[controller]: the image's gains are compiled in; only kind, gains, computation_delay and delay_compensation may be given"
                    .into(),
            );
        }
        if doc.contains_key("control_period") {
            if (scenario.control_period - self.period).abs() > 1e-12 {
                return Err(format!(
                    "control_period = {}, but the image's loop runs every {} s",
                    scenario.control_period, self.period
                ));
            }
        } else {
            scenario.control_period = self.period;
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::plant_spec::PlantKind;

    fn uesmc() -> Identity {
        Identity::parse(
            "spherebot-firmware controller=uesmc preset=corrected period_ms=10 features=uesmc,test-hang",
            "00".into(),
        )
        .unwrap()
    }

    fn scenario(text: &str) -> Result<Scenario, String> {
        let mut s = Scenario::from_toml_str(text).map_err(|e| e.to_string())?;
        uesmc().apply(&mut s, text)?;
        Ok(s)
    }

    #[test]
    fn the_identity_line_parses() {
        let id = uesmc();
        assert_eq!(id.controller, ControllerKind::Uesmc);
        assert_eq!(id.preset, Preset::Corrected);
        assert_eq!(id.period, 0.01);
        assert_eq!(id.features, ["uesmc", "test-hang"]);
        assert!(Identity::parse("something else", String::new()).is_err());
        assert!(Identity::parse("spherebot-firmware controller=uesmc", String::new()).is_err());
    }

    #[test]
    fn keys_left_out_take_the_images_values() {
        let s = scenario("name = \"x\"\n").unwrap();
        assert_eq!(s.controller.kind, ControllerKind::Uesmc);
        assert_eq!(s.controller.gains, Preset::Corrected);
        assert_eq!(s.control_period, 0.01);
        let s = scenario(
            "control_period = 0.01\n[controller]\nkind = \"uesmc\"\ngains = \"corrected\"\n",
        )
        .unwrap();
        assert_eq!(s.control_period, 0.01);
    }

    #[test]
    fn another_kind_preset_or_period_is_refused_in_one_line_either_plant_is_run() {
        for (text, names) in [
            ("[controller]\nkind = \"pid\"\n", "kind"),
            ("[controller]\ngains = \"paper\"\n", "gains"),
            ("control_period = 0.005\n", "control_period"),
            ("[controller.overrides]\nk1 = 3.0\n", "compiled in"),
            (
                "[controller]\ndelay_compensation = true\n",
                "delay_compensation",
            ),
        ] {
            let e = scenario(text).unwrap_err();
            assert!(e.contains(names) && !e.contains('\n'), "{text}: {e}");
        }
        // The 3D plant is the run loop's, as the decoupled one.
        assert_eq!(
            scenario("[plant]\nkind = \"3d\"\n").unwrap().plant.kind,
            PlantKind::ThreeD
        );
    }
}
