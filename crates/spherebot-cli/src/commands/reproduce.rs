//! `spherebot reproduce`: sections 4 and 5, every controller under both gain presets.

use crate::common::{
    check_trajectory_size, diverged_label, preset_used, read_scenario, report, scenario_from_text,
    Failure, Outcome, ScenarioFile,
};
use clap::builder::TypedValueParser;
use spherebot_core::Preset;
use spherebot_lab::comparison::compare;
use spherebot_lab::reproduce::{Run, BEYOND_THE_PAPER, CONTROLLERS};
use spherebot_lab::summary::obstacle_headline;
use spherebot_plot::{write_figures, write_section5_figures, Series};
use spherebot_sim::files::{OutputDir, StagedDir};
use spherebot_sim::output::shortest;
use spherebot_sim::plant_spec::PlantKind;
use spherebot_sim::report::Provenance;
use spherebot_sim::scenario::Scenario;
use std::io::Write;
use std::path::PathBuf;

/// The options of the command.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// Output directory, created if missing [default: out/reproduce, out/reproduce-3d on the 3D plant].
    #[arg(long, value_name = "DIR")]
    pub out: Option<PathBuf>,

    /// The base scenario; its [controller] table is replaced by each run's
    /// [default: scenarios/paper-section-4.toml, built into the binary].
    #[arg(long, value_name = "FILE")]
    pub scenario: Option<PathBuf>,

    /// The section-5 experiment (the obstacle), written into DIR/section-5/
    /// [default: scenarios/paper-section-5.toml, built into the binary].
    #[arg(long, value_name = "FILE")]
    pub section5: Option<PathBuf>,

    /// Shortens (or lengthens) every scenario's duration, s [default: the scenarios'].
    #[arg(long, value_name = "SECONDS")]
    pub duration: Option<f64>,

    /// Runs both sections on this plant, replacing the scenarios' [plant] kind [default: the scenarios'].
    ///
    /// decoupled: the paper's model; 3d: the multibody plant of docs/PLANT3D.md
    /// (its other [plant] keys and [robot.inertia] as the scenarios give them).
    /// On the 3D plant the summaries gain the path metrics and figures/<preset>/
    /// the top view and the tilt against x1 of every controller; and the
    /// path-following set (scenarios/guidance-{line,corner,circle}.toml,
    /// built in) runs into DIR/path-following/, its table in summary.md.
    #[arg(long, value_name = "KIND", value_parser = plant_kind())]
    pub plant: Option<PlantKind>,
}

/// `--plant`: one of the names of `PlantKind::ALL`.
fn plant_kind() -> impl TypedValueParser<Value = PlantKind> {
    clap::builder::PossibleValuesParser::new(PlantKind::ALL.map(PlantKind::name)).try_map(|name| {
        PlantKind::ALL
            .into_iter()
            .find(|k| k.name() == name)
            .ok_or_else(|| format!("unknown plant {name:?}"))
    })
}

/// The paper's scenarios, built in: `reproduce` runs from any folder.
const SECTION4: (&str, &str) = (
    "scenarios/paper-section-4.toml",
    include_str!("../../../../scenarios/paper-section-4.toml"),
);
const SECTION5: (&str, &str) = (
    "scenarios/paper-section-5.toml",
    include_str!("../../../../scenarios/paper-section-5.toml"),
);
/// The path-following set of the 3D plant (`spherebot_sim::reproduce::PATHS`), built in.
const PATH_SET: [(&str, &str); 3] = [
    (
        "scenarios/guidance-line.toml",
        include_str!("../../../../scenarios/guidance-line.toml"),
    ),
    (
        "scenarios/guidance-corner.toml",
        include_str!("../../../../scenarios/guidance-corner.toml"),
    ),
    (
        "scenarios/guidance-circle.toml",
        include_str!("../../../../scenarios/guidance-circle.toml"),
    ),
];

/// Runs the command.
pub fn run(args: &Args) -> Outcome {
    let load = |path: &Option<PathBuf>, built_in: (&str, &str)| -> Result<ScenarioFile, Failure> {
        let mut file = match path {
            Some(p) => read_scenario(p)?,
            None => scenario_from_text(built_in.0, built_in.1.to_string())?,
        };
        let s = &mut file.scenario;
        if let Some(d) = args.duration {
            if !(d.is_finite() && d >= s.step) {
                return Err(Failure::Error(format!(
                    "--duration: must be finite and at least the step {} s (got {})",
                    shortest(s.step),
                    shortest(d)
                )));
            }
            s.duration = d;
            s.check_steps()
                .map_err(|e| Failure::Error(format!("--duration: {e}")))?;
        }
        if let Some(kind) = args.plant {
            s.plant.kind = kind;
            if kind == PlantKind::ThreeD {
                s.plant
                    .plant3d(&s.robot)
                    .and_then(|p| p.initial_state(&s.initial).map(|_| ()))
                    .map_err(|e| Failure::Error(format!("--plant 3d: {}: {e}", file.name)))?;
            }
        }
        // Every run replaces [controller] (see --scenario); the rest of the
        // file's keys act on every run, or on none.
        for i in file.scenario.ineffective_keys_in(&file.text) {
            if !i.key.starts_with("controller.") {
                report(&format!("note: {}: {i}", file.name));
            }
        }
        let mut lqi = file.scenario.clone();
        lqi.controller.kind = BEYOND_THE_PAPER[0];
        if let Some((key, why)) = lqi.lqi_design_problem() {
            return Err(Failure::Error(format!(
                "{}: the LQI runs: {key}: {why}",
                file.name
            )));
        }
        Ok(file)
    };
    let file4 = load(&args.scenario, SECTION4)?;
    let file5 = load(&args.section5, SECTION5)?;
    let (section4, section5) = (&file4.scenario, &file5.scenario);
    // The 3D plant's comparison never replaces the paper's.
    let dir = args
        .out
        .clone()
        .unwrap_or_else(|| match section4.plant.kind {
            PlantKind::ThreeD => PathBuf::from("out/reproduce-3d"),
            PlantKind::Decoupled => PathBuf::from("out/reproduce"),
        });
    let out = OutputDir::lock(&dir, "spherebot reproduce")?;
    // On the 3D plant, the path-following set too (its own [plant]).
    let path_files = match section4.plant.kind {
        PlantKind::ThreeD => PATH_SET
            .iter()
            .map(|&built_in| load(&None, built_in))
            .collect::<Result<Vec<_>, _>>()?,
        PlantKind::Decoupled => Vec::new(),
    };
    let pairs = (Preset::ALL.len() * CONTROLLERS.len() + BEYOND_THE_PAPER.len()) as u64;
    let mut sizes = vec![(section4, pairs), (section5, pairs)];
    sizes.extend(path_files.iter().map(|f| (&f.scenario, 1)));
    check_trajectory_size(&sizes, out.path())?;

    let paths_md = if path_files.is_empty() {
        String::new()
    } else {
        path_following(&out.join("path-following"), &path_files)?
    };
    let provenance4 = file4.provenance(section4, section4.sensor.seed);
    let md4 = comparison(
        out.path(),
        section4,
        &provenance4,
        &|_| paths_md.clone(),
        write_figures,
    )?;
    // Fig. 10 zooms on the obstacle, the first pulse.
    let t0 = section5
        .pulses
        .iter()
        .map(|p| p.start)
        .min_by(f64::total_cmp)
        .unwrap_or(0.0);
    let dir5 = out.join("section-5");
    std::fs::create_dir_all(&dir5)
        .map_err(|e| format!("cannot create directory {}: {e}", dir5.display()))?;
    let provenance5 = file5.provenance(section5, section5.sensor.seed);
    let md5 = comparison(
        &dir5,
        section5,
        &provenance5,
        &obstacle_headline,
        |dir, subtitle, series| write_section5_figures(dir, subtitle, t0, series),
    )?;
    let headline = md5.find("\n## Section 5: ").map_or("", |i| &md5[i..]);
    let _ = writeln!(
        std::io::stdout(),
        "{md4}\n{headline}\nwritten to {} (section 5: {})",
        dir.display(),
        dir5.display()
    );
    Ok(())
}

/// Runs the path-following set `files` into `dir` (created): per path
/// `<name>.csv`, `<name>.metrics.json` and figures/<name>/ (the top view of
/// the path with the true and the estimated pose, cross-track against
/// time), all put in place together. Returns the Markdown table.
fn path_following(dir: &std::path::Path, files: &[ScenarioFile]) -> Result<String, Failure> {
    use spherebot_lab::reproduce::{follow_paths, paths_markdown};
    use spherebot_sim::files::{commit_set, stage_json, Staged};
    use spherebot_sim::report::MetricsReport;
    use spherebot_sim::sink::CsvRows;
    std::fs::create_dir_all(dir)
        .map_err(|e| format!("cannot create directory {}: {e}", dir.display()))?;
    let scenarios: Vec<Scenario> = files.iter().map(|f| f.scenario.clone()).collect();
    let mut staged = scenarios
        .iter()
        .map(|s| Staged::create(&dir.join(format!("{}.csv", s.name))))
        .collect::<Result<Vec<_>, String>>()?;
    let names: Vec<String> = staged
        .iter()
        .map(|f| f.path().display().to_string())
        .collect();
    let sinks = staged
        .iter_mut()
        .zip(&scenarios)
        .zip(&names)
        .map(|((f, s), name)| CsvRows::new(f.writer(), s.output_period, name))
        .collect::<Result<Vec<_>, _>>()
        .map_err(|e| e.to_string())?;
    let done = follow_paths(&scenarios, sinks).map_err(|e| e.to_string())?;
    let mut runs = Vec::new();
    for (run, csv) in done {
        csv.finish().map_err(|e| e.to_string())?;
        runs.push(run);
    }
    for (run, file) in runs.iter().zip(files) {
        let provenance = file.provenance(&run.scenario, run.scenario.sensor.seed);
        staged.push(stage_json(
            &MetricsReport::new(provenance, &run.metrics),
            &dir.join(format!("{}.metrics.json", run.name)),
        )?);
    }
    let figures = StagedDir::create(&dir.join("figures"))?;
    for run in &runs {
        let kind = run.scenario.controller.kind;
        let label = match &run.log.diverged {
            Some(d) => diverged_label(kind.label(), d.t),
            None => kind.label().to_string(),
        };
        let series = Series {
            label: &label,
            rows: &run.log.rows,
            has_estimate: false,
            diverged: run.log.diverged.as_ref().map(|d| d.t),
        };
        let subtitle = format!(
            "{}, {} gains, 3D plant",
            run.name,
            run.scenario.controller.gains.name()
        );
        if let Some(g) = &run.scenario.guidance {
            spherebot_plot::write_guidance_figures(
                &figures.temp_path().join(&run.name),
                &subtitle,
                &g.path,
                &[series],
            )?;
        }
    }
    commit_set(staged, vec![figures])?;
    Ok(paths_markdown(&runs))
}

/// Runs `scenario` with every controller under every preset
/// ([`spherebot_lab::comparison::compare`]) into `dir`, draws the figures
/// with `draw` into figures/<preset>/, and puts files and figures in place
/// together. Returns the Markdown summary.
fn comparison(
    dir: &std::path::Path,
    scenario: &Scenario,
    provenance: &Provenance,
    extra: &dyn Fn(&[Run]) -> String,
    draw: impl Fn(&std::path::Path, &str, &[Series]) -> Result<Vec<PathBuf>, String>,
) -> Result<String, Failure> {
    let done = compare(scenario, dir, provenance, extra)?;
    let figures = StagedDir::create(&dir.join("figures"))?;
    for preset in Preset::ALL {
        let runs: Vec<&Run> = done.runs.iter().filter(|r| r.preset == preset).collect();
        // A run that diverged says so, and when, in the legend.
        let labels: Vec<String> = runs
            .iter()
            .map(|r| match &r.log.diverged {
                Some(d) => diverged_label(r.controller.label(), d.t),
                None => r.controller.label().to_string(),
            })
            .collect();
        let series: Vec<Series> = runs
            .iter()
            .zip(&labels)
            .map(|(r, label)| Series {
                label,
                rows: &r.log.rows,
                has_estimate: r.metrics.iae_xi_x_err.is_some(),
                diverged: r.log.diverged.as_ref().map(|d| d.t),
            })
            .collect();
        let fig_dir = figures.temp_path().join(preset.name());
        std::fs::create_dir_all(&fig_dir)
            .map_err(|e| format!("cannot create directory {}: {e}", fig_dir.display()))?;
        // PID and LQI read none of the preset's gains: the title says whose they are.
        let users: Vec<&str> = runs
            .iter()
            .filter(|r| preset_used(r.controller))
            .map(|r| r.controller.label())
            .collect();
        let subtitle = if users.len() == runs.len() {
            format!("{} gains", preset.name())
        } else {
            format!("{} gains for {}", preset.name(), users.join(", "))
        };
        draw(&fig_dir, &subtitle, &series)?;
        // 3D runs: the paths and the tilts too (the heading every 0.5 s).
        if series
            .iter()
            .any(|s| s.rows.iter().any(|r| r.pose.is_some()))
        {
            spherebot_plot::write_path_figures(
                &fig_dir,
                &format!("{subtitle}, 3D plant"),
                0.5,
                &series,
            )?;
        }
    }
    let markdown = done.markdown.clone();
    done.commit(vec![figures])?;
    Ok(markdown)
}
