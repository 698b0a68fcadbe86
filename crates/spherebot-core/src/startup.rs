//! The start-up sequence a robot runs from switch-on: calibrate while
//! still, close the loop, then move the setpoints bumplessly from the pose
//! at switch-on to the commanded lean and speed.
//!
//! 1. **Calibrating** (outputs off: the servo at neutral, the motor off):
//!    until the state estimate is ready (the gyro bias measured over the
//!    still period, [`crate::attitude`]).
//! 2. **Ramping**: the loop is closed with the setpoint at the pose the
//!    robot is in (lean x̂1, speed x̂6), so the controller's first torques
//!    hold it; each period the lean moves toward the commanded one by at
//!    most `lean_rate`·T and the speed by at most `acceleration`·T.
//!    [`holding_estimate`] gives the controller a Ξ̂(0) with which its first
//!    output is the torque that holds the pose (τ = Ξ = d̂·sin ζ̂ at rest).
//! 3. **Running**: both reached; the commanded setpoint is passed through
//!    (a later change is the controller's own bumpless change).
//!
//! The defaults (0.182 rad/s, 0.25 rad/s²) bring section 4's robot from its
//! switch-on lean to x1d = 0 within 3 s and to θ̇d = 0.5 rad/s in 2 s: the
//! lean is 30° (0.5236 rad, 2.88 s) with an ideal servo and 0.5416 rad
//! (2.98 s) with the 35 kg·cm servo of docs/HARDWARE.md, whose loop needs a
//! deflection to hold Ξx. A faster lean ramp asks that servo for more than
//! it delivers: at 0.182 rad/s it delivers τx within 5 % of Ξx from
//! switch-on with the robust preset (docs/ROBUSTNESS.md).
//! Cost per period: two comparisons and two clamps.

use crate::controller::Setpoint;
use crate::params::{require_positive, ParamError, RobotParams};
use crate::plant::{CoupledTerms, State};
use crate::real::Real;

/// The ramp's rates.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StartupConfig<F> {
    /// Largest rate of change of the lean setpoint x1d, rad/s.
    pub lean_rate: F,
    /// Largest rate of change of the speed setpoint θ̇d, rad/s².
    pub acceleration: F,
}

impl<F: Real> Default for StartupConfig<F> {
    fn default() -> Self {
        Self {
            lean_rate: F::of(0.182),
            acceleration: F::of(0.25),
        }
    }
}

impl<F: Real> StartupConfig<F> {
    /// The rates in another float type.
    pub fn cast<G: Real>(&self) -> StartupConfig<G> {
        StartupConfig {
            lean_rate: G::of(self.lean_rate.to_f64_lossy()),
            acceleration: G::of(self.acceleration.to_f64_lossy()),
        }
    }

    /// Rejects non-finite or non-positive rates, naming the key.
    pub fn validate(&self) -> Result<(), ParamError> {
        require_positive("startup.lean_rate", self.lean_rate)?;
        require_positive("startup.acceleration", self.acceleration)
    }
}

/// Where the sequence is.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Phase {
    /// Waiting for the estimate: outputs off.
    #[default]
    Calibrating,
    /// The loop is closed; the setpoints move toward the commanded ones.
    Ramping,
    /// The commanded setpoints are reached and passed through.
    Running,
}

/// The sequence's state.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Startup<F> {
    config: StartupConfig<F>,
    period: F,
    phase: Phase,
    setpoint: Setpoint<F>,
}

/// Moves `from` toward `to` by at most `step`.
#[inline]
fn toward<F: Real>(from: F, to: F, step: F) -> F {
    from + (to - from).max(-step).min(step)
}

impl<F: Real> Startup<F> {
    /// A sequence with these rates, run every `period` seconds.
    pub fn new(config: StartupConfig<F>, period: F) -> Result<Self, ParamError> {
        config.validate()?;
        require_positive("control_period", period)?;
        Ok(Self::from_checked(config, period))
    }

    /// A sequence from rates checked elsewhere (a firmware's constants).
    pub fn from_checked(config: StartupConfig<F>, period: F) -> Self {
        Self {
            config,
            period,
            phase: Phase::Calibrating,
            setpoint: Setpoint::default(),
        }
    }

    /// The phase after the last update.
    pub fn phase(&self) -> Phase {
        self.phase
    }

    /// One period: `ready` is the estimate's readiness, `x` the estimate,
    /// `commanded` what the robot is asked to do. `None` while calibrating
    /// (keep the outputs off); else the setpoint to give the controller.
    /// A non-finite commanded value is passed through for the controller's
    /// guard to refuse; a non-finite estimate at the closing starts the
    /// ramp from the commanded setpoint.
    pub fn update(
        &mut self,
        ready: bool,
        x: &State<F>,
        commanded: &Setpoint<F>,
    ) -> Option<Setpoint<F>> {
        match self.phase {
            Phase::Calibrating if !ready => return None,
            Phase::Calibrating => {
                let pick = |v: F, c: F| if v.finite() { v } else { c };
                self.setpoint = Setpoint {
                    lean: pick(x[0], commanded.lean),
                    velocity: pick(x[5], commanded.velocity),
                };
                self.phase = Phase::Ramping;
                return Some(self.setpoint);
            }
            Phase::Running => return Some(*commanded),
            Phase::Ramping => {}
        }
        let t = self.period;
        self.setpoint = Setpoint {
            lean: toward(
                self.setpoint.lean,
                commanded.lean,
                self.config.lean_rate * t,
            ),
            velocity: toward(
                self.setpoint.velocity,
                commanded.velocity,
                self.config.acceleration * t,
            ),
        };
        if self.setpoint == *commanded {
            self.phase = Phase::Running;
        }
        Some(self.setpoint)
    }
}

/// The (Ξ̂x, Ξ̂y) with which a controller's first output holds a robot at
/// rest at the estimate `x`, by the controller's model `model`: at rest
/// the pendulum rows of (5)/(11) give τ = d̂·sin q, and the shell rows τ = Ξ
/// (d̂ = mp·g·L at the projected lengths (14)). Give it as the
/// configuration's `initial_estimate` when the loop closes.
pub fn holding_estimate<F: Real>(model: &RobotParams<F>, x: &State<F>) -> [F; 2] {
    let t = CoupledTerms::at(model, x);
    [
        t.balance.d * x[2].sincos().0,
        t.velocity.d * x[6].sincos().0,
    ]
}

#[cfg(test)]
mod tests {
    use super::*;

    const T: f64 = 0.01;

    /// Outputs off until ready; the ramp starts at the pose, moves at the
    /// configured rates exactly, reaches the commanded setpoint after
    /// ceil(distance/(rate·T)) periods and then passes it through.
    #[test]
    fn the_ramp_starts_at_the_pose_and_reaches_the_command_at_its_rates() {
        let mut s = Startup::new(StartupConfig::default(), T).unwrap();
        let x = [-0.54, 0.0, 0.54, 0.0, 0.0, 0.0, 0.0, 0.0];
        let commanded = Setpoint {
            lean: 0.0,
            velocity: 0.5,
        };
        for _ in 0..100 {
            assert_eq!(s.update(false, &x, &commanded), None);
        }
        let first = s.update(true, &x, &commanded).unwrap();
        assert_eq!(
            first,
            Setpoint {
                lean: x[0],
                velocity: 0.0
            }
        );
        let mut k = 0;
        let mut last = first;
        while s.phase() == Phase::Ramping {
            let sp = s.update(true, &x, &commanded).unwrap();
            assert!((sp.lean - last.lean).abs() <= 0.182 * T + 1e-15);
            assert!((sp.velocity - last.velocity).abs() <= 0.25 * T + 1e-15);
            last = sp;
            k += 1;
            assert!(k < 1000);
        }
        // The lean's 0.54 rad at 1.82 mrad per period is the longer:
        // ceil(0.54/0.00182) = 297 periods (one more when the sums' rounding
        // leaves a last ulp-sized step).
        assert!((297..=298).contains(&k), "{k}");
        assert!(k as f64 * T <= 3.0);
        assert_eq!(last, commanded);
        let later = Setpoint {
            lean: 0.1,
            velocity: 1.0,
        };
        assert_eq!(s.update(true, &x, &later), Some(later));
    }

    /// At the rest pose of the section-4 robot the holding estimate is
    /// Ξx itself (sin ζ = Ξx/(mp g l)), and Σ_Y's hanging pendulum needs none.
    #[test]
    fn the_holding_estimate_is_the_disturbance_at_rest() {
        let p = RobotParams::<f64>::section4();
        let xi = 3.0f64 * 9.81 * 47.0 / 375.0;
        let zeta = (xi / (8.0 * 9.81 * 0.094)).asin();
        let e = holding_estimate(&p, &[-zeta, 0.0, zeta, 0.0, 0.0, 0.0, 0.0, 0.0]);
        assert!((e[0] - xi).abs() < 1e-12 && e[1] == 0.0, "{e:?}");
        assert!(Startup::new(
            StartupConfig {
                lean_rate: 0.0,
                acceleration: 1.0
            },
            T
        )
        .is_err());
        assert!(Startup::new(StartupConfig::<f64>::default(), f64::NAN).is_err());
    }
}
