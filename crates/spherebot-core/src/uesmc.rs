//! UESMC: the uncertainty-estimator-based sliding-mode controller of section 3
//! (Theorem 1): references (16), errors (15), surfaces (18), (21), the UE
//! (22)–(27) and the control (29), for Σ_X and Σ_Y.

use crate::controller::{ControllerConfig, Law, Measurement, Output};
use crate::estimator::{EstimatorCoefficients, EstimatorState};
use crate::model::MassProperties;
use crate::params::ParamError;
use crate::plant::CoupledTerms;
use crate::real::Real;
use crate::surface::{sliding_law, ChannelErrors};

/// The UESMC controller for both subsystems.
///
/// ```
/// use spherebot_core::controller::{Controller, ControllerConfig, Measurement};
/// use spherebot_core::{GainSet, Preset, Uesmc};
///
/// let config = ControllerConfig::section4(GainSet::<f32>::preset(Preset::Corrected), 1e-3);
/// let mut ctrl = Uesmc::new(config).unwrap();
/// let m = Measurement { t: 0.0, x: [0.1, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0], true_disturbance: [0.0; 2] };
/// let out = ctrl.update(&m);
/// assert!(out.torque.iter().all(|t| t.is_finite()));
/// ```
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Uesmc<F> {
    fixed: UesmcFixed<F>,
    law: UesmcLaw<F>,
    held: Output<F>,
}

#[derive(Clone, Copy, Debug, PartialEq)]
struct UesmcFixed<F> {
    config: ControllerConfig<F>,
    /// Parameter products of the controller's model, computed once.
    mass: MassProperties<F>,
    /// The discretisation constants of the UEs of Σ_X and Σ_Y.
    estimators: [EstimatorCoefficients<F>; 2],
}

#[derive(Clone, Copy, Debug, PartialEq)]
struct UesmcLaw<F> {
    /// UE states of Σ_X (Ξ̂x) and Σ_Y (Ξ̂y).
    estimators: [EstimatorState<F>; 2],
    /// The torque held since the last sample.
    torque: [F; 2],
}

impl<F: Real> Uesmc<F> {
    /// A UESMC with validated configuration.
    pub fn new(config: ControllerConfig<F>) -> Result<Self, ParamError> {
        config.validate()?;
        Ok(Self::build(config))
    }

    fn build(config: ControllerConfig<F>) -> Self {
        // Destructured rather than indexed: no bounds check, so no panic path.
        let [x0, y0] = config.initial_estimate;
        let g = &config.gains;
        Self {
            fixed: UesmcFixed {
                config,
                mass: MassProperties::of(&config.params),
                estimators: [
                    EstimatorCoefficients::new(g.balance_estimator, config.period),
                    EstimatorCoefficients::new(g.velocity_estimator, config.period),
                ],
            },
            law: UesmcLaw {
                estimators: [EstimatorState::new(x0), EstimatorState::new(y0)],
                torque: [F::zero(); 2],
            },
            held: Output::default(),
        }
    }

    /// The estimator state of channel 0 (Σ_X) or 1 (Σ_Y).
    pub fn estimator(&self, channel: usize) -> &EstimatorState<F> {
        &self.law.estimators[channel.min(1)]
    }
}

impl<F: Real> Law<F> for UesmcLaw<F> {
    type Fixed = UesmcFixed<F>;

    fn step(&mut self, fixed: &UesmcFixed<F>, m: &Measurement<F>) -> Output<F> {
        let c = &fixed.config;
        let terms = CoupledTerms::with(&fixed.mass, &m.x);
        let mut out = Output::default();
        for ch in 0..2 {
            let (sub, t) = terms.channel(ch);
            let gains = c.gains.channel(ch);
            let o = 4 * ch;
            let rates = [m.x[o + 1], m.x[o + 3]];
            let est = &mut self.estimators[ch];
            est.observe(&fixed.estimators[ch], rates, &t, self.torque[ch]);
            let xi_hat = est.estimate();
            let (reference, clamped) = sub.equilibrium_angle(xi_hat);
            let errors = ChannelErrors::of(&m.x, o, c.shell_reference(ch, m.t), reference);
            // λ1h1 + λ2h2: weighs Ξ̂ in (29) and S in (27).
            let coupling = gains.lambda_shell * t.h1 + gains.lambda_pendulum * t.h2;
            let law = sliding_law(&gains, &errors, &t, coupling * xi_hat);
            est.commit(
                &fixed.estimators[ch],
                rates,
                &t,
                law.torque,
                coupling,
                law.surface,
            );
            self.torque[ch] = law.torque;
            out.record_sliding(ch, &law, xi_hat, (reference, clamped));
        }
        out
    }

    fn interrupt(&mut self) {
        for e in &mut self.estimators {
            e.break_record();
        }
    }

    fn is_finite(&self) -> bool {
        self.estimators[0].is_finite()
            & self.estimators[1].is_finite()
            & crate::controller::all_finite(&self.torque)
    }
}

crate::controller::impl_controller!(Uesmc);
