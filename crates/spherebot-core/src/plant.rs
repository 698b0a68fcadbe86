//! The coupled 8-state plant: (6) for Σ_X and (12) for Σ_Y, joined by (14).
//!
//! State x = (x1..x8) = (φ, φ̇, ζ, ζ̇, θ, θ̇, γ, γ̇): balance shell angle and
//! rate, balance pendulum angle and rate, then the same for velocity. The two
//! subsystems interact only through l1, l2, evaluated from the current ζ, γ
//! at every call (ERRATA: a quasi-static projection; each planar subsystem
//! with frozen L conserves energy, the coupled one need not).

use crate::channel::Channel;
use crate::model::{ExplicitTerms, MassProperties, Subsystem};
use crate::params::RobotParams;
use crate::projection::{projected_lengths_sc, ProjectedLengths};
use crate::real::{Lane, Real};

/// Number of plant states.
pub const STATES: usize = 8;

/// The plant state x1..x8 of (6)/(12) (index 0 is x1).
pub type State<F> = [F; STATES];

/// Everything the model yields at one state; controllers reuse it so that
/// each transcendental is evaluated once per state.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CoupledTerms<F> {
    /// l1, l2 of (14).
    pub lengths: ProjectedLengths<F>,
    /// Σ_X coefficients with L = l2.
    pub balance: Subsystem<F>,
    /// Σ_Y coefficients with L = l1.
    pub velocity: Subsystem<F>,
    /// (7) at (x3, x4): f1, f2, β1, β2, h1, h2.
    pub balance_terms: ExplicitTerms<F>,
    /// (13) at (x7, x8): f3, f4, β3, β4, h3, h4.
    pub velocity_terms: ExplicitTerms<F>,
}

impl<F: Real> CoupledTerms<F> {
    /// Evaluates (14), (7) and (13) at state `x` with the parameters `params`.
    #[inline]
    pub fn at(params: &RobotParams<F>, x: &State<F>) -> Self {
        Self::with(&MassProperties::of(params), x)
    }
}

impl<F: Lane> CoupledTerms<F> {
    /// [`CoupledTerms::at`] from precomputed parameter products. Costs two
    /// `sincos`, one `sqrt` and three divides.
    #[inline]
    pub fn with(mass: &MassProperties<F>, x: &State<F>) -> Self {
        let (sz, cz) = x[2].sin_cos_each();
        let (sg, cg) = x[6].sin_cos_each();
        let lengths = projected_lengths_sc(mass.length, sz, cz, sg, cg);
        let balance = mass.subsystem(lengths.balance);
        let velocity = mass.subsystem(lengths.velocity);
        Self {
            lengths,
            balance,
            velocity,
            balance_terms: balance.terms_sc(sz, cz, x[3]),
            velocity_terms: velocity.terms_sc(sg, cg, x[7]),
        }
    }

    /// Σ_X (L = l2) or Σ_Y (L = l1): the channel's coefficients and terms.
    #[inline]
    pub fn channel(&self, channel: Channel) -> (Subsystem<F>, ExplicitTerms<F>) {
        match channel {
            Channel::Balance => (self.balance, self.balance_terms),
            Channel::Velocity => (self.velocity, self.velocity_terms),
        }
    }

    /// ẋ of (6) and (12) at the state `x` these terms were evaluated at:
    /// `torque` = (τx, τy), `disturbance` = (Ξx, Ξy).
    #[inline]
    pub fn derivative(&self, x: &State<F>, torque: [F; 2], disturbance: [F; 2]) -> State<F> {
        let (x2d, x4d) = self.balance_terms.accelerations(torque[0], disturbance[0]);
        let (x6d, x8d) = self.velocity_terms.accelerations(torque[1], disturbance[1]);
        [x[1], x2d, x[3], x4d, x[5], x6d, x[7], x8d]
    }
}

/// The coupled plant: a right-hand side ẋ = F(x, τx, τy, Ξx, Ξy).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Plant<F> {
    /// The physical parameters.
    pub params: RobotParams<F>,
    mass: MassProperties<F>,
}

impl<F: Real> Plant<F> {
    /// A plant with the given parameters (validate them first with
    /// [`RobotParams::validate`]).
    pub fn new(params: RobotParams<F>) -> Self {
        Self {
            params,
            mass: MassProperties::of(&params),
        }
    }

    /// The model at `x`, for [`Plant::derivative_from`].
    #[inline]
    pub fn terms(&self, x: &State<F>) -> CoupledTerms<F> {
        CoupledTerms::with(&self.mass, x)
    }

    /// ẋ of (6) and (12): `torque` = (τx, τy), `disturbance` = (Ξx, Ξy).
    #[inline]
    pub fn derivative(&self, x: &State<F>, torque: [F; 2], disturbance: [F; 2]) -> State<F> {
        self.derivative_from(&self.terms(x), x, torque, disturbance)
    }

    /// ẋ from terms already evaluated at `x` (by [`CoupledTerms::at`] with these parameters).
    #[inline]
    pub fn derivative_from(
        &self,
        t: &CoupledTerms<F>,
        x: &State<F>,
        torque: [F; 2],
        disturbance: [F; 2],
    ) -> State<F> {
        t.derivative(x, torque, disturbance)
    }

    /// The sum of the two subsystems' mechanical energies at the current l1, l2.
    ///
    /// Not an invariant of the coupled plant: the projection counts the
    /// pendulum's height in both planes (V = −mp g l2 cos ζ − mp g l1 cos γ), so
    /// it changes even with τ = Ξ = 0. Each planar subsystem with frozen L
    /// conserves its own [`Subsystem::energy`] exactly.
    pub fn energy(&self, x: &State<F>) -> F {
        let t = self.terms(x);
        t.balance.energy(x[1], x[2], x[3]) + t.velocity.energy(x[5], x[6], x[7])
    }
}
