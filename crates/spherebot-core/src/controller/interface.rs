//! The controller interface: [`Measurement`] and [`Setpoint`] in, [`Output`]
//! (torques and [`Diagnostics`]) out, the [`Controller`] trait, the
//! plausibility [`Limits`], and the configuration with its validation.

use crate::gains::GainSet;
use crate::params::{require_positive, ParamError, Problem, RobotParams};
use crate::plant::State;
use crate::real::Real;

use crate::channel::Channel;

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
    /// measured x5 (or at [`Guarded::set_position_reference`](super::Guarded::set_position_reference)).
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
/// count) and telling the controller with [`Guarded::shift_position_origin`](super::Guarded::shift_position_origin).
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
/// are built from it without validation ([`Guarded::from_validated`](super::Guarded::from_validated)).
/// The only ways to get one are [`ControllerConfig::validate`] and
/// [`ValidatedConfig::checked`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ValidatedConfig<F>(pub(super) ControllerConfig<F>);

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
