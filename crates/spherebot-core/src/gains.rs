//! Controller gains of section 4, the named presets, and overrides by name.
//!
//! NNSMC uses "the same control parameters as UESMC" (section 4), so one
//! [`GainSet`] holds the sliding-mode gains shared by both, the estimator
//! gains of UESMC, the weight rates of NNSMC and the PID gains.

use crate::channel::Channel;
use crate::params::{limit_problem, non_negative_problem, positive_problem, ParamError, Problem};
use crate::real::Real;

/// THE table of the gains: one line per gain, in index order (the command
/// link's `SetGain` index, [`GAIN_NAMES`], [`Gain::ALL`]), each with its
/// [`Gain`] variant and doc, its index, its name in scenario files, its rule
/// (`positive`: finite, > 0; `non_negative`: finite, ≥ 0; `limit`: > 0, may
/// be infinite; `flag`: 0 or 1) and its field in a [`GainSet`]. Everything
/// that lists the gains is generated from it: `$cb!{ (args) entries }` is
/// called with every entry ([`Gain`], [`GAIN_NAMES`], [`Gain::ALL`],
/// [`Gain::from_index`], the rules, the fields set by name, and
/// [`for_each_gain`], the checks of [`GainSet::validate`] and the `const`
/// [`crate::controller::ValidatedConfig::checked`]).
macro_rules! gain_table {
    ($($cb:ident)::+ $(, $arg:tt)*) => {
        $($cb)::+! {
            ($($arg),*)
            /// c1 of (18).
            C1 = 0, "c1", positive, (balance.c_shell);
            /// c2 of (18).
            C2 = 1, "c2", positive, (balance.c_pendulum);
            /// c3 of (18).
            C3 = 2, "c3", positive, (velocity.c_shell);
            /// c4 of (18).
            C4 = 3, "c4", positive, (velocity.c_pendulum);
            /// λ1 of (21).
            Lambda1 = 4, "lambda1", positive, (balance.lambda_shell);
            /// λ2 of (21).
            Lambda2 = 5, "lambda2", positive, (balance.lambda_pendulum);
            /// λ3 of (21).
            Lambda3 = 6, "lambda3", positive, (velocity.lambda_shell);
            /// λ4 of (21).
            Lambda4 = 7, "lambda4", positive, (velocity.lambda_pendulum);
            /// k1 of (29).
            K1 = 8, "k1", positive, (balance.k_switch);
            /// k2 of (29).
            K2 = 9, "k2", positive, (balance.k_linear);
            /// k3 of (29).
            K3 = 10, "k3", positive, (velocity.k_switch);
            /// k4 of (29).
            K4 = 11, "k4", positive, (velocity.k_linear);
            /// ℓ1 of (22).
            Ell1 = 12, "ell1", positive, (balance_estimator.filter_time);
            /// ℓ2 of (22).
            Ell2 = 13, "ell2", positive, (velocity_estimator.filter_time);
            /// n1 of (24).
            N1 = 14, "n1", positive, (balance_estimator.forgetting);
            /// n2 of (24).
            N2 = 15, "n2", positive, (velocity_estimator.forgetting);
            /// Γ1 of (27).
            Gamma1 = 16, "gamma1", positive, (balance_estimator.gamma);
            /// Γ2 of (27).
            Gamma2 = 17, "gamma2", positive, (velocity_estimator.gamma);
            /// ρ1 of (27).
            Rho1 = 18, "rho1", positive, (balance_estimator.rho);
            /// ρ2 of (27).
            Rho2 = 19, "rho2", positive, (velocity_estimator.rho);
            /// η1 of (31a).
            Eta1 = 20, "eta1", positive, (eta[0]);
            /// η2 of (31b).
            Eta2 = 21, "eta2", positive, (eta[1]);
            /// η3 of (31c).
            Eta3 = 22, "eta3", positive, (eta[2]);
            /// η4 of (31d).
            Eta4 = 23, "eta4", positive, (eta[3]);
            /// PID's Kp.
            Kp = 24, "kp", non_negative, (pid.kp);
            /// PID's Ki.
            Ki = 25, "ki", non_negative, (pid.ki);
            /// PID's Kd.
            Kd = 26, "kd", non_negative, (pid.kd);
            /// PID's |τ| limit.
            TorqueLimit = 27, "torque_limit", limit, (pid.torque_limit);
            /// PID's anti-windup flag (0 or 1).
            AntiWindup = 28, "anti_windup", flag, (pid.anti_windup);
            /// φx, Σ_X's boundary layer.
            PhiX = 29, "phi_x", non_negative, (balance.boundary_layer);
            /// φy, Σ_Y's boundary layer.
            PhiY = 30, "phi_y", non_negative, (velocity.boundary_layer);
            /// UESMC's estimator flag (0 or 1).
            TwoComponentUe = 31, "two_component_ue", flag, (two_component_ue);
        }
    };
}
pub(crate) use gain_table;

/// Checks every gain of the [`GainSet`] `$g` with the function named by its
/// rule (`positive`, `non_negative` or `limit`, in scope at the call), in
/// index order, returning the first error (the flags have nothing to check).
macro_rules! for_each_gain {
    ($g:ident) => {
        crate::gains::gain_table!(crate::gains::check_each, $g)
    };
}
pub(crate) use for_each_gain;

/// [`gain_table`]'s callback for [`for_each_gain`].
macro_rules! check_each {
    (($g:ident) $($(#[$doc:meta])* $variant:ident = $index:literal, $name:literal, $rule:ident, ($($field:tt)+);)*) => {
        $(crate::gains::check_gain!($g, $rule, $name, $($field)+);)*
    };
}
pub(crate) use check_each;

/// `return Err(e)` when `$e` is `Err(e)` (`?` is not allowed in a `const fn`).
macro_rules! check {
    ($e:expr) => {
        #[allow(clippy::question_mark)]
        if let Err(e) = $e {
            return Err(e);
        }
    };
}
pub(crate) use check;

/// For [`for_each_gain`]: checks `$g.field` with the function named `kind`
/// in scope (`positive`, `non_negative` or `limit`); a flag is not checked.
macro_rules! check_gain {
    ($g:ident, flag, $name:literal, $($field:tt)+) => {};
    ($g:ident, $kind:ident, $name:literal, $($field:tt)+) => {
        crate::gains::check!($kind($name, $g.$($field)+))
    };
}
pub(crate) use check_gain;

/// Gains of one subsystem's hierarchical sliding-mode law (18), (21), (29).
///
/// For Σ_X: (c1, c2, λ1, λ2, k1, k2); for Σ_Y: (c3, c4, λ3, λ4, k3, k4).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ChannelGains<F> {
    /// c1 / c3 of (18): slope of the shell surface S1 = c1 e1 + ė1.
    pub c_shell: F,
    /// c2 / c4 of (18): slope of the pendulum surface S2 = c2 e3 + ė3.
    pub c_pendulum: F,
    /// λ1 / λ3 of (21): weight of the shell surface in Sx.
    pub lambda_shell: F,
    /// λ2 / λ4 of (21): weight of the pendulum surface in Sx.
    pub lambda_pendulum: F,
    /// k1 / k3 of (29): gain of the switching term sign(Sx).
    pub k_switch: F,
    /// k2 / k4 of (29): gain of the linear reaching term Sx.
    pub k_linear: F,
    /// φx / φy: width of the boundary layer of the switching term,
    /// k1·sat(Sx/φx) instead of k1·sgn(Sx); 0 (the paper's presets) is sgn
    /// bit for bit ([`crate::surface::switching`]).
    pub boundary_layer: F,
}

/// Gains of one uncertainty estimator, (22)–(27).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct EstimatorGains<F> {
    /// ℓ1 / ℓ2 of (22): time constant of the first-order filters, s.
    pub filter_time: F,
    /// n1 / n2 of (24): forgetting rate of P and Q, 1/s.
    pub forgetting: F,
    /// Γ1 / Γ2 of (27): gain on the estimation-error function H.
    pub gamma: F,
    /// ρ1 / ρ2 of (27): gain on the sliding variable.
    pub rho: F,
}

/// PID gains of section 4 (the same diagonal gain on shell and pendulum error).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PidGains<F> {
    /// Kp (diagonal of K_px = K_py).
    pub kp: F,
    /// Ki (diagonal of K_ix = K_iy), 1/s.
    pub ki: F,
    /// Kd (diagonal of K_dx = K_dy), s.
    pub kd: F,
    /// |τ| limit per channel, N·m; infinite = off (the paper preset).
    pub torque_limit: F,
    /// Stop integrating while the output saturates (only with a finite limit).
    pub anti_windup: bool,
}

/// All gains of the three controllers.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct GainSet<F> {
    /// Σ_X sliding-mode gains (UESMC and NNSMC).
    pub balance: ChannelGains<F>,
    /// Σ_Y sliding-mode gains (UESMC and NNSMC).
    pub velocity: ChannelGains<F>,
    /// UE of Σ_X: ℓ1, n1, Γ1, ρ1.
    pub balance_estimator: EstimatorGains<F>,
    /// UE of Σ_Y: ℓ2, n2, Γ2, ρ2.
    pub velocity_estimator: EstimatorGains<F>,
    /// η1..η4 of (31a–d), NNSMC weight rates.
    pub eta: [F; 4],
    /// PID gains.
    pub pid: PidGains<F>,
    /// UESMC's estimator: the paper's scalar UE (false) or the two-component
    /// lumped UE of [`crate::lumped_estimator`] (true; docs/ESTIMATOR.md).
    pub two_component_ue: bool,
}

/// A named gain preset.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Preset {
    /// Section 4 exactly as printed.
    Paper,
    /// ERRATA's correction: n2 = 20, c1 = 0.5, k2 = 5, everything else as printed.
    Corrected,
    /// Beyond the paper, for robots that differ from the model
    /// ([`GainSet::ROBUST`](GainSet#associatedconstant.ROBUST), docs/ROBUSTNESS.md):
    /// the two-component UE, boundary layers and gains found by `spherebot tune`.
    Robust,
}

impl Preset {
    /// All presets, for listings and sweeps.
    pub const ALL: [Preset; 3] = [Preset::Paper, Preset::Corrected, Preset::Robust];

    /// The preset's name as written in scenario files and on the command line.
    pub fn name(self) -> &'static str {
        match self {
            Preset::Paper => "paper",
            Preset::Corrected => "corrected",
            Preset::Robust => "robust",
        }
    }

    /// The preset called `name` (`paper`, `corrected` or `robust`).
    pub fn from_name(name: &str) -> Option<Self> {
        Self::ALL.into_iter().find(|p| p.name() == name)
    }
}

/// An override that cannot be applied.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum GainError {
    /// No gain has this name.
    UnknownName,
    /// The value is not acceptable for this gain.
    BadValue(ParamError),
}

impl core::fmt::Display for GainError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match self {
            GainError::UnknownName => f.write_str("no gain has this name"),
            GainError::BadValue(e) => e.fmt(f),
        }
    }
}

impl core::error::Error for GainError {
    fn source(&self) -> Option<&(dyn core::error::Error + 'static)> {
        match self {
            GainError::UnknownName => None,
            GainError::BadValue(e) => Some(e),
        }
    }
}

/// [`gain_table`]'s callback: the items that list every gain.
macro_rules! gain_items {
    (() $($(#[$doc:meta])* $variant:ident = $index:literal, $name:literal, $rule:ident, ($($field:tt)+);)*) => {
        /// The number of gains.
        pub const GAIN_COUNT: usize = [$($name),*].len();

        /// The names accepted by [`GainSet::set`], in the paper's notation, and
        /// beyond the paper `phi_x`, `phi_y` (boundary layers) and
        /// `two_component_ue` (0 or 1: the estimator of UESMC).
        pub const GAIN_NAMES: [&str; GAIN_COUNT] = [$($name),*];

        /// One gain of a [`GainSet`], by the paper's symbol: the order and the
        /// spelling of [`GAIN_NAMES`] (`Gain::ALL[i].name() == GAIN_NAMES[i]`), so
        /// that an index into the table (the command link's `SetGain`) names it.
        #[derive(Clone, Copy, Debug, PartialEq, Eq)]
        #[repr(u8)]
        pub enum Gain {
            $($(#[$doc])* $variant = $index,)*
        }

        impl Gain {
            /// Every gain, in the order of [`GAIN_NAMES`].
            pub const ALL: [Gain; GAIN_COUNT] = [$(Gain::$variant),*];

            /// The gain at `index` of [`GAIN_NAMES`], `None` past the end.
            pub const fn from_index(index: u8) -> Option<Gain> {
                // A match rather than `ALL[index]`: no table (on AVR a table of
                // constants is copied to RAM), the identity once compiled.
                Some(match index {
                    $($index => Gain::$variant,)*
                    _ => return None,
                })
            }

            fn rule(self) -> Rule {
                match self {
                    $(Gain::$variant => rule_of!($rule),)*
                }
            }
        }

        impl<F: Real> GainSet<F> {
            /// A mutable reference to `gain`, except the flags `anti_windup` and
            /// `two_component_ue`.
            fn slot(&mut self, gain: Gain) -> Option<&mut F> {
                match gain {
                    $(Gain::$variant => slot_of!(self, $rule, $($field)+),)*
                }
            }
        }

        // The table's indices are its positions: 0, 1, 2, … in order.
        const _: () = {
            let mut i = 0;
            while i < GAIN_COUNT {
                assert!(Gain::ALL[i] as usize == i);
                i += 1;
            }
        };
    };
}

/// The [`Rule`] of a rule's name in [`gain_table`].
macro_rules! rule_of {
    (positive) => {
        Rule::Positive
    };
    (non_negative) => {
        Rule::NonNegative
    };
    (limit) => {
        Rule::Limit
    };
    (flag) => {
        Rule::Flag
    };
}

/// The field of a gain in a set, `None` for a flag (a `bool`, not a number).
macro_rules! slot_of {
    ($s:ident, flag, $($field:tt)+) => {
        None
    };
    ($s:ident, $rule:ident, $($field:tt)+) => {
        Some(&mut $s.$($field)+)
    };
}

gain_table!(gain_items);

/// What a value of a gain must be.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Rule {
    /// Finite and > 0.
    Positive,
    /// Finite and ≥ 0.
    NonNegative,
    /// > 0, may be infinite.
    Limit,
    /// 0 or 1.
    Flag,
}

impl Gain {
    /// Its index in [`GAIN_NAMES`] and [`Gain::ALL`].
    pub const fn index(self) -> u8 {
        self as u8
    }

    /// The gain spelled `name` in [`GAIN_NAMES`].
    pub fn from_name(name: &str) -> Option<Gain> {
        let i = GAIN_NAMES.iter().position(|n| *n == name)?;
        Self::from_index(i as u8)
    }

    /// Its name in [`GAIN_NAMES`] (scenario files, the command line).
    pub fn name(self) -> &'static str {
        GAIN_NAMES[self as usize]
    }

    /// Checks `value` for this gain alone, with the rules of
    /// [`GainSet::validate`] (the same functions), and no names: a
    /// firmware that calls it carries no message.
    pub fn check<F: Real>(self, value: F) -> Result<(), Problem> {
        match self.rule() {
            Rule::Positive => positive_problem(value),
            Rule::NonNegative => non_negative_problem(value),
            Rule::Limit => limit_problem(value),
            Rule::Flag if value == F::zero() || value == F::one() => Ok(()),
            Rule::Flag => Err(Problem::OutOfRange),
        }
    }

    /// [`Gain::check`] for a running controller
    /// ([`crate::controller::Guarded::set_gain`]): `two_component_ue` picks
    /// the estimator's state when the controller is built, so it is
    /// refused ([`Problem::FixedAtBuild`]) whatever the value.
    pub fn check_running<F: Real>(self, value: F) -> Result<(), GainRejected> {
        let problem = if self == Gain::TwoComponentUe {
            Err(Problem::FixedAtBuild)
        } else {
            self.check(value)
        };
        problem.map_err(|problem| GainRejected {
            gain: self,
            problem,
        })
    }
}

/// A value refused for a gain: which gain and why. Displayed as
/// "`k1` must be positive"; the value carries no string itself.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct GainRejected {
    /// The gain.
    pub gain: Gain,
    /// What is wrong with the value.
    pub problem: Problem,
}

impl core::fmt::Display for GainRejected {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        write!(f, "`{}` {}", self.gain.name(), self.problem)
    }
}

impl core::error::Error for GainRejected {}

impl<F: Real> GainSet<F> {
    /// The gains of a preset.
    pub fn preset(preset: Preset) -> Self {
        let mut g = Self::paper();
        match preset {
            Preset::Paper => {}
            Preset::Corrected => {
                g.velocity_estimator.forgetting = F::of(20.0);
                g.balance.c_shell = F::of(0.5);
                g.balance.k_linear = F::of(5.0);
            }
            Preset::Robust => g = GainSet::<f64>::ROBUST.cast(),
        }
        g
    }

    /// Section 4 as printed ([`GainSet::PAPER`](GainSet#associatedconstant.PAPER) in `F`).
    pub fn paper() -> Self {
        GainSet::<f64>::PAPER.cast()
    }

    /// The sliding-mode gains of `channel`.
    #[inline]
    pub fn channel(&self, channel: Channel) -> ChannelGains<F> {
        match channel {
            Channel::Balance => self.balance,
            Channel::Velocity => self.velocity,
        }
    }

    /// The estimator gains of `channel`.
    #[inline]
    pub fn estimator(&self, channel: Channel) -> EstimatorGains<F> {
        match channel {
            Channel::Balance => self.balance_estimator,
            Channel::Velocity => self.velocity_estimator,
        }
    }

    /// Sets `gain` to `value` after [`Gain::check`]; a refused value
    /// leaves the set unchanged.
    pub fn set_gain(&mut self, gain: Gain, value: F) -> Result<(), GainRejected> {
        gain.check(value)
            .map_err(|problem| GainRejected { gain, problem })?;
        match self.slot(gain) {
            Some(slot) => *slot = value,
            None if gain == Gain::AntiWindup => self.pid.anti_windup = value == F::one(),
            None => self.two_component_ue = value == F::one(),
        }
        Ok(())
    }

    /// Sets the gain called `name` (paper notation, see [`GAIN_NAMES`]).
    ///
    /// Gains must be finite and positive, except `kp`, `ki`, `kd`, `phi_x`,
    /// `phi_y` (≥ 0), `torque_limit` (> 0, may be infinite) and the flags
    /// `anti_windup`, `two_component_ue` (0 or 1): [`Gain::check`].
    pub fn set(&mut self, name: &'static str, value: F) -> Result<(), GainError> {
        let gain = Gain::from_name(name).ok_or(GainError::UnknownName)?;
        self.set_gain(gain, value).map_err(|e| {
            GainError::BadValue(ParamError {
                field: name,
                problem: e.problem,
            })
        })
    }

    /// The gain called `name` (see [`GAIN_NAMES`]; `anti_windup` as 0 or 1),
    /// `None` for an unknown name.
    pub fn get(&self, name: &str) -> Option<F> {
        if name == "anti_windup" {
            return Some(if self.pid.anti_windup {
                F::one()
            } else {
                F::zero()
            });
        }
        let mut copy = *self;
        copy.slot(Gain::from_name(name)?).map(|v| *v)
    }

    /// Looks a name up in [`GAIN_NAMES`], giving the `'static` spelling that
    /// [`GainSet::set`] and its errors use.
    pub fn canonical_name(name: &str) -> Option<&'static str> {
        GAIN_NAMES.iter().copied().find(|n| *n == name)
    }

    /// Checks every gain (for a set built by hand rather than through
    /// `set`): the rules of [`GainSet::set`], naming the first bad gain.
    pub fn validate(&self) -> Result<(), ParamError> {
        use crate::params::{
            require_limit as limit, require_non_negative as non_negative,
            require_positive as positive,
        };
        let g = self;
        for_each_gain!(g);
        Ok(())
    }

    /// Converts to another float type.
    pub fn cast<G: Real>(&self) -> GainSet<G> {
        let c = |v: F| G::of(v.to_f64_lossy());
        let ch = |g: &ChannelGains<F>| ChannelGains {
            c_shell: c(g.c_shell),
            c_pendulum: c(g.c_pendulum),
            lambda_shell: c(g.lambda_shell),
            lambda_pendulum: c(g.lambda_pendulum),
            k_switch: c(g.k_switch),
            k_linear: c(g.k_linear),
            boundary_layer: c(g.boundary_layer),
        };
        let est = |g: &EstimatorGains<F>| EstimatorGains {
            filter_time: c(g.filter_time),
            forgetting: c(g.forgetting),
            gamma: c(g.gamma),
            rho: c(g.rho),
        };
        GainSet {
            balance: ch(&self.balance),
            velocity: ch(&self.velocity),
            balance_estimator: est(&self.balance_estimator),
            velocity_estimator: est(&self.velocity_estimator),
            eta: [
                c(self.eta[0]),
                c(self.eta[1]),
                c(self.eta[2]),
                c(self.eta[3]),
            ],
            pid: PidGains {
                kp: c(self.pid.kp),
                ki: c(self.pid.ki),
                kd: c(self.pid.kd),
                torque_limit: c(self.pid.torque_limit),
                anti_windup: self.pid.anti_windup,
            },
            two_component_ue: self.two_component_ue,
        }
    }
}

impl GainSet<f64> {
    /// Section 4 as printed: c1 = c3 = 0.01, c2 = c4 = 5, λ = (1.45, 1.6, 0.5, 1),
    /// ℓ1 = ℓ2 = 0.001, n1 = n2 = 1, Γ1 = Γ2 = 250, ρ1 = 0.225, ρ2 = 0.45,
    /// k = (0.01, 0.35, 0.5, 0.1), η = (20, 20, 1, 1), Kp = 3.4, Ki = 0.02, Kd = 1,
    /// no PID torque limit.
    pub const PAPER: Self = Self {
        balance: ChannelGains {
            c_shell: 0.01,
            c_pendulum: 5.0,
            lambda_shell: 1.45,
            lambda_pendulum: 1.6,
            k_switch: 0.01,
            k_linear: 0.35,
            boundary_layer: 0.0,
        },
        velocity: ChannelGains {
            c_shell: 0.01,
            c_pendulum: 5.0,
            lambda_shell: 0.5,
            lambda_pendulum: 1.0,
            k_switch: 0.5,
            k_linear: 0.1,
            boundary_layer: 0.0,
        },
        balance_estimator: EstimatorGains {
            filter_time: 0.001,
            forgetting: 1.0,
            gamma: 250.0,
            rho: 0.225,
        },
        velocity_estimator: EstimatorGains {
            filter_time: 0.001,
            forgetting: 1.0,
            gamma: 250.0,
            rho: 0.45,
        },
        eta: [20.0, 20.0, 1.0, 1.0],
        pid: PidGains {
            kp: 3.4,
            ki: 0.02,
            kd: 1.0,
            torque_limit: f64::INFINITY,
            anti_windup: false,
        },
        two_component_ue: false,
    };

    /// ERRATA's correction of [`GainSet::PAPER`](GainSet#associatedconstant.PAPER):
    /// n2 = 20, c1 = 0.5, k2 = 5.
    pub const CORRECTED: Self = {
        let mut g = Self::PAPER;
        g.velocity_estimator.forgetting = 20.0;
        g.balance.c_shell = 0.5;
        g.balance.k_linear = 5.0;
        g
    };

    /// The robust preset: [`GainSet::CORRECTED`](GainSet#associatedconstant.CORRECTED)
    /// with the two-component UE, boundary layers φx, φy and gains found by
    /// `spherebot tune` for the whole on-board chain from switch-on
    /// (docs/ROBUSTNESS.md, "How the robust preset was found": the commands,
    /// the front of the sets measured and the held-out checks).
    ///
    /// k1 = 4.084 and n2 = 46.04 are the first tuning's, on the ideal chain
    /// (`scenarios/robustness.toml`). The others are the winner of `spherebot
    /// tune --scenario scenarios/robustness-chain.toml` (p90 of the bounds
    /// ratio, 60 robots of seed 11, validated on seed 12: c1, k2, c3, k3,
    /// k4, λ3, φy as found), then two gains set by hand: φx = 0.5 (the
    /// winner's 0.1226 chatters past the corrected preset's TV of τx) and
    /// λ1 = 2 (the winner's 3.12 makes NNSMC, which shares these Σ_X gains,
    /// diverge on section 4). It goes with the start-up's default
    /// `lean_rate` of 0.175 rad/s ([`crate::startup`]), at which the servo
    /// delivers τx within 5 % of Ξx from switch-on.
    pub const ROBUST: Self = {
        let mut g = Self::CORRECTED;
        g.two_component_ue = true;
        g.balance.lambda_shell = 2.0;
        g.balance.c_shell = 0.81504;
        g.balance.k_switch = 4.084;
        g.balance.k_linear = 5.09116;
        g.balance.boundary_layer = 0.5;
        g.velocity.c_shell = 0.748419;
        g.velocity.lambda_shell = 1.19185;
        g.velocity.k_switch = 7.70691;
        g.velocity.k_linear = 1.50381;
        g.velocity.boundary_layer = 0.367688;
        g.velocity_estimator.forgetting = 46.04;
        g
    };

    /// Rounds to f32 (as [`GainSet::cast`] does), in a `const`.
    pub const fn to_f32(&self) -> GainSet<f32> {
        const fn ch(g: &ChannelGains<f64>) -> ChannelGains<f32> {
            ChannelGains {
                c_shell: g.c_shell as f32,
                c_pendulum: g.c_pendulum as f32,
                lambda_shell: g.lambda_shell as f32,
                lambda_pendulum: g.lambda_pendulum as f32,
                k_switch: g.k_switch as f32,
                k_linear: g.k_linear as f32,
                boundary_layer: g.boundary_layer as f32,
            }
        }
        const fn est(g: &EstimatorGains<f64>) -> EstimatorGains<f32> {
            EstimatorGains {
                filter_time: g.filter_time as f32,
                forgetting: g.forgetting as f32,
                gamma: g.gamma as f32,
                rho: g.rho as f32,
            }
        }
        let [e1, e2, e3, e4] = self.eta;
        GainSet {
            balance: ch(&self.balance),
            velocity: ch(&self.velocity),
            balance_estimator: est(&self.balance_estimator),
            velocity_estimator: est(&self.velocity_estimator),
            eta: [e1 as f32, e2 as f32, e3 as f32, e4 as f32],
            pid: PidGains {
                kp: self.pid.kp as f32,
                ki: self.pid.ki as f32,
                kd: self.pid.kd as f32,
                torque_limit: self.pid.torque_limit as f32,
                anti_windup: self.pid.anti_windup,
            },
            two_component_ue: self.two_component_ue,
        }
    }
}

impl GainSet<f32> {
    /// [`GainSet::PAPER`](GainSet#associatedconstant.PAPER) in f32, for a `const` configuration.
    pub const PAPER: Self = GainSet::<f64>::PAPER.to_f32();
    /// [`GainSet::CORRECTED`](GainSet#associatedconstant.CORRECTED) in f32.
    pub const CORRECTED: Self = GainSet::<f64>::CORRECTED.to_f32();
    /// [`GainSet::ROBUST`](GainSet#associatedconstant.ROBUST) in f32.
    pub const ROBUST: Self = GainSet::<f64>::ROBUST.to_f32();
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The constants are the presets, in both float types, bit for bit.
    #[test]
    fn const_presets_are_the_presets() {
        assert_eq!(GainSet::<f64>::PAPER, GainSet::<f64>::preset(Preset::Paper));
        assert_eq!(
            GainSet::<f64>::CORRECTED,
            GainSet::<f64>::preset(Preset::Corrected)
        );
        assert_eq!(GainSet::<f32>::PAPER, GainSet::<f32>::preset(Preset::Paper));
        assert_eq!(
            GainSet::<f32>::CORRECTED,
            GainSet::<f32>::preset(Preset::Corrected)
        );
        assert_eq!(
            GainSet::<f32>::CORRECTED,
            GainSet::<f64>::CORRECTED.cast::<f32>()
        );
        assert_eq!(
            GainSet::<f64>::ROBUST,
            GainSet::<f64>::preset(Preset::Robust)
        );
        assert_eq!(
            GainSet::<f32>::ROBUST,
            GainSet::<f32>::preset(Preset::Robust)
        );
    }

    /// The robust preset is the corrected one with the two-component UE and
    /// exactly the boundary layers and gains it lists.
    #[test]
    fn robust_differs_from_corrected_in_its_listed_gains() {
        let mut c = GainSet::<f64>::CORRECTED;
        let r = GainSet::<f64>::ROBUST;
        assert!(!c.two_component_ue && r.two_component_ue);
        assert_eq!(c.balance.boundary_layer, 0.0);
        for (name, value) in [
            ("lambda1", 2.0),
            ("c1", 0.81504),
            ("k1", 4.084),
            ("k2", 5.09116),
            ("phi_x", 0.5),
            ("c3", 0.748419),
            ("lambda3", 1.19185),
            ("k3", 7.70691),
            ("k4", 1.50381),
            ("n2", 46.04),
            ("phi_y", 0.367688),
            ("two_component_ue", 1.0),
        ] {
            c.set(name, value).unwrap();
        }
        assert_eq!(c, r);
    }

    /// `validate` checks every gain that `set` checks, under the same name
    /// (the list behind it is written apart from `set`).
    #[test]
    fn validate_names_every_bad_gain() {
        for name in GAIN_NAMES {
            if name == "anti_windup" || name == "two_component_ue" {
                continue;
            }
            let mut g = GainSet::<f64>::paper();
            *g.slot(Gain::from_name(name).unwrap()).unwrap() = f64::NAN;
            assert_eq!(
                g.validate(),
                Err(ParamError {
                    field: name,
                    problem: Problem::NotFinite
                })
            );
            *g.slot(Gain::from_name(name).unwrap()).unwrap() = -1.0;
            let e = g.validate().unwrap_err();
            assert_eq!(e.field, name);
            assert_eq!(g.set(name, -1.0), Err(GainError::BadValue(e)));
        }
    }

    #[test]
    fn corrected_differs_from_paper_in_exactly_three_gains() {
        let mut p = GainSet::<f64>::paper();
        let c = GainSet::<f64>::preset(Preset::Corrected);
        assert_ne!(p, c);
        p.set("n2", 20.0).unwrap();
        p.set("c1", 0.5).unwrap();
        p.set("k2", 5.0).unwrap();
        assert_eq!(p, c);
    }

    /// Every list made from the one table agrees: index, variant, name, the
    /// field set and read by name, and the rule (a flag takes 0 or 1 only).
    #[test]
    fn the_gains_are_listed_once_and_every_list_agrees() {
        assert_eq!(GAIN_COUNT, 32);
        for (i, gain) in Gain::ALL.into_iter().enumerate() {
            assert_eq!(Gain::from_index(i as u8), Some(gain));
            assert_eq!(gain.index() as usize, i);
            assert_eq!(gain.name(), GAIN_NAMES[i]);
            assert_eq!(Gain::from_name(GAIN_NAMES[i]), Some(gain));
            let flag = gain.rule() == Rule::Flag;
            assert_eq!(gain.check(0.5f64).is_err(), flag, "{}", gain.name());
            let mut g = GainSet::<f64>::paper();
            let value = if flag { 1.0 } else { 0.375 + i as f64 };
            g.set_gain(gain, value).unwrap();
            assert_ne!(g, GainSet::<f64>::paper(), "{} sets nothing", gain.name());
            if gain != Gain::TwoComponentUe {
                assert_eq!(g.get(gain.name()), Some(value), "{}", gain.name());
            }
        }
        assert_eq!(Gain::from_index(GAIN_COUNT as u8), None);
    }

    #[test]
    fn every_name_round_trips_and_presets_validate() {
        for preset in Preset::ALL {
            GainSet::<f64>::preset(preset).validate().unwrap();
            assert_eq!(Preset::from_name(preset.name()), Some(preset));
        }
        for name in GAIN_NAMES {
            let mut g = GainSet::<f64>::paper();
            g.set(name, 1.0).unwrap();
        }
        assert_eq!(Preset::from_name("fast"), None);
    }

    #[test]
    fn bad_overrides_are_rejected_with_their_name() {
        let mut g = GainSet::<f64>::paper();
        assert_eq!(g.set("k9", 1.0), Err(GainError::UnknownName));
        let e = g.set("k2", -1.0).unwrap_err();
        assert_eq!(
            e,
            GainError::BadValue(ParamError {
                field: "k2",
                problem: Problem::NotPositive
            })
        );
        assert!(g.set("gamma1", f64::NAN).is_err());
        assert!(g.set("anti_windup", 0.5).is_err());
        assert!(g.set("torque_limit", f64::INFINITY).is_ok());
        assert_eq!(g, {
            let mut p = GainSet::paper();
            p.pid.torque_limit = f64::INFINITY;
            p
        });
    }

    /// `Gain` is the table: index, name and order of `GAIN_NAMES`, and
    /// nothing past its end (the link's index 255 names no gain).
    #[test]
    fn gains_are_the_name_table() {
        assert_eq!(Gain::ALL.len(), GAIN_NAMES.len());
        for (i, (gain, name)) in Gain::ALL.iter().zip(GAIN_NAMES).enumerate() {
            assert_eq!(usize::from(gain.index()), i);
            assert_eq!(gain.name(), name);
            assert_eq!(Gain::from_index(i as u8), Some(*gain));
            assert_eq!(Gain::from_name(name), Some(*gain));
        }
        for i in GAIN_NAMES.len()..=255 {
            assert_eq!(Gain::from_index(i as u8), None);
        }
        assert_eq!(Gain::from_name("k9"), None);
    }

    /// The single-gain check gives what the whole set's validation gives
    /// for the same value in the same field, on every gain and every class
    /// of value (the flags, which `validate` has no value to check of, are
    /// 0 or 1 only).
    #[test]
    fn the_single_gain_check_is_the_validation_rule() {
        let values = [
            f64::NAN,
            f64::INFINITY,
            f64::NEG_INFINITY,
            -1.0,
            -0.0,
            0.0,
            1e-30,
            0.5,
            1.0,
            20.0,
        ];
        for gain in Gain::ALL {
            for v in values {
                let check = gain.check(v);
                let mut g = GainSet::<f64>::CORRECTED;
                match g.slot(gain) {
                    Some(slot) => {
                        *slot = v;
                        let want = g.validate().map_err(|e| {
                            assert_eq!(e.field, gain.name());
                            e.problem
                        });
                        assert_eq!(check, want, "{} = {v}", gain.name());
                    }
                    None => {
                        let flag = v == 0.0 || v == 1.0;
                        assert_eq!(check.is_ok(), flag, "{} = {v}", gain.name());
                    }
                }
            }
        }
    }

    /// `set_gain` writes the named field and nothing else; a refused value
    /// leaves the set as it was; `set` by name is the same.
    #[test]
    fn set_gain_writes_one_field_or_nothing() {
        for gain in Gain::ALL {
            let mut g = GainSet::<f64>::CORRECTED;
            let want = if gain.rule() == Rule::Flag { 1.0 } else { 0.75 };
            assert_eq!(g.set_gain(gain, want), Ok(()));
            let mut by_name = GainSet::<f64>::CORRECTED;
            by_name.set(gain.name(), want).unwrap();
            assert_eq!(g, by_name, "{}", gain.name());
            assert_ne!(g, GainSet::<f64>::CORRECTED, "{}", gain.name());
            if let Some(v) = g.slot(gain) {
                assert_eq!(*v, want);
                // Every other field as it was.
                *v = GainSet::<f64>::CORRECTED.get(gain.name()).unwrap();
                assert_eq!(g, GainSet::<f64>::CORRECTED, "{}", gain.name());
            }
            let mut g = GainSet::<f64>::CORRECTED;
            assert_eq!(
                g.set_gain(gain, f64::NAN),
                Err(GainRejected {
                    gain,
                    problem: if gain.rule() == Rule::Flag {
                        Problem::OutOfRange
                    } else {
                        Problem::NotFinite
                    }
                })
            );
            assert_eq!(g, GainSet::<f64>::CORRECTED);
        }
    }
}
