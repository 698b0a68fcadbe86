//! The robot in 3D: shell, yoke and pendulum as rigid bodies, the shell
//! rolling without slip on a level floor (a nonholonomic contact), the
//! motor and the servo as equal-and-opposite torque pairs about their
//! current joint axes. Kane's equations give a 5×5 symmetric
//! positive-definite system in the generalised speeds (ωx, ωy, ωz, α̇, β̇);
//! fixed-step RK4 integrates the 13 numbers of [`State3d`].
//!
//! With the paper's idealisation ([`Bodies::paper`]) pure fore/aft and pure
//! sideways motions are exactly (5)/(11); everything else is what the
//! decoupled model of section 2.2 leaves out (docs/PLANT3D.md).
//!
//! ```
//! use spherebot_core::RobotParams;
//! use spherebot_sim::plant3d::Plant3d;
//!
//! let plant = Plant3d::paper(&RobotParams::section4());
//! // x1 = 0.1 rad: the section-4 start, rolled sideways, pendulum hanging.
//! let mut s = plant.initial_state(&[0.1, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]).unwrap();
//! let e0 = plant.energy(&s);
//! for _ in 0..1000 {
//!     s = plant.step(&s, 1e-3, [0.0, 0.0], [0.0, 0.0]);
//! }
//! assert!((plant.energy(&s) - e0).abs() < 1e-9);
//! ```

mod bodies;
mod contact;
mod dynamics;
pub mod geometry;
mod observation;
mod state;

pub use bodies::{Bodies, Body, BODIES_LEN};
pub use contact::{Contact, ContactOf, RollingResistance, Spin, SpinOf};
pub use dynamics::{solve_spd, Frames, Kane, Plant3d, SPEEDS};
pub use observation::{Encoders, ImuReading, ShaftAttitude};
pub use state::{State3d, STATE3D_LEN};
