//! # spherebot-lab
//!
//! Experiments over the run engine (`spherebot-sim`): Monte-Carlo sweeps
//! and their merge, gain tuning, the minimum control rate, the paper's
//! comparisons (sections 4 and 5) and the reports that rank their runs.
//! The engine knows nothing of these; they only drive its runs.
#![deny(missing_docs)]
#![forbid(unsafe_code)]

pub mod comparison;
pub mod control_rate;
pub mod reproduce;
pub mod statistics;
pub mod summary;
pub mod sweep;
pub mod tune;
