//! What every command shares: how a command fails, one-line reporting, the
//! `--controller` / `--gains` value parsers and loading a scenario or a
//! sweep with them.

use clap::builder::{PossibleValuesParser, TypedValueParser};
use spherebot_core::Preset;
use spherebot_lab::sweep::Sweep;
use spherebot_sim::disturbance::Schedule;
use spherebot_sim::files::{read_text_at_most, INPUT_LIMIT};
use spherebot_sim::report::Provenance;
use spherebot_sim::scenario::{ControllerKind, Ineffective, Scenario};
use std::io::Write;
use std::path::Path;
use std::sync::atomic::{AtomicBool, AtomicU32, Ordering};

/// How a command ended, other than success.
pub enum Failure {
    /// One line for `error: ...`; exit code 1.
    Error(String),
    /// The run diverged (already reported); exit code 2.
    Diverged,
    /// The controller held its output at every sample (already reported,
    /// files written): the run was open loop; exit code 3.
    Held,
    /// Ctrl-C cut the command short (already reported, files consistent); exit code 130.
    Interrupted,
}

impl From<String> for Failure {
    fn from(message: String) -> Self {
        Failure::Error(message)
    }
}

/// A run that could not be done is an error (exit 1), never a divergence.
pub fn run_error(e: spherebot_sim::error::RunError) -> Failure {
    Failure::Error(e.to_string())
}

/// What a command returns.
pub type Outcome = Result<(), Failure>;

/// `--controller`: one of the names of `ControllerKind::ALL`.
pub fn controller_kind() -> impl TypedValueParser<Value = ControllerKind> {
    PossibleValuesParser::new(ControllerKind::ALL.map(ControllerKind::name)).try_map(|name| {
        ControllerKind::from_name(&name).ok_or_else(|| format!("unknown controller {name:?}"))
    })
}

/// `--gains`: one of the names of `Preset::ALL`.
pub fn gain_preset() -> impl TypedValueParser<Value = Preset> {
    PossibleValuesParser::new(Preset::ALL.map(Preset::name)).try_map(|name| {
        Preset::from_name(&name).ok_or_else(|| format!("unknown gain preset {name:?}"))
    })
}

/// Reads a sweep file and fixes `--controller` / `--gains` in every run;
/// an error names the option and the file.
pub fn load_sweep(
    path: &Path,
    controller: Option<ControllerKind>,
    gains: Option<Preset>,
) -> Result<Sweep, Failure> {
    let mut sweep = Sweep::from_file(path).map_err(Failure::Error)?;
    let file = path.display();
    if let Some(kind) = controller {
        sweep = sweep
            .with_fixed("controller.kind", kind.name())
            .map_err(|e| Failure::Error(format!("--controller with {file}: {e}")))?;
    }
    if let Some(preset) = gains {
        sweep = sweep
            .with_fixed("controller.gains", preset.name())
            .map_err(|e| Failure::Error(format!("--gains with {file}: {e}")))?;
    }
    for i in sweep.ineffective() {
        report(&format!(
            "note: {}: {}",
            path.display(),
            note_text(&i, gains)
        ));
    }
    Ok(sweep)
}

/// A scenario file as read once: the bytes that run (hashed into the
/// provenance) and the scenario they give.
pub struct ScenarioFile {
    /// The scenario, with any `--controller` / `--gains` applied.
    pub scenario: Scenario,
    /// The file's text.
    pub text: String,
    /// The file's name in messages.
    pub name: String,
}

impl ScenarioFile {
    /// The provenance of a run of this file with `seed`: the hash of the
    /// text that was run, not of the file as it is now.
    pub fn provenance(&self, scenario: &Scenario, seed: u64) -> Provenance {
        Provenance::new(scenario, Some(self.text.as_bytes()), seed)
    }
}

/// Parses the scenario `text` of the file `name`; a `[sweep]` table in it
/// is ignored, with a note on stderr.
pub fn scenario_from_text(name: &str, text: String) -> Result<ScenarioFile, Failure> {
    let scenario = Scenario::from_file_text(Path::new(name), &text)
        .map_err(|e| Failure::Error(e.to_string()))?;
    if Scenario::sweep_table_ignored(&text) {
        report(&format!(
            "note: {name}: the [sweep] table is ignored (one run of the scenario without it; 'spherebot sweep' runs the sweep)"
        ));
    }
    Ok(ScenarioFile {
        scenario,
        text,
        name: name.to_string(),
    })
}

/// Reads a scenario file once (at most [`INPUT_LIMIT`] bytes); a `[sweep]`
/// table in it is ignored, with a note on stderr.
pub fn read_scenario(path: &Path) -> Result<ScenarioFile, Failure> {
    let name = path.display().to_string();
    let text =
        read_text_at_most(path, INPUT_LIMIT).map_err(|e| Failure::Error(format!("{name}: {e}")))?;
    scenario_from_text(&name, text)
}

/// Reads a scenario, applies `--controller` and `--gains`, and names on
/// stderr every key that has no effect on the run.
pub fn load_scenario(
    path: &Path,
    controller: Option<ControllerKind>,
    gains: Option<Preset>,
) -> Result<ScenarioFile, Failure> {
    let mut file = read_scenario(path)?;
    let scenario = &mut file.scenario;
    if let Some(kind) = controller {
        scenario.controller.kind = kind;
        // The file's checks ran for its own controller.
        if let Some((key, why)) = scenario.lqi_design_problem() {
            return Err(Failure::Error(format!(
                "{}: --controller {}: {key}: {why}",
                file.name,
                kind.name()
            )));
        }
    }
    if let Some(preset) = gains {
        scenario.controller.gains = preset;
    }
    let scheduled = scenario
        .controller
        .open_loop
        .iter()
        .any(|s| *s != Schedule::constant(0.0));
    if scheduled && scenario.controller.kind != ControllerKind::OpenLoop {
        report(&format!(
            "note: {}: controller.torque_x / torque_y are ignored (they drive only kind = \"open-loop\"; this run's controller is {})",
            path.display(),
            scenario.controller.kind.name()
        ));
    }
    for i in scenario.ineffective_keys_in(&file.text) {
        report(&format!("note: {}: {}", file.name, note_text(&i, gains)));
    }
    Ok(file)
}

/// A key with no effect in words; a preset that `--gains` set is named as
/// the option, not as a key of the file.
fn note_text(i: &Ineffective, gains: Option<Preset>) -> String {
    match gains {
        Some(p) if i.key == "controller.gains" => format!("--gains {}: {}", p.name(), i.reason),
        _ => i.to_string(),
    }
}

/// Whether `kind`'s runs differ between gain presets (figure titles name
/// the preset only for those).
pub fn preset_used(kind: ControllerKind) -> bool {
    kind.reads_preset()
}

/// A legend entry for a run that diverged at `t` s: `UESMC (diverged at 1.08 s)`.
pub fn diverged_label(label: &str, t: f64) -> String {
    format!("{label} (diverged at {t:.3} s)")
}

/// Writes one line to stderr (a closed stderr is ignored, never a panic).
pub fn report(line: &str) {
    let _ = writeln!(std::io::stderr(), "{line}");
}

/// Writes a line to stdout; a closed stdout (e.g. `| head -0`) is not worth
/// failing a command for.
pub fn print(line: &str) {
    let _ = writeln!(std::io::stdout(), "{line}");
}

/// Ctrl-C removes the hidden temporary files being written (the previous
/// complete files stay) and quits with exit code 130, instead of leaving
/// them until the next run in that folder. For the commands without a
/// Ctrl-C of their own (`sweep` and `telemetry` write what finished).
/// SIGTERM (what `kill` and Slurm send) and SIGHUP (a closed terminal) do
/// the same: ctrlc's `termination` feature sends the three to one handler.
pub fn abandon_on_ctrl_c() {
    let handler = ctrlc::set_handler(|| {
        report("interrupted (Ctrl-C, SIGTERM or SIGHUP): quitting; the files being written are removed, the previous ones kept");
        spherebot_sim::files::abandon();
        std::process::exit(130);
    });
    if let Err(e) = handler {
        report(&spherebot_sim::error::one_line(&format!(
            "warning: Ctrl-C will leave the files being written: {e}"
        )));
    }
}

/// Ctrl-C for a command that writes what finished (`sweep`, `tune`): the
/// first press sets `stop` and says `on_stop` (the command ends its work and
/// writes the `finished` items); the second removes the files being written (the
/// previous complete ones stay) and quits with exit code 130. SIGTERM and
/// SIGHUP count as presses too (ctrlc's `termination` feature): a Slurm job
/// at its time limit writes what finished.
pub fn stop_on_ctrl_c(
    command: &'static str,
    on_stop: &'static str,
    finished: &'static str,
    stop: &'static AtomicBool,
) {
    static PRESSES: AtomicU32 = AtomicU32::new(0);
    let handler = ctrlc::set_handler(move || {
        if PRESSES.fetch_add(1, Ordering::SeqCst) == 0 {
            stop.store(true, Ordering::SeqCst);
            report(&format!(
                "{command}: Ctrl-C: {on_stop} (Ctrl-C again quits without writing)"
            ));
        } else {
            report(&format!(
                "{command}: Ctrl-C again: quitting without writing"
            ));
            spherebot_sim::files::abandon();
            std::process::exit(130);
        }
    });
    if let Err(e) = handler {
        report(&spherebot_sim::error::one_line(&format!(
            "{command}: warning: Ctrl-C will not keep the finished {finished}: {e}"
        )));
    }
}

/// Trajectories above this size are announced before the run.
const ANNOUNCED_BYTES: u64 = 100_000_000;

/// Says the size the trajectories of a command will take (rows × bytes per
/// row, `copies` CSVs of each scenario) before writing them when it is big,
/// and refuses what the free space of `dir` cannot hold.
pub fn check_trajectory_size(runs: &[(&Scenario, u64)], dir: &Path) -> Result<(), Failure> {
    use spherebot_sim::plant_spec::PlantKind;
    let (mut rows, mut bytes) = (0u64, 0u64);
    for (s, copies) in runs {
        let steps = (s.duration / s.step).round() as u64;
        let every = (s.output_period / s.step).round().max(1.0) as u64;
        let r = steps / every + 1;
        let with_pose = s.plant.kind == PlantKind::ThreeD;
        let b = spherebot_sim::output::trajectory_bytes(r, with_pose);
        rows = rows.saturating_add(r.saturating_mul(*copies));
        bytes = bytes.saturating_add(b.saturating_mul(*copies));
    }
    let files = runs.iter().map(|(_, n)| n).sum::<u64>();
    let what = if files == 1 {
        "trajectory.csv".to_string()
    } else {
        format!("{files} trajectory CSVs")
    };
    let size = format!(
        "{what}: {rows} rows × {} B = about {}",
        bytes / (rows + files).max(1),
        spherebot_sim::files::size_text(bytes)
    );
    spherebot_sim::files::check_free_space(dir, bytes, &size)
        .map_err(|e| Failure::Error(format!("{e}: shorten duration or raise output_period")))?;
    if bytes >= ANNOUNCED_BYTES {
        report(&format!("note: {size}"));
    }
    Ok(())
}

/// A sweep's table as the plot's sweep figures read it (spherebot-plot
/// depends on the engine alone, not on the lab's types).
pub struct SweepFigures<'a>(pub &'a spherebot_lab::sweep::SweepTable);

impl spherebot_plot::sweep::SweepSource for SweepFigures<'_> {
    fn scenario(&self) -> &str {
        &self.0.scenario
    }
    fn controller(&self) -> &str {
        &self.0.provenance.controller
    }
    fn preset(&self) -> &str {
        &self.0.provenance.preset
    }
    fn requested(&self) -> u64 {
        self.0.requested
    }
    fn success(&self) -> &[bool] {
        self.0.success()
    }
    fn keys(&self) -> &[String] {
        &self.0.keys
    }
    fn distribution(&self, column: usize) -> &str {
        &self.0.distributions[column]
    }
    fn metric_values(&self, name: &str) -> Vec<Option<f64>> {
        self.0.metric_values(name)
    }
    fn key_values(&self, column: usize) -> Vec<Option<f64>> {
        self.0.key_values(column)
    }
}
