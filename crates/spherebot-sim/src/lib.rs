//! # spherebot-sim
//!
//! The simulator over `spherebot-core`: fixed-step RK4 of the plant with the
//! controller sampled and held, scenarios from TOML files, logs and output.
#![deny(missing_docs)]
#![forbid(unsafe_code)]

pub mod actuator;
pub mod batch;
pub mod dc_motor;
pub mod disturbance;
pub mod error;
pub mod files;
pub mod guidance;
pub mod imu;
pub mod integrator;
pub mod log;
pub mod lqi_design;
pub mod mcap_log;
pub mod metrics;
pub mod onboard;
pub mod output;
pub mod plant3d;
pub mod plant_spec;
pub mod report;
pub mod rest;
pub mod rng;
pub mod run;
pub mod runner;
pub mod scenario;
pub mod sensor;
pub mod servo;
pub mod sink;
pub mod telemetry;
pub mod trajectory;
