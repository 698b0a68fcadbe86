//! The discrete-time controller interface shared by UESMC, NNSMC and PID.
//!
//! A controller is called once per sample period T with a [`Measurement`] and
//! returns the torques (τx, τy) to hold until the next sample, plus
//! [`Diagnostics`] for logging. It never panics and never returns a
//! non-finite torque: on a non-finite measurement, or if its own arithmetic
//! overflows, it keeps its state, holds its last output and reports the fault.

use crate::gains::GainSet;
use crate::params::{require_positive, ParamError, Problem, RobotParams};
use crate::plant::State;
use crate::real::Real;

/// What the controller is given at one sample.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Measurement<F> {
    /// Sample time t, s (used by the ramp reference x5d = θ̇d·t of (16)).
    pub t: F,
    /// Measured x1..x8.
    pub x: State<F>,
    /// The true (Ξx, Ξy). Only PID reads it: the paper gives PID the true
    /// pendulum reference ("Reference 3" of Figs. 7–8). UESMC and NNSMC ignore it.
    pub true_disturbance: [F; 2],
}

/// Guards that fired during one update.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Faults {
    /// |Ξ̂/(mp g L)| ≥ 1 in (16) for (Σ_X, Σ_Y): the reference angle was clamped to ±π/2.
    pub asin_clamp: [bool; 2],
    /// A measurement field was NaN, infinite or outside [`LIMITS`] (no real
    /// robot measures it): the last output was held.
    pub non_finite_input: bool,
    /// The update produced a non-finite value, a torque beyond
    /// [`Limits::torque`], or a non-finite internal state: the state was
    /// rolled back and the last output held.
    pub non_finite_output: bool,
}

/// Magnitudes beyond which a measurement or a torque cannot be physical. A
/// measurement beyond them is treated like a NaN (a sensor or bus fault), so
/// that a single absurd sample cannot drive the estimators to overflow.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Limits {
    /// |t|, s (about 30 years).
    pub time: f64,
    /// |x1|, |x3|, |x5|, |x7|, rad (the shell angles grow with the distance
    /// rolled: 10⁶ rad is ~170 km for R = 0.175 m).
    pub angle: f64,
    /// |x2|, |x4|, |x6|, |x8|, rad/s.
    pub rate: f64,
    /// |Ξx|, |Ξy| given to PID, and |τx|, |τy| produced, N·m.
    pub torque: f64,
}

/// True when every value is finite (branch-free, so it vectorises).
#[inline]
pub(crate) fn all_finite<F: Real>(values: &[F]) -> bool {
    values.iter().fold(true, |ok, v| ok & v.finite())
}

/// The limits every controller applies.
pub const LIMITS: Limits = Limits {
    time: 1e9,
    angle: 1e6,
    rate: 1e4,
    torque: 1e6,
};

/// True when every field of `m` is finite and within [`LIMITS`].
fn plausible<F: Real>(m: &Measurement<F>) -> bool {
    // |v| ≤ limit is false for NaN and ±inf too; `&` rather than `&&` keeps
    // the comparisons branch-free.
    let (angle, rate) = (F::of(LIMITS.angle), F::of(LIMITS.rate));
    let x = &m.x;
    let mut ok = m.t.within(F::of(LIMITS.time));
    for i in 0..4 {
        ok &= x[2 * i].within(angle) & x[2 * i + 1].within(rate);
    }
    let torque = F::of(LIMITS.torque);
    ok & m.true_disturbance[0].within(torque) & m.true_disturbance[1].within(torque)
}

impl Faults {
    /// True when any guard fired.
    pub fn any(&self) -> bool {
        self.asin_clamp[0] || self.asin_clamp[1] || self.non_finite_input || self.non_finite_output
    }

    /// True when the output was held because of bad numbers.
    pub fn held(&self) -> bool {
        self.non_finite_input || self.non_finite_output
    }
}

/// Internal signals of one update, for logging and plots.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Diagnostics<F> {
    /// First-layer surfaces S1..S4 of (18).
    pub surfaces: [F; 4],
    /// Second-layer surfaces (Sx, Sy) of (21).
    pub sliding: [F; 2],
    /// (Ξ̂x, Ξ̂y) used in this update (the true values for PID).
    pub estimate: [F; 2],
    /// Pendulum references (x3d, x7d) of (16), rad.
    pub pendulum_reference: [F; 2],
    /// Guards that fired.
    pub faults: Faults,
}

/// One controller update's result.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Output<F> {
    /// (τx, τy) to hold over the next sample, N·m.
    pub torque: [F; 2],
    /// Internal signals.
    pub diagnostics: Diagnostics<F>,
}

/// A discrete-time controller sampled every `period()` seconds.
pub trait Controller<F: Real> {
    /// One update at sample time `m.t`. Never panics; the torque is always finite.
    fn update(&mut self, m: &Measurement<F>) -> Output<F>;
    /// Back to the initial state (estimates, filters, integrators, weights).
    fn reset(&mut self);
    /// The sample period T, s.
    fn period(&self) -> F;
}

/// Everything a controller is built from.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ControllerConfig<F> {
    /// The controller's model of the robot (may differ from the plant's).
    pub params: RobotParams<F>,
    /// Gains (see [`crate::gains::Preset`]).
    pub gains: GainSet<F>,
    /// Sample period T, s.
    pub period: F,
    /// θ̇d of (16): the desired shell rate of Σ_Y, rad/s. Σ_X regulates to x1d = 0.
    pub shell_velocity: F,
    /// (Ξ̂x, Ξ̂y) at t = 0, N·m (the paper starts from 0).
    pub initial_estimate: [F; 2],
}

impl<F: Real> ControllerConfig<F> {
    /// Section 4's robot and θ̇d = 0.5 rad/s with the given gains and period, Ξ̂(0) = 0.
    pub fn section4(gains: GainSet<F>, period: F) -> Self {
        Self {
            params: RobotParams::section4(),
            gains,
            period,
            shell_velocity: F::of(0.5),
            initial_estimate: [F::zero(); 2],
        }
    }

    /// Checks parameters, gains, period and setpoints, naming the bad field.
    pub fn validate(&self) -> Result<(), ParamError> {
        self.params.validate()?;
        self.gains.validate()?;
        require_positive("control_period", self.period)?;
        for (field, v) in [
            ("reference.velocity", self.shell_velocity),
            ("initial_estimate.x", self.initial_estimate[0]),
            ("initial_estimate.y", self.initial_estimate[1]),
        ] {
            if !v.is_finite() {
                return Err(ParamError {
                    field,
                    problem: Problem::NotFinite,
                });
            }
        }
        Ok(())
    }

    /// The shell reference of (16) at time `t`, (angle, rate): (x1d, x2d) =
    /// (0, 0) for Σ_X, (x5d, x6d) = (θ̇d·t, θ̇d) for Σ_Y. Σ_X's is the constant
    /// zero, so that its errors cost no arithmetic.
    #[inline]
    pub(crate) fn shell_reference(&self, channel: usize, t: F) -> [F; 2] {
        if channel == 0 {
            [F::zero(); 2]
        } else {
            [self.shell_velocity * t, self.shell_velocity]
        }
    }
}

/// The arithmetic of one update, on a copy of the controller's state.
pub(crate) trait Law<F: Real>: Copy {
    /// What the law reads but never changes (configuration, precomputed
    /// constants): kept out of `Self` so that the guard's backup is small.
    type Fixed;
    /// Computes the output and advances `self` by one sample.
    fn step(&mut self, fixed: &Self::Fixed, m: &Measurement<F>) -> Output<F>;
    /// Called instead of committing a step after a fault: forget whatever
    /// links this sample to the next (e.g. the estimator's last sample).
    fn interrupt(&mut self);
    /// True when every number of the state is finite.
    fn is_finite(&self) -> bool;
}

/// The no-panic, no-NaN guard around a [`Law`]: the state advances only
/// when the measurement is plausible ([`LIMITS`]) and the output, the
/// diagnostics and the new state are all finite (the torque within
/// [`LIMITS`]); otherwise the state is restored, the last output held and
/// the fault reported.
pub(crate) fn guarded_update<F: Real, L: Law<F>>(
    fixed: &L::Fixed,
    law: &mut L,
    held: &mut Output<F>,
    m: &Measurement<F>,
) -> Output<F> {
    if !plausible(m) {
        law.interrupt();
        let mut out = *held;
        out.diagnostics.faults = Faults {
            non_finite_input: true,
            ..Faults::default()
        };
        return out;
    }
    let backup = *law;
    let out = law.step(fixed, m);
    let d = &out.diagnostics;
    let limit = F::of(LIMITS.torque);
    let finite_output = out.torque[0].within(limit)
        & out.torque[1].within(limit)
        & all_finite(&d.estimate)
        & all_finite(&d.sliding)
        && law.is_finite();
    if !finite_output {
        *law = backup;
        law.interrupt();
        let mut out = *held;
        out.diagnostics.faults = Faults {
            non_finite_output: true,
            ..Faults::default()
        };
        return out;
    }
    *held = out;
    out
}

/// `impl Controller` for a controller struct with the fields `fixed` (whose
/// `config` is the [`ControllerConfig`]), `law` (a [`Law`]) and `held`, and a
/// `build(config)` constructor: the update goes through [`guarded_update`],
/// reset rebuilds from the configuration.
macro_rules! impl_controller {
    ($name:ident) => {
        impl<F: $crate::real::Real> $crate::controller::Controller<F> for $name<F> {
            fn update(
                &mut self,
                m: &$crate::controller::Measurement<F>,
            ) -> $crate::controller::Output<F> {
                $crate::controller::guarded_update(&self.fixed, &mut self.law, &mut self.held, m)
            }

            fn reset(&mut self) {
                *self = Self::build(self.fixed.config);
            }

            fn period(&self) -> F {
                self.fixed.config.period
            }
        }
    };
}
pub(crate) use impl_controller;

/// The fixed part of a controller without estimator state: its
/// configuration and the parameter products of its model.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct Fixed<F> {
    pub(crate) config: ControllerConfig<F>,
    pub(crate) mass: crate::model::MassProperties<F>,
}

impl<F: Real> Fixed<F> {
    pub(crate) fn new(config: ControllerConfig<F>) -> Self {
        Self {
            config,
            mass: crate::model::MassProperties::of(&config.params),
        }
    }
}

impl<F: Real> Output<F> {
    /// Records channel `ch`'s sliding-mode law: its torque and diagnostics,
    /// with the estimate Ξ̂ used and the reference (16) with its asin guard.
    #[inline]
    pub(crate) fn record_sliding(
        &mut self,
        ch: usize,
        law: &crate::surface::SlidingLaw<F>,
        estimate: F,
        (reference, clamped): (F, bool),
    ) {
        let d = &mut self.diagnostics;
        self.torque[ch] = law.torque;
        d.surfaces[2 * ch] = law.shell_surface;
        d.surfaces[2 * ch + 1] = law.pendulum_surface;
        d.sliding[ch] = law.surface;
        d.estimate[ch] = estimate;
        d.pendulum_reference[ch] = reference;
        d.faults.asin_clamp[ch] = clamped;
    }
}
