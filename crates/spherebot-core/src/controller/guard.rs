//! The guard every controller shares: [`Law`], the arithmetic of one
//! update, and [`Guarded`], which checks the measurement and setpoint,
//! rolls back and holds the output on a fault, and forms the shell
//! references (15)–(16) with x5d integrated from θ̇d.

use super::interface::{
    all_finite, Controller, ControllerConfig, Faults, Measurement, Output, Setpoint, ShellErrors,
    ValidatedConfig, LIMITS,
};
use crate::channel::Channel;
use crate::gains::{Gain, GainRejected};
use crate::params::ParamError;
use crate::plant::State;
use crate::real::Real;

/// The arithmetic of one controller update, on a copy of its state: what
/// a controller implements, and [`Guarded`] makes safe. `Self` is the state
/// that changes from sample to sample (it is copied as the guard's backup,
/// so keep it small).
pub trait Law: Copy + core::fmt::Debug + PartialEq {
    /// The float type.
    type Real: Real;
    /// What the law reads but never changes (precomputed constants): kept
    /// out of `Self` so that the guard's backup is small.
    type Fixed: Copy + core::fmt::Debug + PartialEq;
    /// The constants and the initial state for a validated configuration
    /// (infallible: everything was checked).
    fn build(config: &ControllerConfig<Self::Real>) -> (Self::Fixed, Self);
    /// The constants for `config` after a gain changed, the state kept:
    /// by default `build`'s (LQI keeps its host-designed ones).
    fn retune(config: &ControllerConfig<Self::Real>, fixed: &mut Self::Fixed) {
        *fixed = Self::build(config).0;
    }
    /// Computes the output for the measured state `x` and the shell errors
    /// `shell`, and advances `self` by one sample.
    fn step(
        &mut self,
        config: &ControllerConfig<Self::Real>,
        fixed: &Self::Fixed,
        x: &State<Self::Real>,
        shell: &ShellErrors<Self::Real>,
    ) -> Output<Self::Real>;
    /// Called instead of committing a step after a fault: forget whatever
    /// links this sample to the next (e.g. the estimator's last sample).
    fn interrupt(&mut self) {}
    /// True when every number of the state is finite.
    fn is_finite(&self) -> bool;
    /// True when the law's own inputs (beyond the measurement and the
    /// setpoint, e.g. PID's reference disturbance) are within [`LIMITS`].
    fn inputs_plausible(&self) -> bool {
        true
    }
}

/// Where the position reference x5d was last anchored:
/// x5d(t) = origin + velocity·(t − since).
#[derive(Clone, Copy, Debug, PartialEq)]
struct Anchor<F> {
    /// x5d at `since`, rad.
    origin: F,
    /// The time stamp of the anchor, s.
    since: F,
    /// θ̇d since then, rad/s.
    velocity: F,
}

/// The integrated position reference x5d of Σ_Y.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
struct PositionReference<F> {
    /// `None` until the first accepted sample.
    anchor: Option<Anchor<F>>,
    /// x5d to start from at the next sample instead of the measured x5.
    start: Option<F>,
}

impl<F: Real> PositionReference<F> {
    /// The reference state after the sample `m` with θ̇d = `velocity`, and
    /// (e5, time since the anchor). A change of θ̇d re-anchors at the
    /// current x5d, so x5d, hence e5, is continuous. The error is formed as
    /// (x5 − origin) − θ̇d·(t − since): the two differences are small, so
    /// e5 keeps the precision of x5 itself, however large x5 is.
    #[inline]
    fn advance(&self, m: &Measurement<F>, velocity: F) -> (Self, F, F) {
        let x5 = m.x[4];
        let anchor = match self.anchor {
            Some(a) if a.velocity == velocity => a,
            Some(a) => Anchor {
                origin: a.origin + a.velocity * (m.t - a.since),
                since: m.t,
                velocity,
            },
            None => Anchor {
                origin: self.start.unwrap_or(x5),
                since: m.t,
                velocity,
            },
        };
        let elapsed = m.t - anchor.since;
        let error = (x5 - anchor.origin) - anchor.velocity * elapsed;
        let next = Self {
            anchor: Some(anchor),
            start: None,
        };
        (next, error, elapsed)
    }
}

/// A [`Law`] made into a [`Controller`]: the no-panic, no-NaN guard, the
/// held output and the shell references.
///
/// The state advances only when the measurement and setpoint are
/// plausible ([`LIMITS`]: rates, pendulum angles, shell errors, θ̇d, time
/// since the last θ̇d change; and the law's own inputs) and the output, the
/// diagnostics and the new state are all finite (the torque within
/// [`LIMITS`]); otherwise the state is restored, the last output held and
/// the fault reported.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Guarded<L: Law> {
    config: ControllerConfig<L::Real>,
    fixed: L::Fixed,
    law: L,
    held: Output<L::Real>,
    reference: PositionReference<L::Real>,
}

impl<L: Law> Guarded<L> {
    /// A controller from a configuration checked on the spot.
    pub fn new(config: ControllerConfig<L::Real>) -> Result<Self, ParamError> {
        Ok(Self::from_validated(config.validate()?))
    }

    /// A controller from a configuration checked before (no run-time
    /// validation: the firmware path).
    pub fn from_validated(config: ValidatedConfig<L::Real>) -> Self {
        let config = config.0;
        let (fixed, law) = L::build(&config);
        Self {
            config,
            fixed,
            law,
            held: Output::default(),
            reference: PositionReference::default(),
        }
    }

    /// A controller whose constants come from elsewhere than the
    /// configuration (LQI's gain matrix, designed on the host): `fixed`
    /// replaces the law's own, and [`Controller::reset`] keeps it.
    pub fn with_fixed(config: ValidatedConfig<L::Real>, fixed: L::Fixed) -> Self {
        let mut c = Self::from_validated(config);
        c.fixed = fixed;
        c
    }

    /// The law's constants.
    pub fn fixed(&self) -> &L::Fixed {
        &self.fixed
    }

    /// The configuration it was built from.
    pub fn config(&self) -> &ControllerConfig<L::Real> {
        &self.config
    }

    /// The law's state (estimators, integrators, weights).
    pub fn law(&self) -> &L {
        &self.law
    }

    /// The law's state, for a law's own inputs (PID's reference disturbance).
    pub(crate) fn law_mut(&mut self) -> &mut L {
        &mut self.law
    }

    /// Makes the position reference x5d equal to `x5d` at the next accepted
    /// sample, from where it integrates θ̇d again. Before the first update it
    /// replaces the first measured x5 as the start: the simulator gives the
    /// true x5(0), so that sensor noise on the first sample does not offset
    /// the reference. Later it re-homes the reference (e5 jumps to x5 − `x5d`).
    pub fn set_position_reference(&mut self, x5d: L::Real) {
        self.reference = PositionReference {
            anchor: None,
            start: Some(x5d),
        };
    }

    /// Tells the controller that the origin of the x5 measurement moved by
    /// `delta` rad (the sensor now reports x5 − `delta`): x5d moves with it,
    /// so e5 does not change. A firmware in f32 uses it to keep x5 small (e.g.
    /// subtracting whole turns from its encoder count), since f32 resolves a
    /// large x5 coarsely (see [`Limits`](super::Limits)).
    pub fn shift_position_origin(&mut self, delta: L::Real) {
        let r = &mut self.reference;
        if let Some(a) = &mut r.anchor {
            a.origin = a.origin - delta;
        }
        if let Some(s) = &mut r.start {
            *s = *s - delta;
        }
    }

    /// Sets one gain of the running controller, between two updates: the
    /// value checked by [`Gain::check`] (the rules of the configuration's
    /// validation), the law's constants recomputed from the new
    /// configuration, its state (estimates, filters, integrators, weights,
    /// the position reference, the held output) kept. [`Controller::reset`]
    /// keeps the new gain. Refused, and nothing changed: what
    /// [`Gain::check_running`] refuses (a bad value, and `two_component_ue`,
    /// which picks the estimator's state). A gain the law does not read
    /// changes only the configuration.
    pub fn set_gain(&mut self, gain: Gain, value: L::Real) -> Result<(), GainRejected> {
        gain.check_running(value)?;
        self.config.gains.set_gain(gain, value)?;
        L::retune(&self.config, &mut self.fixed);
        Ok(())
    }

    /// Holds the last output and reports `faults`, forgetting the sample.
    fn hold(&mut self, faults: Faults) -> Output<L::Real> {
        self.law.interrupt();
        let mut out = self.held;
        out.diagnostics.faults = faults;
        out
    }
}

impl<L: Law> Controller<L::Real> for Guarded<L> {
    fn update(
        &mut self,
        m: &Measurement<L::Real>,
        setpoint: &Setpoint<L::Real>,
    ) -> Output<L::Real> {
        type F<L> = <L as Law>::Real;
        let x = &m.x;
        let (reference, e5, elapsed) = self.reference.advance(m, setpoint.velocity);
        let shell = ShellErrors {
            balance: [x[0] - setpoint.lean, x[1]],
            velocity: [e5, x[5] - setpoint.velocity],
        };
        // |v| ≤ limit is false for NaN and ±inf too; `&` rather than `&&`
        // keeps the comparisons branch-free.
        let rate = F::<L>::of(LIMITS.rate);
        let angle = F::<L>::of(LIMITS.pendulum_angle);
        let error = F::<L>::of(LIMITS.shell_error);
        let plausible = x[1].within(rate)
            & x[3].within(rate)
            & x[5].within(rate)
            & x[7].within(rate)
            & x[2].within(angle)
            & x[6].within(angle)
            & shell.balance[0].within(error)
            & shell.velocity[0].within(error)
            & setpoint.velocity.within(rate)
            & elapsed.within(F::<L>::of(LIMITS.time))
            & self.law.inputs_plausible();
        if !plausible {
            return self.hold(Faults {
                non_finite_input: true,
                ..Faults::default()
            });
        }
        let backup = self.law;
        let mut out = self.law.step(&self.config, &self.fixed, x, &shell);
        out.diagnostics.shell_errors = shell;
        let d = &out.diagnostics;
        let limit = F::<L>::of(LIMITS.torque);
        let finite_output = out.torque[0].within(limit)
            & out.torque[1].within(limit)
            & d.estimate.is_none_or(|e| all_finite(&e))
            & all_finite(&d.sliding)
            && self.law.is_finite();
        if !finite_output {
            self.law = backup;
            return self.hold(Faults {
                non_finite_output: true,
                ..Faults::default()
            });
        }
        self.reference = reference;
        self.held = out;
        out
    }

    fn reset(&mut self) {
        // The constants are kept: for every law but LQI they are what
        // `build` gives again; LQI's come from its host-side design. In
        // place, field by field: a whole new `Self` would be a temporary of
        // its size (432 B on the AVR firmware's stack).
        self.law = L::build(&self.config).1;
        self.held = Output::default();
        self.reference = PositionReference::default();
    }

    fn period(&self) -> L::Real {
        self.config.period
    }
}

impl<F: Real> Output<F> {
    /// Records channel `ch`'s sliding-mode law: its torque and diagnostics,
    /// with the estimate Ξ̂ used and the reference (16) with its asin guard.
    #[inline]
    pub(crate) fn record_sliding(
        &mut self,
        ch: Channel,
        law: &crate::surface::SlidingLaw<F>,
        estimate: F,
        (reference, clamped): (F, bool),
    ) {
        let i = ch.index();
        let d = &mut self.diagnostics;
        self.torque[i] = law.torque;
        d.surfaces[2 * i] = law.shell_surface;
        d.surfaces[2 * i + 1] = law.pendulum_surface;
        d.sliding[i] = law.surface;
        d.estimate.get_or_insert([F::zero(); 2])[i] = estimate;
        d.pendulum_reference[i] = reference;
        d.faults.asin_clamp[i] = clamped;
    }
}
