//! `spherebot sweep-merge`: the shard folders of one sweep into its files.

use crate::common::{print, Outcome};
use spherebot_lab::sweep::merge;
use spherebot_sim::files::{commit_all, remove_stale_dir, replace_dir, stage_json, OutputDir};
use std::path::PathBuf;

/// The options of the command.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// The shard folders (each written by 'spherebot sweep --shard K/N'), in any order.
    #[arg(value_name = "DIR", required = true)]
    pub shards: Vec<PathBuf>,

    /// Output directory for runs.csv, summary.json and figures/, created if missing.
    #[arg(long, value_name = "DIR")]
    pub out: PathBuf,

    /// Writes runs.csv and summary.json only, no figures/ (a figures/ of an earlier merge there is removed).
    #[arg(long)]
    pub no_figures: bool,
}

/// Runs the command.
pub fn run(args: &Args) -> Outcome {
    let out = OutputDir::lock(&args.out, "spherebot sweep-merge")?;
    let (table, runs) = merge(&args.shards, out.path())?;
    let summary = stage_json(&table.summary(), &out.join("summary.json"))?;
    // The data first: figures that do not fit never cost the merge.
    commit_all(vec![runs, summary])?;
    let figures_dir = out.join("figures");
    let figures = if args.no_figures || table.completed() == 0 {
        remove_stale_dir(&figures_dir);
        ""
    } else {
        replace_dir(&figures_dir, |dir| {
            spherebot_plot::sweep::write_sweep_figures(dir, &crate::common::SweepFigures(&table))
                .map(|_| ())
        })
        .map_err(|e| {
            format!(
                "runs.csv and summary.json are written to {}, the figures not: {e}",
                args.out.display()
            )
        })?;
        ", figures/"
    };
    print(&format!(
        "sweep-merge {}: {} shards, {} runs, {} succeeded, written to {} (runs.csv, summary.json{figures})",
        table.scenario,
        args.shards.len(),
        table.completed(),
        table.succeeded(),
        args.out.display()
    ));
    Ok(())
}
