//! Scenario files (TOML): what to simulate, with which robot and controller.

use crate::disturbance::Schedule;
use spherebot_core::{Preset, RobotParams};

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
}

impl ControllerKind {
    /// All kinds.
    pub const ALL: [ControllerKind; 4] = [Self::None, Self::Uesmc, Self::Nnsmc, Self::Pid];

    /// The name used in scenario files and on the command line.
    pub fn name(self) -> &'static str {
        match self {
            Self::None => "none",
            Self::Uesmc => "uesmc",
            Self::Nnsmc => "nnsmc",
            Self::Pid => "pid",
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
    /// `[reference] velocity`: θ̇d of (16), rad/s.
    pub reference_velocity: f64,
    /// `[disturbance] eccentric_torque`: Ξx(t), N·m.
    pub eccentric_torque: Schedule,
    /// `[disturbance] rolling_friction`: Ξy(t), N·m.
    pub rolling_friction: Schedule,
    /// `[controller]`.
    pub controller: ControllerSpec,
}
