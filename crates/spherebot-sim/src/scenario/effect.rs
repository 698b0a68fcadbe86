//! Keys a scenario gives that change nothing in its run: `[estimation]`
//! keys with the estimate off, the 3D plant's keys on the decoupled plant,
//! gains the controller does not read. The parser accepts them (each is
//! meaningful in another scenario); the commands name them on stderr, and a
//! sweep or a tuning that would vary one is refused, since every run would
//! be the same.

use super::{ControllerKind, Scenario};
use crate::plant_spec::PlantKind;
use spherebot_core::gains::GAIN_NAMES;
use spherebot_core::{GainSet, Preset};
use toml::{Table, Value};

/// A key written in a scenario that has no effect on its run.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Ineffective {
    /// The dotted key, e.g. `estimation.gyro_noise` (`controller.gains` for a
    /// preset of which the controller reads only part, or none).
    pub key: String,
    /// Why, one clause, e.g. `[estimation] is off (enabled = true turns it on)`.
    pub reason: String,
}

impl std::fmt::Display for Ineffective {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{} has no effect: {}", self.key, self.reason)
    }
}

/// The sliding-mode gains (18), (21), (29) and the boundary layers: UESMC and NNSMC.
const SLIDING: [&str; 14] = [
    "c1", "c2", "c3", "c4", "lambda1", "lambda2", "lambda3", "lambda4", "k1", "k2", "k3", "k4",
    "phi_x", "phi_y",
];
/// The uncertainty estimators (22)–(27) and the choice of estimator: UESMC.
const ESTIMATOR: [&str; 9] = [
    "ell1",
    "ell2",
    "n1",
    "n2",
    "gamma1",
    "gamma2",
    "rho1",
    "rho2",
    "two_component_ue",
];
/// The weight rates η1..η4 of (31a–d): NNSMC.
const NETWORK: [&str; 4] = ["eta1", "eta2", "eta3", "eta4"];
/// Section 4's PID.
const PID: [&str; 5] = ["kp", "ki", "kd", "torque_limit", "anti_windup"];

impl ControllerKind {
    /// The gains of [`GAIN_NAMES`] this controller reads (none for `none`,
    /// `open-loop` and `lqi`, whose weights are `[controller.lqi]`).
    pub fn gains_used(self) -> Vec<&'static str> {
        let groups: &[&[&'static str]] = match self {
            Self::Uesmc => &[&SLIDING, &ESTIMATOR],
            Self::Nnsmc => &[&SLIDING, &NETWORK],
            Self::Pid => &[&PID],
            Self::None | Self::Lqi | Self::OpenLoop => &[],
        };
        groups.iter().flat_map(|g| g.iter().copied()).collect()
    }

    /// Whether the gain preset changes this controller (UESMC, NNSMC), so
    /// that its results are titled with one; PID reads the same gains in
    /// every preset, LQI none.
    pub fn reads_preset(self) -> bool {
        Preset::ALL
            .into_iter()
            .any(|p| preset_changes(p).iter().any(|g| self.uses_gain(g)))
    }

    /// Whether this controller reads the gain `name` of [`GAIN_NAMES`].
    pub fn uses_gain(self, name: &str) -> bool {
        self.gains_used().contains(&name)
    }

    /// Why `name` is not read, for messages: `UESMC does not use kp (it uses c1, …)`.
    pub fn unused_gain_reason(self, name: &str) -> String {
        let used = self.gains_used();
        if used.is_empty() {
            format!("{} uses none of the preset gains", self.label())
        } else {
            format!(
                "{} does not use {name} (it uses {})",
                self.label(),
                used.join(", ")
            )
        }
    }
}

/// The gains in which `preset` differs from the paper's.
fn preset_changes(preset: Preset) -> Vec<&'static str> {
    let (p, paper) = (GainSet::<f64>::preset(preset), GainSet::<f64>::paper());
    GAIN_NAMES
        .iter()
        .copied()
        .filter(|name| {
            if *name == "two_component_ue" {
                p.two_component_ue != paper.two_component_ue
            } else {
                p.get(name).map(f64::to_bits) != paper.get(name).map(f64::to_bits)
            }
        })
        .collect()
}

/// The keys of the table at `path` in `doc`, dotted (none when absent).
fn keys_under(doc: &Table, path: &[&str]) -> Vec<String> {
    let mut node = doc;
    for seg in path {
        match node.get(*seg) {
            Some(Value::Table(t)) => node = t,
            _ => return Vec::new(),
        }
    }
    let prefix = path.join(".");
    node.keys().map(|k| format!("{prefix}.{k}")).collect()
}

/// The keys written in `doc` that have no effect on the run of `s` (`s` is
/// `doc` resolved, with any command-line `--controller` / `--gains` applied),
/// and a `controller.gains` entry when the preset differs from the paper's
/// in gains the controller does not read.
pub fn ineffective_keys(doc: &Table, s: &Scenario) -> Vec<Ineffective> {
    let mut out = Vec::new();
    let mut push = |key: String, reason: String| out.push(Ineffective { key, reason });
    if s.onboard.estimation.is_none() {
        for key in keys_under(doc, &["estimation"]) {
            if key != "estimation.enabled" {
                push(
                    key,
                    "[estimation] is off (enabled = true feeds the controller the estimate)".into(),
                );
            }
        }
    }
    if s.onboard.estimation.is_some() && s.onboard.hardware.is_none() {
        if let Some(key) = keys_under(doc, &["estimation"])
            .into_iter()
            .find(|k| k == "estimation.servo_time_constant")
        {
            push(
                key,
                "without [hardware] the servo is ideal and the estimator is given its true angle"
                    .into(),
            );
        }
    }
    if s.plant.kind == PlantKind::Decoupled {
        let plant = keys_under(doc, &["plant"])
            .into_iter()
            .filter(|k| k != "plant.kind");
        for key in keys_under(doc, &["robot", "inertia"])
            .into_iter()
            .chain(plant)
        {
            push(
                key,
                "it acts only on the 3D plant ([plant] kind = \"3d\"), and this run's plant is the decoupled one".into(),
            );
        }
    }
    if s.plant.kind == PlantKind::ThreeD && s.onboard.estimation.is_some() {
        if let Some(key) = keys_under(doc, &["plant"])
            .into_iter()
            .find(|k| k == "plant.observe")
        {
            push(
                key,
                "with [estimation] on, the controller sees the estimate".into(),
            );
        }
    }
    let kind = s.controller.kind;
    for key in keys_under(doc, &["controller", "overrides"]) {
        let name = &key["controller.overrides.".len()..];
        if GAIN_NAMES.contains(&name) && !kind.uses_gain(name) {
            push(key.clone(), kind.unused_gain_reason(name));
        }
    }
    if kind != ControllerKind::Lqi {
        for key in keys_under(doc, &["controller", "lqi"]) {
            push(
                key,
                format!(
                    "it sets the LQI, and this run's controller is {}",
                    kind.label()
                ),
            );
        }
    }
    let changes = preset_changes(s.controller.gains);
    let unused: Vec<&str> = changes
        .iter()
        .copied()
        .filter(|g| !kind.uses_gain(g))
        .collect();
    if !unused.is_empty() {
        let preset = s.controller.gains.name();
        let reason = if unused.len() == changes.len() {
            format!(
                "{} reads none of the gains in which {preset} differs from paper ({})",
                kind.label(),
                unused.join(", ")
            )
        } else {
            format!(
                "{} reads only part of the {preset} preset: {} of it are not used",
                kind.label(),
                unused.join(", ")
            )
        };
        push("controller.gains".into(), reason);
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Every gain is read by some controller, and by exactly the ones its
    /// group says: a gain added to the table without a reader shows here.
    #[test]
    fn every_gain_has_a_reader() {
        for name in GAIN_NAMES {
            assert!(
                ControllerKind::ALL.iter().any(|k| k.uses_gain(name)),
                "no controller reads {name}"
            );
        }
        assert!(ControllerKind::Uesmc.uses_gain("two_component_ue"));
        assert!(!ControllerKind::Nnsmc.uses_gain("two_component_ue"));
        assert!(ControllerKind::Nnsmc.uses_gain("phi_x"));
        assert!(!ControllerKind::Uesmc.uses_gain("kp"));
        assert!(ControllerKind::Lqi.gains_used().is_empty());
    }

    /// The presets change the sliding-mode controllers only: PID reads the
    /// same gains in every preset.
    #[test]
    fn only_uesmc_and_nnsmc_read_a_preset() {
        let reading: Vec<_> = ControllerKind::ALL
            .into_iter()
            .filter(|k| k.reads_preset())
            .collect();
        assert_eq!(reading, [ControllerKind::Uesmc, ControllerKind::Nnsmc]);
        assert_eq!(preset_changes(Preset::Paper), Vec::<&str>::new());
        assert_eq!(preset_changes(Preset::Corrected), ["c1", "k2", "n2"]);
    }

    #[test]
    fn observe_under_estimation_on_the_3d_plant_is_named() {
        let text = "[plant]\nkind = \"3d\"\nobserve = \"sensors\"\n[hardware]\n[estimation]\nenabled = true\n";
        let s = Scenario::from_toml_str(text).unwrap();
        let keys: Vec<String> = s
            .ineffective_keys_in(text)
            .into_iter()
            .map(|i| i.key)
            .collect();
        assert_eq!(keys, ["plant.observe"]);
    }
}
