//! The floor: rolling without slip, the spin about the vertical, and the
//! torques the paper lumps into Ξx and Ξy.

use super::geometry::{cross, norm, scale, splat, Vec3, UP};
use spherebot_core::Lane;

/// What the contact allows about the vertical.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub enum Spin {
    /// A ball on a hard floor: a point contact exerts no twisting torque, ωz is free.
    #[default]
    Free,
    /// Twist friction large enough to hold ωz = 0 (a soft floor, a wide patch).
    None,
    /// Torsional Coulomb friction of the contact patch: the couple
    /// −torque·ωz/max(|ωz|, rate) about the vertical (viscous below `rate`
    /// so that it does not chatter). `torque` = 0 is `Free` exactly; a
    /// large one holds ωz near 0 as `None` does.
    Coulomb {
        /// The sliding twist torque, N·m (≥ 0; for a Hertz contact of
        /// radius a under the load N, (3π/16)·μ·N·a).
        torque: f64,
        /// The regularising rate, rad/s (> 0).
        rate: f64,
    },
}

impl Spin {
    /// The default sliding twist torque, N·m: (3π/16)·μ·N·a (Johnson,
    /// *Contact Mechanics*, 1985, §7.3: a Hertz contact twisted in full
    /// slip) with μ = 0.5, N = (Ms + mp)·g = 108 N of the section-4 robot
    /// and the Hertz radius a = (3NR/4E*)^(1/3) = 2.0 mm of a 0.175 m
    /// acrylic shell (E = 3 GPa, ν = 0.35) on a floor as stiff: 0.065.
    /// Real floors differ: carpet gives more, a polished stone less.
    pub const DEFAULT_FRICTION: f64 = 0.065;

    /// The couple about the vertical at spin rate `wz`, N·m.
    pub fn couple(&self, wz: f64) -> f64 {
        self.numbers().couple(wz)
    }

    /// The spin law as numbers and masks (for [`ContactOf`]).
    fn numbers(&self) -> SpinOf<f64> {
        match *self {
            Spin::Coulomb { torque, rate } => SpinOf {
                held: false,
                coulomb: true,
                torque,
                rate,
            },
            Spin::None => SpinOf {
                held: true,
                coulomb: false,
                torque: 0.0,
                rate: 1.0,
            },
            Spin::Free => SpinOf {
                held: false,
                coulomb: false,
                torque: 0.0,
                rate: 1.0,
            },
        }
    }
}

/// How the rolling resistance Ξy acts on the shell.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum RollingResistance {
    /// Physical: a couple of size Ξy opposing the horizontal rolling rate
    /// ω_h = (ωx, ωy), −Ξy·ω_h / max(|ω_h|, rate). Below `rate` (rad/s) it
    /// is viscous, so it never chatters at rest; above it, rolling forward
    /// along +x, it is the paper's generalised force −Ξy on θ exactly.
    Opposing {
        /// The regularising rate, rad/s (> 0).
        rate: f64,
    },
    /// The decoupled model's Ξy as it stands in (11): a constant couple
    /// −Ξy about the horizontal projection of the shaft, whatever the motion.
    AlongShaft,
}

impl Default for RollingResistance {
    fn default() -> Self {
        RollingResistance::Opposing { rate: 0.05 }
    }
}

/// The contact and the disturbance couples on the shell.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Contact {
    /// Spin about the vertical.
    pub spin: Spin,
    /// The form of Ξy.
    pub rolling_resistance: RollingResistance,
}

impl Contact {
    /// Rejects a non-positive regularising rate, naming the key.
    pub fn validate(&self) -> Result<(), String> {
        if let Spin::Coulomb { torque, rate } = self.spin {
            if !(torque.is_finite() && torque >= 0.0) {
                return Err("`spin_friction` must be finite and not negative".into());
            }
            if !(rate.is_finite() && rate > 0.0) {
                return Err("`spin_friction_rate` must be positive".into());
            }
        }
        if let RollingResistance::Opposing { rate } = self.rolling_resistance {
            if !(rate.is_finite() && rate > 0.0) {
                return Err("`rolling_resistance_rate` must be positive".into());
            }
        }
        Ok(())
    }

    /// The contact as numbers and masks, for the equations generic over
    /// [`Lane`].
    pub fn numbers(&self) -> ContactOf<f64> {
        let (opposing, resistance_rate) = match self.rolling_resistance {
            RollingResistance::Opposing { rate } => (true, rate),
            RollingResistance::AlongShaft => (false, 1.0),
        };
        ContactOf {
            spin: self.spin.numbers(),
            opposing,
            resistance_rate,
        }
    }

    /// The couple on the shell (world frame) from Ξ = (Ξx, Ξy) and the
    /// spin friction, N·m.
    ///
    /// Ξx, the eccentric torque of (5), acts about the heading h = ŝ_h × ẑ
    /// (ŝ_h the horizontal unit projection of the shaft): with the shaft
    /// along ŷ, h = x̂, so the generalised force on φ (about −x̂) is −Ξx as in
    /// (5). A physical eccentricity is the shell's centre-of-mass offset
    /// instead (see [`super::Bodies`]).
    pub fn disturbance_couple(&self, shaft: Vec3, omega: Vec3, disturbance: [f64; 2]) -> Vec3 {
        self.numbers().disturbance_couple(shaft, omega, disturbance)
    }
}

/// [`Spin`] as numbers and masks: `held` for [`Spin::None`], `coulomb`
/// for [`Spin::Coulomb`] with its `torque` and `rate` (neither: free).
#[derive(Clone, Copy)]
pub struct SpinOf<T: Lane> {
    /// ωz held at zero.
    pub held: T::Mask,
    /// Torsional Coulomb friction.
    pub coulomb: T::Mask,
    /// Its sliding twist torque, N·m.
    pub torque: T,
    /// Its regularising rate, rad/s.
    pub rate: T,
}

/// A [`Contact`] as numbers and masks: for one robot (`f64`, the masks
/// `bool`, every choice an `if` as in [`Contact`]'s own methods) or for the
/// batch engine's lanes (each lane its own floor).
#[derive(Clone, Copy)]
pub struct ContactOf<T: Lane> {
    /// The spin law.
    pub spin: SpinOf<T>,
    /// Ξy of the form [`RollingResistance::Opposing`] (else along the shaft).
    pub opposing: T::Mask,
    /// Its regularising rate, rad/s.
    pub resistance_rate: T,
}

impl<T: Lane> SpinOf<T> {
    /// [`Spin::couple`].
    #[inline(always)]
    pub fn couple(&self, wz: T) -> T {
        T::choose(
            self.coulomb,
            || -self.torque * wz / wz.abs_each().max_each(self.rate),
            || T::splat(0.0),
        )
    }
}

impl<T: Lane> ContactOf<T> {
    /// [`Contact::disturbance_couple`].
    #[inline(always)]
    pub fn disturbance_couple(
        &self,
        shaft: Vec3<T>,
        omega: Vec3<T>,
        disturbance: [T; 2],
    ) -> Vec3<T> {
        let zero = T::splat(0.0);
        let sh = [shaft[0], shaft[1], zero];
        let n = norm(sh);
        // A vertical shaft has no horizontal direction: no heading, no couple.
        let inverse = T::splat(1.0) / n;
        let horizontal = n.gt_mask(zero);
        let sh: Vec3<T> =
            core::array::from_fn(|i| T::choose(horizontal, || inverse * sh[i], || zero));
        let eccentric = scale(disturbance[0], cross(sh, splat(UP)));
        let wh = [omega[0], omega[1], zero];
        let resistance: Vec3<T> = core::array::from_fn(|i| {
            T::choose(
                self.opposing,
                || (-disturbance[1] / norm(wh).max_each(self.resistance_rate)) * wh[i],
                || -disturbance[1] * sh[i],
            )
        });
        [
            eccentric[0] + resistance[0],
            eccentric[1] + resistance[1],
            eccentric[2] + resistance[2] + self.spin.couple(omega[2]),
        ]
    }
}
