//! Figures of spherebot runs, after Figs. 6–9 of the UESMC paper (section 4),
//! written as PNG and SVG.
//!
//! [`write_figures`] draws, for any number of runs (one per controller):
//!
//! | file stem | panels |
//! | --- | --- |
//! | `fig6_shell_tracking` | (a) x1 with x1d = 0, (b) x6 with x6d = θ̇d |
//! | `fig7_balance_pendulum` | (a) x3 with each run's x3d and the true-Ξ reference, (b) x3 − x3d |
//! | `fig8_velocity_pendulum` | (a) x7 with each run's x7d and the true-Ξ reference, (b) x7 − x7d |
//! | `fig9_estimates` | (a) Ξ̂x and Ξx, (b) Ξ̂y and Ξy |
//! | `torques` | (a) τx, (b) τy |
//!
//! [`write_section5_figures`] draws Figs. 10–11 of section 5,
//! [`write_path_figures`] the path of a 3D run, [`guidance`] the path
//! following of a guided one (the path, the true and the estimated pose;
//! cross-track against time), [`sweep`] a sweep's
//! histograms and scatter plots, [`tune`] the tuner's convergence.
//!
//! Text is drawn with DejaVu Sans, embedded in the library
//! (`fonts/DejaVuSans.ttf`, licence in `fonts/LICENSE`), so no system font
//! is needed or read. The crate depends on the engine (spherebot-sim)
//! alone: a sweep's and a tuning's figures read plain columns
//! ([`sweep::SweepSource`], [`tune::Evaluation`]) that the caller (the CLI)
//! fills from the lab's tables. Non-finite samples, and samples beyond ±1e12, are
//! skipped (the line is broken there); axis ranges come from the data; a
//! panel with nothing to draw says so.
//!
//! The crate is layered by concept: `figure` (the model: what a figure
//! shows, no drawing), `paper`, [`sweep`] and [`tune`] (which figures there
//! are, built as models from rows and tables), `axes` (ranges, ticks),
//! `render` (plotters' bitmap and SVG backends, one code path) and `font`.
//!
//! ```
//! use spherebot_plot::{write_figures, Series, STEMS};
//! use spherebot_sim::run::Row;
//!
//! let rows: Vec<Row> = (0..=100).map(|i| Row::zero(0.01 * i as f64)).collect();
//! let dir = std::env::temp_dir().join(format!("spherebot-plot-doc-{}", std::process::id()));
//! let runs = [Series { label: "UESMC", rows: &rows, has_estimate: true, diverged: None }];
//! let written = write_figures(&dir, "paper gains", &runs)?;
//! assert_eq!(written.len(), 2 * STEMS.len());
//! assert!(written[0].ends_with("fig6_shell_tracking.png"));
//! # std::fs::remove_dir_all(&dir).ok();
//! # Ok::<(), String>(())
//! ```
#![forbid(unsafe_code)]

mod axes;
mod figure;
mod font;
pub mod guidance;
mod paper;
mod render;
pub mod sweep;
pub mod tune;

pub use figure::Series;
pub use guidance::{write_guidance_figures, GUIDANCE_STEMS};
pub use paper::{
    write_figures, write_path_figures, write_section5_figures, PATH_STEMS, SECTION5_STEMS, STEMS,
};
pub use render::SIZE;
