//! What a run produces in time: the [`Row`] observed at every step, why a run
//! stopped early ([`Divergence`]), and the [`RunLog`] of counters. A leaf
//! module: it depends only on the core.

use spherebot_core::controller::Faults;
use spherebot_core::State;

/// One instant of a run: logged every `output_period`, observed every step.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Row {
    /// t, s.
    pub t: f64,
    /// x1..x8.
    pub x: State<f64>,
    /// (τx, τy) applied at t and held over the next step (after the
    /// actuator's limits), N·m.
    pub torque: [f64; 2],
    /// True (Ξx, Ξy) at t, N·m.
    pub disturbance: [f64; 2],
    /// The setpoint at t: (x1d rad, θ̇d rad/s) of `[reference]`.
    pub setpoint: [f64; 2],
    /// The controller's (Ξ̂x, Ξ̂y); the true values for controllers without estimate.
    pub estimate: [f64; 2],
    /// The controller's pendulum references (x3d, x7d) of (16), rad; the
    /// true-Ξ references for the open loop.
    pub pendulum_reference: [f64; 2],
    /// The pendulum angles of (16) with the TRUE Ξ at the current l1, l2, rad.
    pub true_reference: [f64; 2],
    /// Guards the controller reported at its last sample.
    pub faults: Faults,
    /// The 3D plant's pose; `None` on the decoupled plant.
    pub pose: Option<Pose>,
    /// Path following (`[guidance]`): the pose the law was given and the
    /// true pose against the path; `None` without guidance.
    pub guidance: Option<GuidanceRow>,
}

/// What a guided run logs beside the setpoints (`Row::setpoint` holds the
/// law's lean and shell rate).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct GuidanceRow {
    /// The pose the guidance law was given at its last update: (x, y) m
    /// and the heading (unwrapped) rad (CSV `px_est`, `py_est`, `heading_est`).
    pub estimated: [f64; 3],
    /// The true pose's signed cross-track error from the path, left
    /// positive, m (CSV `cross_track`).
    pub cross_track: f64,
    /// The true pose's arc length along the path, m (CSV `progress`).
    pub progress: f64,
    /// The true heading minus the path's tangent at the projection, in
    /// (−π, π], rad (CSV `heading_error`).
    pub heading_error: f64,
}

/// Where the 3D robot is: logged with every row of a 3D run.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Pose {
    /// The shell centre's (x, y) on the floor, m (CSV `px`, `py`).
    pub position: [f64; 2],
    /// ψ, the heading, rad, unwrapped: continuous from 0 at the start,
    /// counting whole turns (CSV `heading`).
    pub heading: f64,
    /// λ, the shaft's tilt, rad (CSV `tilt`).
    pub tilt: f64,
}

impl Row {
    /// A row of zeros at t (tests and placeholders).
    pub fn zero(t: f64) -> Row {
        Row {
            t,
            x: [0.0; 8],
            torque: [0.0; 2],
            disturbance: [0.0; 2],
            setpoint: [0.0; 2],
            estimate: [0.0; 2],
            pendulum_reference: [0.0; 2],
            true_reference: [0.0; 2],
            faults: Faults::default(),
            pose: None,
            guidance: None,
        }
    }
}

/// What made the state unusable.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Cause {
    /// x_{index+1} is NaN or infinite.
    NotFinite {
        /// 0-based state index.
        index: usize,
    },
    /// A pendulum angle (x3 = ζ or x7 = γ) left (−π/2, π/2), where the
    /// projection (14) holds.
    PendulumAngle {
        /// 0-based state index (2 or 6).
        index: usize,
        /// The angle, rad.
        value: f64,
    },
}

impl Cause {
    /// The state variable at fault, e.g. `x3 (balance pendulum angle ζ)`.
    pub fn variable(&self) -> String {
        match *self {
            Cause::NotFinite { index } => format!("x{}", index + 1),
            Cause::PendulumAngle { index: 2, .. } => "x3 (balance pendulum angle ζ)".into(),
            Cause::PendulumAngle { index: 6, .. } => "x7 (velocity pendulum angle γ)".into(),
            Cause::PendulumAngle { index, .. } => format!("x{}", index + 1),
        }
    }
}

impl std::fmt::Display for Cause {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Cause::NotFinite { .. } => write!(f, "state {} is not finite", self.variable()),
            Cause::PendulumAngle { value, .. } => {
                // A step can throw the angle far out: 1.9620e16, not 17 digits (or 300).
                let value = if value.abs() < 1e4 {
                    format!("{value:.4}")
                } else {
                    format!("{value:.4e}")
                };
                write!(
                    f,
                    "{} = {value} rad left (-pi/2, pi/2), where the projection (14) holds",
                    self.variable()
                )
            }
        }
    }
}

/// Why a run stopped early.
#[derive(Clone, Debug, PartialEq)]
pub struct Divergence {
    /// Time of the first bad state, s.
    pub t: f64,
    /// What went wrong.
    pub cause: Cause,
}

impl Divergence {
    /// What went wrong, in words.
    pub fn reason(&self) -> String {
        self.cause.to_string()
    }
}

impl std::fmt::Display for Divergence {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "simulation stopped at t = {:.4} s: {}",
            self.t, self.cause
        )
    }
}

/// The result of one run.
#[derive(Clone, Debug, PartialEq)]
pub struct RunLog {
    /// Rows every `output_period` from t = 0 (through `duration` unless
    /// diverged), when the caller kept them.
    pub rows: Vec<Row>,
    /// `Some` when the run stopped early.
    pub diverged: Option<Divergence>,
    /// Controller samples at which the asin guard of (16) fired.
    pub asin_clamps: u64,
    /// Controller samples at which the output was held (non-finite numbers).
    pub faults: u64,
    /// The on-board chain's statistics (`[hardware]`, `[estimation]`), when on.
    pub onboard: Option<crate::onboard::OnboardReport>,
}

/// `Some(cause)` when the state is non-finite or a pendulum angle has left
/// (−π/2, π/2), where the projection (14) no longer holds.
pub fn bad_state(x: &State<f64>) -> Option<Cause> {
    if let Some(index) = x.iter().position(|v| !v.is_finite()) {
        return Some(Cause::NotFinite { index });
    }
    for index in [2, 6] {
        if x[index].abs() >= std::f64::consts::FRAC_PI_2 {
            return Some(Cause::PendulumAngle {
                index,
                value: x[index],
            });
        }
    }
    None
}

#[cfg(test)]
mod tests {
    use super::*;

    /// One step of a nonsense robot (`shell_mass = 1e-300`) throws ζ to
    /// -1.96e16 rad: the message gave it in 17 digits, and would give an
    /// angle of 1e300 in 301.
    #[test]
    fn a_far_thrown_pendulum_angle_is_not_printed_in_300_digits() {
        let at = |value: f64| {
            Divergence {
                t: 1e-4,
                cause: Cause::PendulumAngle { index: 2, value },
            }
            .to_string()
        };
        let far = at(-1e300);
        assert!(far.contains("= -1.0000e300 rad left"), "{far}");
        assert!(far.len() < 200, "{far}");
        assert!(at(-19620088465067148.0).contains("= -1.9620e16 rad"));
        // Near the limit, four decimals as before.
        assert!(at(1.6).contains("x3 (balance pendulum angle ζ) = 1.6000 rad left"));
    }
}
