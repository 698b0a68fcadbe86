//! `spherebot reproduce`: sections 4 and 5, every controller under both gain presets.

use crate::common::{
    check_trajectory_size, diverged_label, preset_used, read_scenario, scenario_from_text, Failure,
    Outcome, ScenarioFile,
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

    /// Shortens (or lengthens) both scenarios' duration, s [default: the scenarios'].
    #[arg(long, value_name = "SECONDS")]
    pub duration: Option<f64>,

    /// Runs both sections on this plant, replacing the scenarios' [plant] kind [default: the scenarios'].
    ///
    /// decoupled: the paper's model; 3d: the multibody plant of docs/PLANT3D.md
    /// (its other [plant] keys and [robot.inertia] as the scenarios give them).
    /// On the 3D plant the summaries gain the path metrics and figures/<preset>/
    /// the top view and the tilt against x1 of every controller.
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
                    s.step,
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
    let pairs = (Preset::ALL.len() * CONTROLLERS.len() + BEYOND_THE_PAPER.len()) as u64;
    check_trajectory_size(&[(section4, pairs), (section5, pairs)], out.path())?;

    let provenance4 = file4.provenance(section4, section4.sensor.seed);
    let md4 = comparison(
        out.path(),
        section4,
        &provenance4,
        &|_| String::new(),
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
