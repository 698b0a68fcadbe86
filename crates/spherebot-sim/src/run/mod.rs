//! The closed loop in time: RK4 steps of the plant, the controller sampled
//! every `control_period` and held in between, rows logged every `output_period`.
//!
//! Four parts: `dispatch` (the controller a scenario asks for,
//! [`AnyController`]), `adapters` (the decoupled and the 3D plant behind
//! the one interface the loop steps, [`RunPlant`]), `closed_loop` (the
//! loop and its entry points, [`simulate`] and its variants) and `image`
//! (the same loop with a firmware image on an emulator in the
//! controller's place, [`simulate_image`]: the SITLs of embedded/).

mod adapters;
mod closed_loop;
mod dispatch;
mod identity;
mod image;

pub use crate::log::{bad_state, Cause, Divergence, GuidanceRow, Pose, Row, RunLog};
pub use adapters::{decoupled_for, plant_for, three_d_for, Decoupled, RunPlant, ThreeD};
pub use closed_loop::{simulate, simulate_as, simulate_observed, simulate_until};
pub use dispatch::AnyController;
pub use identity::{Identity, SYMBOL as IDENTITY_SYMBOL};
pub use image::{simulate_image, Columns, Drive, Image, Probe};
