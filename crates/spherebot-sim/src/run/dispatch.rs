//! The controller dispatch: the one controller a scenario asks for
//! (UESMC, NNSMC, PID, LQI, open loop or none), built from its preset and
//! overrides, and one sample of it.

use crate::disturbance::Schedule;
use crate::scenario::{ControllerKind, Scenario};
use spherebot_core::controller::{Controller, ControllerConfig, Measurement, Output, Setpoint};
use spherebot_core::{GainSet, Lqi, Nnsmc, ParamError, Pid, Real, Uesmc};

/// The controller of a run, in float type `F`.
#[derive(Clone, Debug)]
pub enum AnyController<F: Real> {
    /// τ = 0.
    None,
    /// UESMC, section 3.
    Uesmc(Uesmc<F>),
    /// NNSMC baseline, section 4.
    Nnsmc(Nnsmc<F>),
    /// PID baseline, section 4.
    Pid(Pid<F>),
    /// LQI baseline (designed on the host by [`crate::lqi_design`]).
    Lqi(Lqi<F>),
    /// τ from the schedules (τx(t), τy(t)).
    OpenLoop(Box<[Schedule; 2]>),
}

impl<F: Real> AnyController<F> {
    /// The controller a scenario asks for: its kind, its preset with the
    /// overrides applied and its sample period. Its position reference x5d
    /// starts at the TRUE x5(0) (with a perfect sensor, the first measured
    /// x5; with a noisy one, as if the robot were homed at the start), so
    /// that runs from x5(0) = 0 have x5d = θ̇d·t as before.
    pub fn from_scenario(s: &Scenario) -> Result<Self, ParamError> {
        Self::from_scenario_with(s, [F::zero(); 2])
    }

    /// [`AnyController::from_scenario`] with Ξ̂(0) = `initial_estimate`
    /// (the start-up sequence's holding estimate).
    pub fn from_scenario_with(s: &Scenario, initial_estimate: [F; 2]) -> Result<Self, ParamError> {
        let mut gains = GainSet::<f64>::preset(s.controller.gains);
        for &(name, value) in &s.controller.overrides {
            gains.set(name, value).map_err(|e| match e {
                spherebot_core::gains::GainError::BadValue(e) => e,
                spherebot_core::gains::GainError::UnknownName => ParamError {
                    field: name,
                    problem: spherebot_core::Problem::OutOfRange,
                },
            })?;
        }
        let config = ControllerConfig {
            params: s.controller.model.unwrap_or(s.robot).cast::<F>(),
            gains: gains.cast::<F>(),
            period: F::of(s.control_period),
            initial_estimate,
        };
        let config = config.validate()?;
        let x5 = F::of(s.initial[4]);
        Ok(match s.controller.kind {
            ControllerKind::None => AnyController::None,
            ControllerKind::OpenLoop => {
                AnyController::OpenLoop(Box::new(s.controller.open_loop.clone()))
            }
            ControllerKind::Uesmc => {
                let mut c = Uesmc::from_validated(config);
                c.set_position_reference(x5);
                AnyController::Uesmc(c)
            }
            ControllerKind::Nnsmc => {
                let mut c = Nnsmc::from_validated(config);
                c.set_position_reference(x5);
                AnyController::Nnsmc(c)
            }
            ControllerKind::Pid => {
                let mut c = Pid::from_validated(config);
                c.set_position_reference(x5);
                AnyController::Pid(c)
            }
            ControllerKind::Lqi => {
                let model = s.controller.model.unwrap_or(s.robot);
                let gains = crate::lqi_design::design(&model, s.control_period, &s.controller.lqi)
                    .map_err(|e| ParamError {
                        field: e.field(),
                        problem: spherebot_core::Problem::OutOfRange,
                    })?;
                let mut c = Lqi::designed(config, gains.cast())?;
                c.set_position_reference(x5);
                AnyController::Lqi(c)
            }
        })
    }

    /// One sample: the output, or `None` for the open loop. `disturbance`
    /// is the true (Ξx, Ξy), which only PID reads (its simulation-only
    /// pendulum reference, `Pid::set_reference_disturbance`).
    pub fn update(
        &mut self,
        m: &Measurement<F>,
        setpoint: &Setpoint<F>,
        disturbance: [F; 2],
    ) -> Option<Output<F>> {
        match self {
            AnyController::None | AnyController::OpenLoop(_) => None,
            AnyController::Uesmc(c) => Some(c.update(m, setpoint)),
            AnyController::Nnsmc(c) => Some(c.update(m, setpoint)),
            AnyController::Pid(c) => {
                c.set_reference_disturbance(disturbance);
                Some(c.update(m, setpoint))
            }
            AnyController::Lqi(c) => Some(c.update(m, setpoint)),
        }
    }

    /// The open-loop schedules' (τx, τy) at `t`; `None` for the other kinds.
    pub fn scheduled_torque(&self, t: f64) -> Option<[f64; 2]> {
        match self {
            AnyController::OpenLoop(s) => Some([s[0].at(t), s[1].at(t)]),
            _ => None,
        }
    }
}
