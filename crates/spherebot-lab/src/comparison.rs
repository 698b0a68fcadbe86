//! The comparison pipeline of `reproduce`: every pair of
//! [`crate::reproduce`] run into a folder, its CSVs streamed, its metrics,
//! `summary.json` and `summary.md` ([`crate::summary`]) staged and put in
//! place together.

use crate::reproduce::{pair, pairs, run_pair, Run};
use crate::summary::{summary_markdown, ComparisonSummary};
use rayon::prelude::*;
use spherebot_sim::files::{stage_json, Staged};
use spherebot_sim::scenario::Scenario;
use spherebot_sim::sink::CsvRows;
use std::path::Path;

/// A comparison whose files are written but not yet in place.
pub struct Comparison {
    /// `summary.md` as written.
    pub markdown: String,
    /// The runs (rows thinned to [`spherebot_sim::sink::KeptRows::FIGURE_LIMIT`] for figures).
    pub runs: Vec<Run>,
    /// The files, complete under their temporary names.
    pub files: Vec<Staged>,
}

impl Comparison {
    /// Puts the files in place, together with `dirs` (e.g. the figures).
    pub fn commit(self, dirs: Vec<spherebot_sim::files::StagedDir>) -> Result<(), String> {
        spherebot_sim::files::commit_set(self.files, dirs)
    }
}

/// The comparison pipeline: [`crate::reproduce::reproduce`], writing into `dir` (which must
/// exist) `<controller>-<preset>.csv` (streamed as each run goes) and
/// `<controller>-<preset>.metrics.json` per run (with `provenance`),
/// `summary.json` and `summary.md` (the tables, then `extra` of the runs).
/// The files stay under temporary names until [`Comparison::commit`], so
/// all of them are replaced at once (an error leaves the previous ones).
pub fn compare(
    base: &Scenario,
    dir: &Path,
    provenance: &spherebot_sim::report::Provenance,
    extra: &dyn Fn(&[Run]) -> String,
) -> Result<Comparison, String> {
    let done: Vec<(Run, Staged)> = pairs()
        .par_iter()
        .map(|&(preset, controller)| {
            let stem = format!("{}-{}", controller.name(), preset.name());
            let path = dir.join(format!("{stem}.csv"));
            let mut staged = Staged::create(&path)?;
            let name = path.display().to_string();
            let mut csv = CsvRows::new(staged.writer(), base.output_period, &name)
                .map_err(|e| e.to_string())?;
            let run = run_pair(base, preset, controller, &mut csv).map_err(|e| e.to_string())?;
            csv.finish().map_err(|e| e.to_string())?;
            Ok((run, staged))
        })
        .collect::<Result<_, String>>()?;
    let (runs, mut files): (Vec<Run>, Vec<Staged>) = done.into_iter().unzip();
    for r in &runs {
        let s = pair(base, r.preset, r.controller);
        let report = spherebot_sim::report::MetricsReport::new(provenance.for_run(&s), &r.metrics);
        files.push(stage_json(
            &report,
            &dir.join(format!("{}.metrics.json", r.stem())),
        )?);
    }
    let summary = ComparisonSummary {
        provenance: Some(provenance.clone()),
        ..ComparisonSummary::new(&base.name, &runs)
    };
    files.push(stage_json(&summary, &dir.join("summary.json"))?);
    let markdown = summary_markdown(&base.name, &runs) + &extra(&runs);
    let path = dir.join("summary.md");
    let mut md = Staged::create(&path)?;
    std::io::Write::write_all(md.writer(), markdown.as_bytes())
        .map_err(|e| format!("cannot write {}: {e}", path.display()))?;
    files.push(md);
    Ok(Comparison {
        markdown,
        runs,
        files,
    })
}
