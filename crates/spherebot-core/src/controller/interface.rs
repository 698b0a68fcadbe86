//! The discrete-time controller interface shared by UESMC, NNSMC and PID.
//!
//! A controller is built once from a [`ValidatedConfig`] and then called
//! once per sample period T with a [`Measurement`] (what the sensors give)
//! and a [`Setpoint`] (what the robot is asked to do). It returns the
//! torques (τx, τy) to hold until the next sample, plus [`Diagnostics`] for
//! logging. It never panics and never returns a non-finite torque: on an
//! implausible measurement or setpoint, or if its own arithmetic overflows,
//! it keeps its state, holds its last output and reports the fault.
//!
//! Every controller is a [`Guarded`] [`Law`]: the law is the arithmetic of
//! one update; the guard owns what all laws share — the plausibility checks,
//! the rollback, the held output and the shell references (15)–(16) formed
//! from the setpoint, with the position reference x5d integrated from θ̇d.
//!
//! ```
//! use spherebot_core::controller::{Controller, ControllerConfig, Measurement, Setpoint, ValidatedConfig};
//! use spherebot_core::{GainSet, RobotParams, Uesmc};
//!
//! // Checked when the firmware is compiled: no validation code or message
//! // strings end up in the image.
//! const CONFIG: ValidatedConfig<f32> = match ValidatedConfig::<f32>::checked(ControllerConfig {
//!     params: RobotParams::<f32>::SECTION4,
//!     gains: GainSet::<f32>::CORRECTED,
//!     period: 0.005,
//!     initial_estimate: [0.0; 2],
//! }) {
//!     Ok(c) => c,
//!     Err(_) => panic!("invalid controller configuration"),
//! };
//!
//! let mut ctrl = Uesmc::from_validated(CONFIG);
//! // Every period: read the sensors and the command link, update, drive the motors.
//! for k in 0..200 {
//!     let m = Measurement { t: k as f32 * 0.005, x: [0.1, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0] };
//!     let setpoint = Setpoint { lean: 0.0, velocity: if k < 100 { 0.5 } else { 1.0 } };
//!     let out = ctrl.update(&m, &setpoint);
//!     assert!(out.torque.iter().all(|t| t.is_finite()));
//! }
//! ```

use crate::gains::{Gain, GainRejected, GainSet};
use crate::params::{require_positive, ParamError, Problem, RobotParams};
use crate::plant::State;
use crate::real::Real;

pub use crate::channel::Channel;

/// What the controller is given at one sample: what the sensors give.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Measurement<F> {
    /// Time stamp of the sample, s, on any clock (time since switch-on, a
    /// timer's count times its tick). Only differences are used: the
    /// position reference x5d advances by θ̇d times the time elapsed since
    /// the last change of θ̇d, so the controller never needs absolute time,
    /// and a late or missed sample does not make x5d lag (everything else,
    /// the estimator and the PID integral, assumes the nominal period T).
    ///
    /// In f32 the stamp resolves 2⁻²⁴·t: 0.5 ms after 2.3 h. x5d then
    /// errs by up to θ̇d times that (2.5·10⁻⁴ rad at 0.5 rad/s), without
    /// accumulating.
    pub t: F,
    /// Measured x1..x8 (rad, rad/s). The shell angles x1, x5 may have any
    /// size (only their errors are used; see [`Limits`]).
    pub x: State<F>,
}

/// The shell references the robot is asked to follow, given at every
/// update: what a firmware's command link (a radio or serial packet)
/// fills in. Changing either at any sample is bumpless: the controller
/// keeps its estimator state, and x5d continues from where it was.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Setpoint<F> {
    /// x1d of (15): the lean (balance shell angle) to hold, rad (0 = upright).
    pub lean: F,
    /// θ̇d = x6d of (16): the rolling velocity, rad/s (forward speed θ̇d·R).
    /// The position reference x5d is its integral, started at the first
    /// measured x5 (or at [`Guarded::set_position_reference`]).
    pub velocity: F,
}

/// Guards that fired during one update.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Faults {
    /// |Ξ̂/(mp g L)| ≥ 1 in (16) for (Σ_X, Σ_Y): the reference angle was clamped to ±π/2.
    pub asin_clamp: [bool; 2],
    /// A measurement or setpoint value was NaN, infinite or outside
    /// [`LIMITS`] (no real robot measures it): the last output was held.
    pub non_finite_input: bool,
    /// The update produced a non-finite value, a torque beyond
    /// [`Limits::torque`], or a non-finite internal state: the state was
    /// rolled back and the last output held.
    pub non_finite_output: bool,
}

/// Magnitudes beyond which a signal cannot be physical. A measurement
/// beyond them is treated like a NaN (a sensor or bus fault), so that a
/// single absurd sample cannot drive the estimators to overflow.
///
/// The shell angles x1, x5 themselves are not limited: they grow with the
/// distance rolled, and the controller uses only their errors
/// e1 = x1 − x1d, e5 = x5 − x5d. How far that goes depends on the float
/// type: f64 resolves x5 = 10⁷ rad (1 750 km for R = 0.175 m) to 2·10⁻⁹ rad;
/// f32 to ulp(x5)/2 = 2⁻²⁴·|x5|, i.e. 6·10⁻⁵ rad at 1 000 rad (175 m) but
/// 0.5 rad at 10⁷ rad, where e5 is mostly rounding. A firmware in f32
/// keeps x5 small by moving the origin of its measurement (an encoder
/// count) and telling the controller with [`Guarded::shift_position_origin`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Limits {
    /// |x3|, |x7|, rad: a sensor reports a pendulum angle in [−π, π].
    pub pendulum_angle: f64,
    /// |e1|, |e5|, rad: shell-angle errors; 10⁶ rad is ~170 km behind or
    /// ahead of the reference for R = 0.175 m.
    pub shell_error: f64,
    /// |x2|, |x4|, |x6|, |x8| and |θ̇d|, rad/s.
    pub rate: f64,
    /// |t − t₀|, s, t₀ the time stamp at which θ̇d last changed (about 30 years).
    pub time: f64,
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
    pendulum_angle: core::f64::consts::PI,
    shell_error: 1e6,
    rate: 1e4,
    time: 1e9,
    torque: 1e6,
};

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
    /// First-layer surfaces S1..S4 of (18) (zero for PID).
    pub surfaces: [F; 4],
    /// Second-layer surfaces (Sx, Sy) of (21) (zero for PID).
    pub sliding: [F; 2],
    /// (Ξ̂x, Ξ̂y) used in this update; `None` for a controller without an
    /// estimate (PID).
    pub estimate: Option<[F; 2]>,
    /// Pendulum references (x3d, x7d) of (16), rad.
    pub pendulum_reference: [F; 2],
    /// The shell errors (e1, ė1), (e5, ė5) of (15) formed from the setpoint.
    pub shell_errors: ShellErrors<F>,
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
    /// One update with the sample `m` and the references `setpoint`.
    /// Never panics; the torque is always finite.
    fn update(&mut self, m: &Measurement<F>, setpoint: &Setpoint<F>) -> Output<F>;
    /// Back to the state it was built in (estimates, filters, integrators,
    /// weights; the position reference starts again at the next measured
    /// x5, a start given by `set_position_reference` is forgotten).
    fn reset(&mut self);
    /// The sample period T, s.
    fn period(&self) -> F;
}

/// Everything a controller is built from. Check it with
/// [`ControllerConfig::validate`] (on the host or at start-up) or
/// [`ValidatedConfig::checked`] (in a `const`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ControllerConfig<F> {
    /// The controller's model of the robot (may differ from the plant's).
    pub params: RobotParams<F>,
    /// Gains (see [`crate::gains::Preset`]).
    pub gains: GainSet<F>,
    /// Sample period T, s.
    pub period: F,
    /// (Ξ̂x, Ξ̂y) at the first sample, N·m (the paper starts from 0).
    pub initial_estimate: [F; 2],
}

/// A [`ControllerConfig`] whose every field has been checked: controllers
/// are built from it without validation ([`Guarded::from_validated`]).
/// The only ways to get one are [`ControllerConfig::validate`] and
/// [`ValidatedConfig::checked`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ValidatedConfig<F>(ControllerConfig<F>);

impl<F> ValidatedConfig<F> {
    /// The configuration.
    pub const fn config(&self) -> &ControllerConfig<F> {
        &self.0
    }
}

impl<F: Real> ControllerConfig<F> {
    /// Section 4's robot with the given gains and period, Ξ̂(0) = 0.
    pub fn section4(gains: GainSet<F>, period: F) -> Self {
        Self {
            params: RobotParams::section4(),
            gains,
            period,
            initial_estimate: [F::zero(); 2],
        }
    }

    /// Checks parameters, gains and period, naming the bad field.
    pub fn validate(&self) -> Result<ValidatedConfig<F>, ParamError> {
        self.params.validate()?;
        self.gains.validate()?;
        require_positive("control_period", self.period)?;
        let [x, y] = self.initial_estimate;
        for (field, v) in [("initial_estimate.x", x), ("initial_estimate.y", y)] {
            if !v.is_finite() {
                return Err(ParamError {
                    field,
                    problem: Problem::NotFinite,
                });
            }
        }
        #[cfg(not(feature = "two-component-ue"))]
        if self.gains.two_component_ue {
            return Err(WITHOUT_TWO_COMPONENT_UE);
        }
        Ok(ValidatedConfig(*self))
    }
}

/// A core built without the feature `two-component-ue` (a firmware that
/// carries only the paper's UE) refuses the flag rather than ignore it.
#[cfg(not(feature = "two-component-ue"))]
const WITHOUT_TWO_COMPONENT_UE: ParamError = ParamError {
    field: "two_component_ue",
    problem: Problem::OutOfRange,
};

/// `ValidatedConfig::<f32>::checked` and `::<f64>::checked`: the checks of
/// [`ControllerConfig::validate`] as a `const fn` (generic code cannot be
/// `const`, so one per float type, both from one list: `crate::gains::for_each_gain!`).
macro_rules! const_checked {
    ($f:ty) => {
        impl ValidatedConfig<$f> {
            /// [`ControllerConfig::validate`] as a `const fn`, for a
            /// configuration fixed at compile time: with `const C = match
            /// ValidatedConfig::checked(..) { Ok(c) => c, Err(_) => panic!(..) }`
            /// a bad value is a compile error and the image carries
            /// neither the checks nor their messages. Gives the same result
            /// as `validate` (tested).
            pub const fn checked(config: ControllerConfig<$f>) -> Result<Self, ParamError> {
                const fn finite(field: &'static str, v: $f) -> Result<(), ParamError> {
                    if v.is_finite() {
                        Ok(())
                    } else {
                        Err(ParamError {
                            field,
                            problem: Problem::NotFinite,
                        })
                    }
                }
                const fn positive(field: &'static str, v: $f) -> Result<(), ParamError> {
                    if !v.is_finite() {
                        finite(field, v)
                    } else if v <= 0.0 {
                        Err(ParamError {
                            field,
                            problem: Problem::NotPositive,
                        })
                    } else {
                        Ok(())
                    }
                }
                const fn non_negative(field: &'static str, v: $f) -> Result<(), ParamError> {
                    if !v.is_finite() {
                        finite(field, v)
                    } else if v < 0.0 {
                        Err(ParamError {
                            field,
                            problem: Problem::Negative,
                        })
                    } else {
                        Ok(())
                    }
                }
                const fn limit(field: &'static str, v: $f) -> Result<(), ParamError> {
                    if v.is_nan() {
                        finite(field, v)
                    } else if v <= 0.0 {
                        Err(ParamError {
                            field,
                            problem: Problem::NotPositive,
                        })
                    } else {
                        Ok(())
                    }
                }
                let p = &config.params;
                crate::gains::check!(positive("shell_mass", p.shell_mass));
                crate::gains::check!(positive("pendulum_mass", p.pendulum_mass));
                crate::gains::check!(positive("shell_radius", p.shell_radius));
                crate::gains::check!(positive("pendulum_length", p.pendulum_length));
                crate::gains::check!(positive("gravity", p.gravity));
                let g = &config.gains;
                crate::gains::for_each_gain!(g);
                crate::gains::check!(positive("control_period", config.period));
                crate::gains::check!(finite("initial_estimate.x", config.initial_estimate[0]));
                crate::gains::check!(finite("initial_estimate.y", config.initial_estimate[1]));
                #[cfg(not(feature = "two-component-ue"))]
                if config.gains.two_component_ue {
                    return Err(WITHOUT_TWO_COMPONENT_UE);
                }
                Ok(ValidatedConfig(config))
            }
        }
    };
}
const_checked!(f32);
const_checked!(f64);

/// The shell-tracking errors (15) of both channels, formed by the guard
/// from the setpoint and the integrated position reference: (e1, ė1) =
/// (x1 − x1d, x2) and (e5, ė5) = (x5 − x5d, x6 − θ̇d). As in the paper,
/// x2d = 0 and the reference derivatives are taken as zero.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct ShellErrors<F> {
    /// (e1, ė1), rad and rad/s.
    pub balance: [F; 2],
    /// (e5, ė5), rad and rad/s.
    pub velocity: [F; 2],
}

impl<F: Copy> ShellErrors<F> {
    /// The (angle, rate) errors of `channel`.
    #[inline]
    pub fn of(&self, channel: Channel) -> [F; 2] {
        match channel {
            Channel::Balance => self.balance,
            Channel::Velocity => self.velocity,
        }
    }
}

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
    /// large x5 coarsely (see [`Limits`]).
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
