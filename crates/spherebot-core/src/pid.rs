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

use crate::controller::{ControllerConfig, Fixed, Law, Measurement, Output};
use crate::params::ParamError;
use crate::projection::projected_lengths;
use crate::real::Real;
use crate::surface::ChannelErrors;

/// The PID controller for both subsystems.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Pid<F> {
    fixed: Fixed<F>,
    law: PidLaw<F>,
    held: Output<F>,
}

#[derive(Clone, Copy, Debug, PartialEq)]
struct PidLaw<F> {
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
            fixed: Fixed::new(config),
            law: PidLaw {
                integral: [F::zero(); 2],
            },
            held: Output::default(),
        }
    }
}

impl<F: Real> Law<F> for PidLaw<F> {
    type Fixed = Fixed<F>;

    fn step(&mut self, fixed: &Fixed<F>, m: &Measurement<F>) -> Output<F> {
        let c = &fixed.config;
        let g = c.gains.pid;
        // PID needs only d = mp g L of each subsystem, for its reference.
        let l = projected_lengths(fixed.mass.length, m.x[2], m.x[6]);
        let mut out = Output::default();
        for ch in 0..2 {
            let sub = fixed.mass.subsystem([l.balance, l.velocity][ch]);
            let xi = m.true_disturbance[ch];
            let (reference, clamped) = sub.equilibrium_angle(xi);
            let e = ChannelErrors::of(&m.x, 4 * ch, c.shell_reference(ch, m.t), reference);
            let error = e.shell + e.pendulum;
            let rate = e.shell_rate + e.pendulum_rate;
            let candidate = self.integral[ch] + error * c.period;
            let unclamped = -(g.kp * error + g.ki * candidate + g.kd * rate);
            let limit = g.torque_limit;
            let torque = unclamped.max(-limit).min(limit);
            // Conditional integration: no integration while the output saturates.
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

    fn is_finite(&self) -> bool {
        self.integral.iter().all(|i| i.finite())
    }
}

crate::controller::impl_controller!(Pid);

#[cfg(test)]
mod tests {
    use super::*;
    use crate::controller::Controller;
    use crate::gains::{GainSet, Preset};

    fn pid(limit: f64, anti_windup: bool) -> Pid<f64> {
        let mut g = GainSet::preset(Preset::Paper);
        g.pid.torque_limit = limit;
        g.pid.anti_windup = anti_windup;
        Pid::new(ControllerConfig::section4(g, 0.01)).unwrap()
    }

    /// A constant shell error e = 1 rad (pendulum at its reference, Ξ = 0):
    /// the unlimited output is −(Kp + Ki·t)·e, exactly.
    fn run(c: &mut Pid<f64>, samples: usize) -> f64 {
        let m = Measurement {
            t: 0.0,
            x: [1.0, 0.0, 0.0, 0.0, 0.0, 0.5, 0.0, 0.0],
            true_disturbance: [0.0; 2],
        };
        let mut tau = 0.0;
        for _ in 0..samples {
            tau = c.update(&m).torque[0];
        }
        tau
    }

    #[test]
    fn paper_pid_is_unlimited_and_integrates() {
        let mut c = pid(f64::INFINITY, false);
        // After 100 samples of 0.01 s: −(3.4 + 0.02·1.0) = −3.42.
        assert!((run(&mut c, 100) + 3.42).abs() < 1e-12);
    }

    #[test]
    fn the_limit_clamps_and_anti_windup_stops_the_integral() {
        let mut wound = pid(2.0, false);
        let mut guarded = pid(2.0, true);
        assert_eq!(run(&mut wound, 100), -2.0);
        assert_eq!(run(&mut guarded, 100), -2.0);
        // 100 sums of 0.01: 1 up to rounding.
        assert!((wound.law.integral[0] - 1.0).abs() < 1e-12);
        // Saturated from the first sample: conditional integration never integrates.
        assert_eq!(guarded.law.integral[0], 0.0);
    }
}
