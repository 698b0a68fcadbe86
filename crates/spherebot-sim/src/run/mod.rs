//! The closed loop in time: RK4 steps of the plant, the controller sampled
//! every `control_period` and held in between, rows logged every `output_period`.
//!
//! Three parts: `dispatch` (the controller a scenario asks for,
//! [`AnyController`]), `adapters` (the decoupled and the 3D plant behind
//! the one interface the loop steps) and `closed_loop` (the loop and its
//! entry points, [`simulate`] and its variants).

mod adapters;
mod closed_loop;
mod dispatch;

pub use crate::log::{bad_state, Cause, Divergence, GuidanceRow, Pose, Row, RunLog};
pub use closed_loop::{simulate, simulate_as, simulate_observed, simulate_until};
pub use dispatch::AnyController;
