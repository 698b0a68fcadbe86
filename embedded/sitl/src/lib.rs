//! # spherebot-sitl
//!
//! The spherebot firmware's very ELF image (embedded/firmware), run
//! cycle-exact in simavr (through `simavr-ffi`) and closed in a loop with
//! spherebot's plant: a virtual MPU6050 on the TWI bus, a virtual encoder on
//! INT0/INT1, torques from the timer registers, the telemetry decoded with
//! `spherebot-link`, commands sent through the UART. A dev and CI tool:
//! simavr is GPL-3.0, so this crate is not published.
//!
//! ```no_run
//! use spherebot_sim::scenario::Scenario;
//! let scenario = Scenario::from_file("embedded/sitl/scenarios/switch-on-nano.toml".as_ref()).unwrap();
//! let elf = std::path::Path::new("embedded/target/firmware-nano.elf");
//! let run = spherebot_sitl::bench::run(elf, &scenario, Default::default()).unwrap();
//! println!("x1(20 s) = {}", run.metrics.x1_final);
//! ```
#![deny(missing_docs)]

pub mod actuators;
pub mod bench;
pub mod encoder;
pub mod identity;
pub mod image;
pub mod mpu6050;
pub mod output;
pub mod pty;
pub mod simavr;
