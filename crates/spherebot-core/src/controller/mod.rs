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
//!
//! Two parts: `interface` (what goes in and out of a controller, its
//! configuration and its validation) and `guard` (the [`Law`] a controller
//! implements and [`Guarded`], which makes it safe).

mod guard;
mod interface;

pub use crate::channel::Channel;
pub use guard::{Guarded, Law};
pub(crate) use interface::all_finite;
pub use interface::{
    Controller, ControllerConfig, Diagnostics, Faults, Limits, Measurement, Output, Setpoint,
    ShellErrors, ValidatedConfig, LIMITS,
};
