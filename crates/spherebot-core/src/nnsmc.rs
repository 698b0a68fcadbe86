//! NNSMC: the neural-network sliding-mode baseline of section 4.
//!
//! The sliding-mode law is UESMC's (18), (21), (29) with the same gains; the
//! disturbance terms d1 = h1Ξx, d2 = h2Ξx (and d3, d4 for Σ_Y) are
//! approximated by radial-basis networks d̂ = Ŵᵀφ(x) whose weights follow
//! (31a–d): dŴ/dt = η S φ(x), integrated by explicit Euler over one sample
//! (the law has no decay term, so there is no stiffness to guard against).
//!
//! The paper gives no basis. [`Basis`] is a grid of Gaussian RBFs on the
//! subsystem's pendulum state (q, q̇), which is bounded; RBFs on the shell
//! angle vanish as the shell rolls away and the loop runs off (ERRATA). With
//! one surface per subsystem only λ1d1 + λ2d2 is identifiable, so the
//! pendulum reference (16) uses Ξ̂ = (λ1d̂1 + λ2d̂2)/(λ1h1 + λ2h2).

use crate::controller::{ControllerConfig, Fixed, Law, Measurement, Output};
use crate::params::ParamError;
use crate::plant::CoupledTerms;
use crate::real::Real;
use crate::surface::{sliding_law, ChannelErrors};

/// RBF centres along the pendulum angle q, rad.
pub const ANGLE_CENTRES: [f64; 5] = [-1.0, -0.5, 0.0, 0.5, 1.0];
/// RBF centres along the pendulum rate q̇, rad/s.
pub const RATE_CENTRES: [f64; 3] = [-2.0, 0.0, 2.0];
/// RBF width along q (the centre spacing), rad.
pub const ANGLE_WIDTH: f64 = 0.5;
/// RBF width along q̇ (the centre spacing), rad/s.
pub const RATE_WIDTH: f64 = 2.0;
/// Number of basis functions per network.
pub const NODES: usize = ANGLE_CENTRES.len() * RATE_CENTRES.len();

/// The Gaussian RBF basis φ(q, q̇) = exp(−(q − c_q)²/(2σ_q²) − (q̇ − c_q̇)²/(2σ_q̇²)).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Basis;

impl Basis {
    /// φ at (q, q̇). The 2-D Gaussian factors into a product of 1-D ones,
    /// so a grid of 5 × 3 nodes costs 8 exponentials, not 15.
    #[inline]
    pub fn eval<F: Real>(angle: F, rate: F) -> [F; NODES] {
        let half = F::of(0.5);
        let along = |v: F, c: f64, w: f64| {
            let z = (v - F::of(c)) / F::of(w);
            (-half * z * z).exponential()
        };
        let a = ANGLE_CENTRES.map(|c| along(angle, c, ANGLE_WIDTH));
        let r = RATE_CENTRES.map(|c| along(rate, c, RATE_WIDTH));
        let mut phi = [F::zero(); NODES];
        for (i, ai) in a.iter().enumerate() {
            for (j, rj) in r.iter().enumerate() {
                phi[i * RATE_CENTRES.len() + j] = *ai * *rj;
            }
        }
        phi
    }
}

/// The NNSMC controller for both subsystems.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Nnsmc<F> {
    fixed: Fixed<F>,
    law: NnsmcLaw<F>,
    held: Output<F>,
}

#[derive(Clone, Copy, Debug, PartialEq)]
struct NnsmcLaw<F> {
    /// Weights per channel: [shell row (V̂h / Ŵh), pendulum row (V̂g / Ŵg)].
    weights: [[[F; NODES]; 2]; 2],
}

#[inline]
fn dot<F: Real>(a: &[F; NODES], b: &[F; NODES]) -> F {
    a.iter().zip(b).fold(F::zero(), |s, (x, y)| s + *x * *y)
}

impl<F: Real> Nnsmc<F> {
    /// An NNSMC with validated configuration and zero initial weights.
    pub fn new(config: ControllerConfig<F>) -> Result<Self, ParamError> {
        config.validate()?;
        Ok(Self::build(config))
    }

    fn build(config: ControllerConfig<F>) -> Self {
        Self {
            fixed: Fixed::new(config),
            law: NnsmcLaw {
                weights: [[[F::zero(); NODES]; 2]; 2],
            },
            held: Output::default(),
        }
    }
}

impl<F: Real> Law<F> for NnsmcLaw<F> {
    type Fixed = Fixed<F>;

    fn step(&mut self, fixed: &Fixed<F>, m: &Measurement<F>) -> Output<F> {
        let c = &fixed.config;
        let terms = CoupledTerms::with(&fixed.mass, &m.x);
        let mut out = Output::default();
        for ch in 0..2 {
            let (sub, t) = terms.channel(ch);
            let gains = c.gains.channel(ch);
            let o = 4 * ch;
            let phi = Basis::eval(m.x[o + 2], m.x[o + 3]);
            let w = &mut self.weights[ch];
            let d_hat = [dot(&w[0], &phi), dot(&w[1], &phi)];
            let coupling = gains.lambda_shell * t.h1 + gains.lambda_pendulum * t.h2;
            let lumped = gains.lambda_shell * d_hat[0] + gains.lambda_pendulum * d_hat[1];
            // λ1h1 + λ2h2 > 0 for the paper's λ; guard the reference anyway.
            let xi_hat = if coupling.abs() > F::epsilon() {
                lumped / coupling
            } else {
                F::zero()
            };
            let (reference, clamped) = sub.equilibrium_angle(xi_hat);
            let errors = ChannelErrors::of(&m.x, o, c.shell_reference(ch, m.t), reference);
            let law = sliding_law(&gains, &errors, &t, lumped);
            // (31a–d): dŴ/dt = η S φ, over one sample.
            for (row, weights) in w.iter_mut().enumerate() {
                let rate = c.gains.eta[2 * ch + row] * law.surface * c.period;
                for (wi, p) in weights.iter_mut().zip(&phi) {
                    *wi = *wi + rate * *p;
                }
            }
            out.record_sliding(ch, &law, xi_hat, (reference, clamped));
        }
        out
    }

    fn interrupt(&mut self) {}

    fn is_finite(&self) -> bool {
        self.weights.iter().flatten().flatten().all(|w| w.finite())
    }
}

crate::controller::impl_controller!(Nnsmc);
