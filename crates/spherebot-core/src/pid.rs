//! PID: the classical baseline of section 4.
//!
//! Per subsystem, on the errors (15) with the pendulum reference of (16)
//! computed from the TRUE disturbance ("Reference 3" of Figs. 7–8: the paper
//! assumes it known because PID cannot estimate it):
//!
//! ```text
//! τ = −(Kp(e_shell + e_pend) + Ki ∫(e_shell + e_pend) dt + Kd(ė_shell + ė_pend))
//! ```
//!
//! i.e. K_p = diag(Kp, Kp) acting on (e_shell, e_pend) and summed into the one
//! torque (ERRATA: the opposite sign is unstable). Rates come from the
//! measurement, not from differencing. The integral is a forward sum over the
//! samples. An output limit and conditional-integration anti-windup are
//! available; the paper preset has neither.

use crate::controller::{ControllerConfig, Law, Measurement, Output};
use crate::model::MassProperties;
use crate::params::ParamError;
use crate::projection::projected_lengths;
use crate::real::Real;
use crate::surface::ChannelErrors;

/// The PID controller for both subsystems.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Pid<F> {
    config: ControllerConfig<F>,
    law: PidLaw<F>,
    held: Output<F>,
}

#[derive(Clone, Copy, Debug, PartialEq)]
struct PidLaw<F> {
    /// Parameter products of the controller's model, computed once.
    mass: MassProperties<F>,
    /// ∫(e_shell + e_pend) dt per channel.
    integral: [F; 2],
}

impl<F: Real> Pid<F> {
    /// A PID with validated configuration and zero integrators.
    pub fn new(config: ControllerConfig<F>) -> Result<Self, ParamError> {
        config.validate()?;
        Ok(Self::build(config))
    }

    fn build(config: ControllerConfig<F>) -> Self {
        Self {
            config,
            law: PidLaw {
                mass: MassProperties::of(&config.params),
                integral: [F::zero(); 2],
            },
            held: Output::default(),
        }
    }
}

impl<F: Real> Law<F> for PidLaw<F> {
    fn step(&mut self, c: &ControllerConfig<F>, m: &Measurement<F>) -> Output<F> {
        let g = c.gains.pid;
        // PID needs only d = mp g L of each subsystem, for its reference.
        let l = projected_lengths(self.mass.length, m.x[2], m.x[6]);
        let mut out = Output::default();
        for ch in 0..2 {
            let sub = self.mass.subsystem([l.balance, l.velocity][ch]);
            let xi = m.true_disturbance[ch];
            let (reference, clamped) = sub.equilibrium_angle(xi);
            let e = ChannelErrors::of(&m.x, 4 * ch, m.t, c.channel_velocity(ch), reference);
            let error = e.shell + e.pendulum;
            let rate = e.shell_rate + e.pendulum_rate;
            let candidate = self.integral[ch] + error * c.period;
            let unclamped = -(g.kp * error + g.ki * candidate + g.kd * rate);
            let limit = g.torque_limit;
            let torque = unclamped.max(-limit).min(limit);
            // Conditional integration: while saturated, integrate only when
            // that moves the output back inside the limit.
            let saturated = torque != unclamped;
            if !(g.anti_windup && saturated) {
                self.integral[ch] = candidate;
            }
            let d = &mut out.diagnostics;
            out.torque[ch] = torque;
            d.estimate[ch] = xi;
            d.pendulum_reference[ch] = reference;
            d.faults.asin_clamp[ch] = clamped;
        }
        out
    }

    fn interrupt(&mut self) {}
}

crate::controller::impl_controller!(Pid);
