//! # spherebot-core
//!
//! The model and the controllers of a pendulum-driven spherical robot, after
//! *Uncertainty Estimator-based Sliding Mode Control for a Novel Spherical
//! Robot with Cable Transmission Mechanism*. `#![no_std]`, no allocation, no
//! I/O, generic over `f32` and `f64` (see [`Real`]).
//!
//! - [`params`]: robot parameters (section 4 preset) and validation;
//! - [`model`]: one planar subsystem, (5)–(7) and (11)–(13);
//! - [`projection`]: the projection constraint (14);
//! - [`plant`]: the coupled 8-state plant (6) + (12);
//! - [`controller`]: the interface of the controllers [`Uesmc`] (section 3),
//!   [`Nnsmc`] and [`Pid`] (section 4): a [`Measurement`] and a [`Setpoint`]
//!   in, torques out, built once from a [`ValidatedConfig`];
//! - [`kinematics`], [`attitude`], [`state_estimate`]: the eight states from
//!   an IMU on the box, the motor's encoder and the servo's command;
//! - [`guidance`]: path following, the lean and speed setpoints from a
//!   path and the estimated pose (docs/GUIDANCE.md); [`heading`]: the
//!   heading from the box gyro and the position by odometry;
//! - [`hardware`], [`motor_drive`], [`servo_drive`]: the parts, and the
//!   torques turned into a duty cycle and a servo position;
//! - [`startup`], [`predictor`]: the switch-on sequence (calibrate, close
//!   the loop, ramp the setpoints) and the state predicted over the
//!   computation delay.
//!
//! ```
//! use spherebot_core::{Plant, RobotParams};
//!
//! let plant = Plant::new(RobotParams::<f64>::section4());
//! // Pendulum tilted to the equilibrium angle of Ξx = 3.6887 N·m, shell at rest.
//! let sub = spherebot_core::model::Subsystem::new(&plant.params, 0.094);
//! let (zeta, clamped) = sub.equilibrium_angle(3.6887);
//! assert!(!clamped);
//! let x = [0.0, 0.0, zeta, 0.0, 0.0, 0.0, 0.0, 0.0];
//! let xdot = plant.derivative(&x, [3.6887, 0.0], [3.6887, 0.0]);
//! assert!(xdot.iter().all(|v| v.abs() < 1e-12));
//! ```
//!
//! A robot loop: build once from a validated configuration, then update
//! every period with the measurement and the setpoint.
//!
//! ```
//! use spherebot_core::controller::{Controller, ControllerConfig, Measurement, Setpoint};
//! use spherebot_core::{GainSet, Uesmc};
//!
//! let config = ControllerConfig::section4(GainSet::<f32>::CORRECTED, 0.005).validate().unwrap();
//! let mut ctrl = Uesmc::from_validated(config);
//! for k in 0..40 {
//!     let m = Measurement { t: k as f32 * 0.005, x: [0.05, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0] };
//!     let out = ctrl.update(&m, &Setpoint { lean: 0.0, velocity: 0.5 });
//!     assert!(!out.diagnostics.faults.held());
//! }
//! ```
#![no_std]
#![deny(missing_docs)]

pub mod attitude;
pub mod channel;
pub mod controller;
pub mod estimator;
pub mod gains;
pub mod guidance;
pub mod hardware;
pub mod heading;
pub mod kinematics;
pub mod lqi;
pub mod lumped_estimator;
pub mod model;
pub mod motor_drive;
pub mod nnsmc;
pub mod params;
pub mod pid;
pub mod plant;
pub mod predictor;
pub mod projection;
pub mod real;
pub mod servo_drive;
pub mod startup;
pub mod state_estimate;
pub mod surface;
pub mod uesmc;

pub use controller::{
    Channel, Controller, ControllerConfig, Guarded, Law, Measurement, Output, Setpoint,
    ValidatedConfig, LIMITS,
};
pub use gains::{Gain, GainRejected, GainSet, Preset};
pub use lqi::Lqi;
pub use nnsmc::Nnsmc;
pub use params::{ParamError, Problem, RobotParams};
pub use pid::Pid;
pub use plant::{CoupledTerms, Plant, State, STATES};
pub use real::{Lane, Real};
pub use uesmc::Uesmc;
