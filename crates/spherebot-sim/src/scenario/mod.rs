//! Scenario files (TOML): what to simulate, with which robot and controller.
//!
//! A file is read into the typed document of `document` (serde with
//! `deny_unknown_fields`, through `serde_path_to_error` so that an error
//! names its dotted key, and toml's span gives its line), then resolved
//! against [`Scenario::section4`] key by key and validated (`resolve`).
//! [`Scenario::to_toml`] writes the same document with every key filled in
//! (`write`). Docs: docs/SCENARIO.md.

mod document;
mod effect;
mod error;
mod resolve;
mod write;

pub use effect::{ineffective_keys, Ineffective};
pub use error::ScenarioError;

use crate::actuator::ActuatorModel;
use crate::disturbance::{Pulse, Schedule};
use crate::plant_spec::PlantSpec;
use crate::sensor::SensorModel;
use spherebot_core::{Preset, RobotParams};
use std::path::Path;

/// Which controller closes the loop.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ControllerKind {
    /// τ = 0 (open loop).
    None,
    /// The paper's uncertainty-estimator sliding-mode controller, section 3.
    Uesmc,
    /// The neural-network sliding-mode baseline of section 4.
    Nnsmc,
    /// The PID baseline of section 4.
    Pid,
    /// LQI on the linearised model, beyond the paper (`[controller.lqi]`).
    Lqi,
    /// Torques from the schedules `torque_x`, `torque_y` (experiments, identification).
    OpenLoop,
}

impl ControllerKind {
    /// All kinds.
    pub const ALL: [ControllerKind; 6] = [
        Self::None,
        Self::Uesmc,
        Self::Nnsmc,
        Self::Pid,
        Self::Lqi,
        Self::OpenLoop,
    ];

    /// The name used in scenario files and on the command line.
    pub fn name(self) -> &'static str {
        match self {
            Self::None => "none",
            Self::Uesmc => "uesmc",
            Self::Nnsmc => "nnsmc",
            Self::Pid => "pid",
            Self::Lqi => "lqi",
            Self::OpenLoop => "open-loop",
        }
    }

    /// The name in figures and tables: `UESMC`, `NNSMC`, `PID`, `open loop`.
    pub fn label(self) -> &'static str {
        match self {
            Self::None => "open loop",
            Self::Uesmc => "UESMC",
            Self::Nnsmc => "NNSMC",
            Self::Pid => "PID",
            Self::Lqi => "LQI",
            Self::OpenLoop => "scheduled torques",
        }
    }

    /// The kind called `name`.
    pub fn from_name(name: &str) -> Option<Self> {
        Self::ALL.into_iter().find(|k| k.name() == name)
    }
}

/// The `[controller]` table.
#[derive(Clone, Debug, PartialEq)]
pub struct ControllerSpec {
    /// `kind`.
    pub kind: ControllerKind,
    /// `gains`: the preset the gains start from.
    pub gains: Preset,
    /// `[controller.overrides]`: single gains by paper name, applied in order
    /// on top of the preset (names checked against `spherebot_core::gains::GAIN_NAMES`).
    pub overrides: Vec<(&'static str, f64)>,
    /// `[controller.model]`: the controller's model of the robot, when it
    /// differs from the plant's `[robot]` (parameter mismatch); keys left out
    /// take the plant's values.
    pub model: Option<RobotParams<f64>>,
    /// `[controller.lqi]`: the weights and design point of the LQI
    /// (`state_weights` = diag(Q) on (e, ė, q − q*, q̇, ι), `torque_weight`
    /// = R, both channels; `design_disturbance` = (Ξx*, Ξy*)).
    pub lqi: crate::lqi_design::LqiSpec,
    /// `torque_x`, `torque_y`: the schedules of the `open-loop` controller
    /// (zero by default), N·m.
    pub open_loop: [Schedule; 2],
    /// `computation_delay`: time from a sample to its torque reaching the
    /// plant (a microcontroller's update time), s; a whole multiple of `step`,
    /// less than `control_period`. 0 = the torque acts at the sample.
    pub computation_delay: f64,
    /// `delay_compensation`: the controller computes from the state
    /// predicted to the instant its torque is applied
    /// (spherebot_core::predictor), over `computation_delay`.
    pub delay_compensation: bool,
}

/// A whole scenario.
#[derive(Clone, Debug, PartialEq)]
pub struct Scenario {
    /// `name`.
    pub name: String,
    /// `duration`, s.
    pub duration: f64,
    /// `step`: the RK4 step, s.
    pub step: f64,
    /// `control_period`: the controller's sample period T, a whole multiple of `step`, s.
    pub control_period: f64,
    /// `output_period`: one trajectory row every this many seconds.
    pub output_period: f64,
    /// `[robot]`.
    pub robot: RobotParams<f64>,
    /// `[initial]`: x1..x8 at t = 0.
    pub initial: [f64; 8],
    /// `[reference] velocity`: θ̇d(t) of (16), rad/s, a number or `[t, value]`
    /// breakpoints; given to the controller at every sample, which integrates
    /// its own x5d from it.
    pub reference_velocity: Schedule,
    /// `[reference] lean`: x1d(t) of (15), rad (0 by default), as `velocity`.
    pub reference_lean: Schedule,
    /// `[disturbance] eccentric_torque`: Ξx(t), N·m.
    pub eccentric_torque: Schedule,
    /// `[disturbance] rolling_friction`: Ξy(t), N·m.
    pub rolling_friction: Schedule,
    /// `[disturbance] rolling_friction_opposes`: on the decoupled plant, Ξy
    /// opposes the rolling and vanishes at rest, Ξy·x6/max(|x6|, rate) with
    /// `plant.rolling_resistance_rate` (the 3D plant's `opposing` form);
    /// false: the paper's constant torque of (11). `[initial] rest = true`
    /// turns it on.
    pub rolling_friction_opposes: bool,
    /// `[[disturbance.pulse]]`: torque pulses added to Ξx or Ξy.
    pub pulses: Vec<Pulse>,
    /// `[sensor]`: what the controller measures (perfect by default).
    pub sensor: SensorModel,
    /// `[actuator]`: torque and slew limits (none by default).
    pub actuator: ActuatorModel,
    /// `[controller]`.
    pub controller: ControllerSpec,
    /// `[plant]` and `[robot.inertia]`: the decoupled model by default.
    pub plant: PlantSpec,
    /// `[hardware]` and `[estimation]`: the on-board chain (off by default).
    pub onboard: crate::onboard::OnboardSpec,
    /// `[startup]`: the switch-on sequence (spherebot_core::startup) with
    /// its rates; `None`: the setpoints are `[reference]` from t = 0.
    pub startup: Option<spherebot_core::startup::StartupConfig<f64>>,
    /// `[guidance]`: path following on the 3D plant; when present it sets
    /// the setpoints instead of `[reference]` (docs/GUIDANCE.md).
    pub guidance: Option<crate::guidance::GuidanceSpec>,
}

/// Section 4's Ξx: Ms·g·E with E = 47/375, i.e. exactly mp·g·l/2 (ERRATA).
fn section4_eccentric_torque() -> f64 {
    3.0 * 9.81 * 47.0 / 375.0
}

/// Section 4's Ξy (ERRATA item 8): 0.5 N·m, ramps to 1.5 on [6, 7) s and back on [13, 14) s.
const SECTION4_ROLLING_FRICTION: [(f64, f64); 5] =
    [(0.0, 0.5), (6.0, 0.5), (7.0, 1.5), (13.0, 1.5), (14.0, 0.5)];

/// The most integration steps a run may take (~6 min at 0.35 µs per step):
/// a longer run is almost surely a typo in `duration` or `step`.
pub const MAX_STEPS: f64 = 1e9;

/// The longest sensor delay, in control samples.
pub const MAX_DELAY: u64 = 100_000;

impl Scenario {
    /// `Err(message)` when duration/step exceeds [`MAX_STEPS`] (also for a
    /// `duration` changed after parsing, e.g. by a command-line option).
    pub fn check_steps(&self) -> Result<(), String> {
        let steps = self.duration / self.step;
        if steps.is_finite() && steps <= MAX_STEPS {
            Ok(())
        } else {
            Err(format!(
                "duration / step = {steps:.3e} steps, more than the {MAX_STEPS:.0e} a run may take"
            ))
        }
    }

    /// With `kind = "lqi"`, why the LQI cannot be designed from the
    /// controller's model, `control_period` and `[controller.lqi]` (the run
    /// would refuse it): the key to blame and the reason, with the values.
    /// `None` for another controller or a design that succeeds.
    pub fn lqi_design_problem(&self) -> Option<(&'static str, String)> {
        use crate::error::shortest;
        use crate::lqi_design::{design, LqiDesignError};
        if self.controller.kind != ControllerKind::Lqi {
            return None;
        }
        let model = self.controller.model.unwrap_or(self.robot);
        let spec = &self.controller.lqi;
        let error = design(&model, self.control_period, spec).err()?;
        // Six figures: the defaults are computed (Bryson's 1/0.2² prints as 24.999999999999996).
        let figure = |x: f64| shortest(format!("{x:.5e}").parse().unwrap_or(x));
        let channel = |ch: usize| ["balance (Σ_X)", "velocity (Σ_Y)"][ch.min(1)];
        let weights = |ch: usize| {
            let w = &spec.weights[ch.min(1)];
            format!(
                "state_weights = [{}], torque_weight = {}",
                w.state.map(figure).join(", "),
                figure(w.torque)
            )
        };
        Some(match error {
            LqiDesignError::NoEquilibrium(ch) => (
                "controller.lqi.design_disturbance",
                format!(
                    "the {} channel has no equilibrium under this torque: it exceeds what the pendulum can balance, mp·g·l (got [{}])",
                    channel(ch),
                    spec.design_disturbance.map(figure).join(", ")
                ),
            ),
            LqiDesignError::BadWeight(ch) => (
                "controller.lqi.state_weights",
                format!(
                    "the weights must be finite and ≥ 0, the torque weight positive (got {})",
                    weights(ch)
                ),
            ),
            LqiDesignError::Riccati(ch) => (
                "controller.lqi",
                format!(
                    "no LQI can be designed for the {} channel: the discrete Riccati equation does not converge with these weights (got {}): weights many orders of magnitude apart overflow it",
                    channel(ch),
                    weights(ch)
                ),
            ),
        })
    }

    /// The simulation of section 4: the section-4 robot from x1(0) = 0.1 rad,
    /// θ̇d = 0.5 rad/s, Ξx = Ms·g·47/375, the Ξy ramps of ERRATA item 8, 20 s
    /// with RK4 step and control period 1e-4 s, UESMC with the printed gains.
    /// Every key missing from a scenario file takes its value from here.
    pub fn section4() -> Scenario {
        Scenario {
            name: "paper-section-4".to_string(),
            duration: 20.0,
            step: 1e-4,
            control_period: 1e-4,
            output_period: 0.01,
            robot: RobotParams::section4(),
            initial: [0.1, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0],
            reference_velocity: Schedule::constant(0.5),
            reference_lean: Schedule::constant(0.0),
            eccentric_torque: Schedule::constant(section4_eccentric_torque()),
            rolling_friction: Schedule::new(SECTION4_ROLLING_FRICTION.to_vec())
                .expect("the section-4 schedule is sorted and finite"),
            rolling_friction_opposes: false,
            pulses: Vec::new(),
            sensor: SensorModel::default(),
            actuator: ActuatorModel::default(),
            controller: ControllerSpec {
                kind: ControllerKind::Uesmc,
                gains: Preset::Paper,
                overrides: Vec::new(),
                model: None,
                lqi: crate::lqi_design::LqiSpec::default(),
                open_loop: [Schedule::constant(0.0), Schedule::constant(0.0)],
                computation_delay: 0.0,
                delay_compensation: false,
            },
            plant: PlantSpec::default(),
            onboard: crate::onboard::OnboardSpec::default(),
            startup: None,
            guidance: None,
        }
    }

    /// Parses and validates a scenario (see `scenarios/paper-section-4.toml`
    /// for every key). Missing keys take the values of [`Scenario::section4`],
    /// key by key in every table (`[initial]` with only `x3` keeps x1(0) = 0.1).
    pub fn from_toml_str(text: &str) -> Result<Scenario, ScenarioError> {
        let doc = serde_path_to_error::deserialize(toml::Deserializer::new(text))
            .map_err(|e| ScenarioError::from_document(text, &e))?;
        resolve::scenario(text, doc)
    }

    /// [`ineffective_keys`] of the file `text` that resolved to `self`
    /// (with any command-line `--controller` / `--gains` applied to `self`).
    pub fn ineffective_keys_in(&self, text: &str) -> Vec<Ineffective> {
        toml::from_str::<toml::Table>(text)
            .map_or_else(|_| Vec::new(), |doc| ineffective_keys(&doc, self))
    }

    /// Whether `text` has a `[sweep]` table, which a single run ignores
    /// (commands say so on stderr).
    pub fn sweep_table_ignored(text: &str) -> bool {
        toml::from_str::<document::ScenarioDoc>(text).is_ok_and(|d| d.sweep.is_some())
    }

    /// Parses and validates `text`, read from the file `path` (errors name it).
    pub fn from_file_text(path: &Path, text: &str) -> Result<Scenario, ScenarioError> {
        Self::from_toml_str(text).map_err(|e| e.in_file(path))
    }

    /// Reads (at most [`crate::files::INPUT_LIMIT`] bytes), parses and
    /// validates a scenario file; errors name the file.
    pub fn from_file(path: &Path) -> Result<Scenario, ScenarioError> {
        let text = crate::files::read_text_at_most(path, crate::files::INPUT_LIMIT)
            .map_err(|e| ScenarioError::new(None, None, e).in_file(path))?;
        Self::from_toml_str(&text).map_err(|e| e.in_file(path))
    }
}

/// The SI unit of the value at the dotted scenario `key` (as a sweep names
/// it: `robot.shell_mass`, `disturbance.rolling_friction.2.1`), for axis
/// labels; `None` for a key without one (seeds, names, most gains).
pub fn key_unit(key: &str) -> Option<&'static str> {
    let segments: Vec<&str> = key.split('.').collect();
    // A breakpoint's value: [t, value], index 0 the time.
    let schedule = |unit| match segments.last().and_then(|s| s.parse::<usize>().ok()) {
        Some(0) if segments.len() >= 2 && segments[segments.len() - 2].parse::<usize>().is_ok() => {
            Some("s")
        }
        _ => Some(unit),
    };
    let table = segments.first().copied().unwrap_or("");
    let last = segments
        .iter()
        .rev()
        .find(|s| s.parse::<usize>().is_err())
        .copied()
        .unwrap_or("");
    match (table, last) {
        ("duration" | "step" | "control_period" | "output_period", _) => Some("s"),
        ("robot" | "controller", "shell_mass" | "pendulum_mass" | "yoke_mass") => Some("kg"),
        ("robot" | "controller", "shell_radius" | "pendulum_length") => Some("m"),
        ("robot" | "controller", "gravity") => Some("m/s²"),
        ("robot", "shell_inertia" | "yoke_inertia" | "pendulum_inertia") => Some("kg·m²"),
        ("robot", "shell_centre_of_mass" | "yoke_centre_of_mass" | "servo_pivot") => Some("m"),
        ("initial", "x1" | "x3" | "x5" | "x7") => Some("rad"),
        ("initial", "x2" | "x4" | "x6" | "x8") => Some("rad/s"),
        ("reference", "velocity") => schedule("rad/s"),
        ("reference", "lean") => schedule("rad"),
        ("disturbance", "eccentric_torque" | "rolling_friction") => schedule("N·m"),
        ("disturbance", "start" | "duration") => Some("s"),
        ("disturbance", "torque") => Some("N·m"),
        ("sensor", "angle_noise" | "angle_bias" | "angle_resolution") => Some("rad"),
        ("sensor", "rate_noise" | "rate_bias" | "rate_resolution") => Some("rad/s"),
        ("actuator", "torque_limit") => Some("N·m"),
        ("actuator", "rate_limit") => Some("N·m/s"),
        ("controller", "computation_delay") => Some("s"),
        ("controller", "torque_x" | "torque_y") => schedule("N·m"),
        ("plant", "motor_friction" | "servo_friction") => Some("N·m·s/rad"),
        ("plant", "rolling_resistance_rate") => Some("rad/s"),
        ("hardware", "battery_voltage" | "rated_voltage") => Some("V"),
        ("hardware", "stall_current" | "no_load_current") => Some("A"),
        ("hardware", "no_load_speed") => Some("rad/s"),
        ("hardware", "stall_torque") => Some("N·m"),
        ("hardware", "proportional_band" | "deadband" | "range") => Some("rad"),
        ("hardware", "frame_period") => Some("s"),
        ("estimation", "attitude_time_constant" | "rate_time_constant" | "servo_time_constant") => {
            Some("s")
        }
        ("estimation", "gyro_noise" | "gyro_bias") => Some("rad/s"),
        ("estimation", "accel_noise" | "accel_bias") => Some("m/s²"),
        _ => None,
    }
}

/// Whether `value` is a whole multiple (≥ 1) of `step`, to a relative 1e-9.
fn whole_multiple(value: f64, step: f64) -> bool {
    let ratio = value / step;
    let n = ratio.round();
    n >= 1.0 && (ratio - n).abs() <= 1e-9 * ratio
}

impl Scenario {
    /// The scenario as TOML with every key written out (the defaults filled
    /// in): [`Scenario::from_toml_str`] of it gives this scenario back. A
    /// table that only repeats the absence of a limit (`[actuator]` with no
    /// limits) is left out.
    pub fn to_toml(&self) -> String {
        toml::to_string(&write::document(self)).unwrap_or_default()
    }
}
