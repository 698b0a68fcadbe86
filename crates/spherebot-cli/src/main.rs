//! `spherebot`: runs scenarios of the pendulum-driven spherical robot.
//!
//! The CLI reads files, calls `spherebot-sim` and writes results; it never
//! computes physics. Every error is one line `error: ...` on stderr with exit
//! code 1; a run that diverged still writes its CSV and exits with code 2.

// The doc comments below are clap's help text, where [sensor] means a TOML table.
#![allow(rustdoc::broken_intra_doc_links, rustdoc::invalid_html_tags)]
#![forbid(unsafe_code)]

mod commands;
mod common;
mod progress;

use clap::error::ErrorKind;
use clap::{Parser, Subcommand};
use common::{report, Failure, Outcome};
use spherebot_sim::output::one_line;
use std::process::ExitCode;

/// Simulates the pendulum-driven spherical robot of the UESMC paper.
///
/// "Uncertainty Estimator-based Sliding Mode Control for a Novel Spherical
/// Robot with Cable Transmission Mechanism": the robot model of section 2,
/// the UESMC controller of section 3 and the NNSMC and PID baselines of
/// section 4, run from scenario files (see scenarios/).
#[derive(Parser, Debug)]
#[command(name = "spherebot", version)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand, Debug)]
enum Command {
    /// Runs one scenario and writes DIR/trajectory.csv.
    ///
    /// One CSV row every output_period s: t, x1..x8, tau_x, tau_y, xi_x,
    /// xi_y, xi_hat_x, xi_hat_y, x3d, x7d, at full f64 precision. Prints one
    /// summary line (and one for the on-board chain when [hardware] or
    /// [estimation] is on). Exit code 0 on success, 2 if the simulation diverged (the
    /// CSV is still written up to that point, the reason goes to stderr), 3 if
    /// the controller held its output at every sample (nothing was
    /// controlled; the files are written), 1 on any error (one line
    /// "error: ..." on stderr).
    Simulate(commands::simulate::Args),
    /// Reproduces sections 4 and 5: UESMC, NNSMC and PID under every gain preset, and LQI.
    ///
    /// Runs the scenario (default scenarios/paper-section-4.toml, built into
    /// the binary) with each controller and each preset (paper, corrected,
    /// and robust with LQI beside it) on all cores, and writes
    /// into DIR: <controller>-<preset>.csv and <controller>-<preset>.metrics.json
    /// per run; summary.md and summary.json (the metrics side by side);
    /// figures/<preset>/{fig6_shell_tracking, fig7_balance_pendulum,
    /// fig8_velocity_pendulum, fig9_estimates, torques}.{png,svg}. Then the
    /// same for the section-5 experiment (default scenarios/paper-section-5.toml,
    /// built in, the robot passing a rod) into DIR/section-5/, with Figs. 10 and 11 and
    /// the largest inclination at the obstacle beside the paper's. Prints the
    /// summary. Exit code 0, or 1 on any error (one line on stderr); a run
    /// that diverges is reported in its metrics, not as an error.
    Reproduce(commands::reproduce::Args),
    /// Monte-Carlo sweep: many runs of a scenario with keys drawn from its [sweep] table.
    ///
    /// The scenario file has a [sweep] table of distributions over dotted
    /// scenario keys, quoted so that they stay flat, e.g.
    /// "robot.shell_mass" = { uniform = [2.4, 3.6] },
    /// "initial.x1" = { normal = [0.1, 0.02] } (mean, std),
    /// "reference.velocity" = { choice = [0.3, 0.5, 0.7] },
    /// "sensor.seed" = { integer = [0, 1000000] } (both ends included); see
    /// scenarios/sweep-example.toml. Run i draws from a generator seeded by
    /// (--seed, i), so it is reproducible whatever the threads. The runs go on
    /// all cores, with a progress bar on a terminal (plain lines every 10 %
    /// otherwise), and write into DIR: runs.csv (one row per run: run, seed,
    /// each swept key, success, reason, every metric), summary.json
    /// (success rate; p5, p50, p95, mean, min, max, count of every metric
    /// and swept key) and figures/ (histograms of key metrics, each swept key
    /// against iae_x1 or the metric of --scatter; PNG and SVG). A run that diverges, faults or panics is
    /// a failed row, not an error. Ctrl-C skips the runs not yet started and
    /// writes what finished ("interrupted": true in summary.json), exit code
    /// 130; a second Ctrl-C quits at once. Exit code 0 when every run was
    /// done (whatever their success), 1 on any error (one line on stderr,
    /// before any run for a bad [sweep] table).
    Sweep(commands::sweep::Args),
    /// Finds the lowest control rate at which a controller still meets the bounds.
    ///
    /// Bisects the control period over whole multiples of the scenario's step
    /// (up to --max-period) for the longest one whose run keeps
    /// |x1(end)| ≤ 5e-3 rad and |x6 − θ̇d| ≤ 0.5 rad/s for t ≥ 6 s without
    /// diverging (the section-4 bounds of docs/ROBUSTNESS.md), and prints every period
    /// tried. Assumes a controller that works at a period works at every
    /// shorter one. Exit code 0 (also when no period passes), 1 on any error.
    MinRate(commands::min_rate::Args),
    /// Tunes chosen gains against a robustness objective over a sweep.
    ///
    /// Every candidate runs the same sampled robots and sensor seeds (the
    /// sweep of --scenario with --seed: common random numbers). Its cost is
    /// failures first, then ceilings exceeded (--ceiling METRIC=VALUE on a
    /// median), then the --percentile of --metric over the successful runs
    /// (default p95 of bounds_ratio = max(|x1(20)|/5e-3, max|e6|/0.5), ≤ 1
    /// within the bounds), minimised by Nelder–Mead on the logarithms of the
    /// gains within their bounds. The winner is then run on a fresh seed
    /// (--validation-seed). Writes into DIR: evaluations.csv (every
    /// candidate), convergence.png/svg, tuned.toml (the scenario with the
    /// winner in [controller.overrides], runnable by sweep) and tune.json
    /// (start, training and validation scores). Progress bar on a terminal.
    /// Exit code 0, or 1 on any error (one line on stderr).
    Tune(commands::tune::Args),
    /// Merges the shards of one sweep (sweep --shard K/N) into its files.
    ///
    /// Reads DIR/summary.json and DIR/runs.csv of every shard folder (all N
    /// shards, each complete, of one scenario, seed and --runs) and writes
    /// into --out runs.csv and summary.json byte for byte as the unsharded
    /// sweep would, and its figures. Exit code 0, or 1 on any error (one
    /// line on stderr; nothing written).
    SweepMerge(commands::sweep_merge::Args),
    /// Checks a scenario and prints it resolved, every default filled in.
    ///
    /// Prints the scenario as TOML with every key written out; 'spherebot
    /// simulate' accepts that text and runs the same run. Exit code 0, or 1
    /// with one line naming the file, line and key of the first problem.
    Check(commands::check::Args),
    /// Lists every gain preset and every gain with its paper symbol.
    Presets(commands::presets::Args),
    /// Runs a scenario with the firmware's ELF image in the loop.
    ///
    /// Delegates by the ELF's machine to spherebot-sitl (an AVR image in
    /// simavr, embedded/sitl) or spherebot-sitl-nrf (an ARM image, the Nano
    /// 33 BLE's, on unicorn, embedded/sitl-nrf), dev tools under the GPL,
    /// found next to spherebot or on PATH: the image runs in the
    /// controller's place on the scenario's plant (decoupled or 3D), and
    /// DIR gets trajectory.csv and metrics.json as from simulate and
    /// timing.json (awake per period, overruns, stack, flash). Exit codes
    /// as for simulate; a one-line error for a file that is neither image
    /// or when the tool is not found.
    Sitl(commands::sitl::Args),
    /// A session with the robot over its serial link: live values, link health, commands.
    ///
    /// Reads the firmware's telemetry frames from --port (the robot's
    /// Bluetooth or USB serial port, or the pseudo-terminal of spherebot-sitl
    /// --pty), shows the live state, mode, fault bits and link health
    /// (frames/s, frames lost by their period count, CRC errors, resyncs) on
    /// stderr when it is a terminal, sends the --send commands once the robot
    /// is heard (with heartbeats while started) and writes into DIR:
    /// trajectory.csv and metrics.json as simulate does (the firmware's
    /// estimated states, t = 0 when its loop first closed; the true Ξ a robot
    /// cannot know is NaN, its metrics null) and link.json (the link's
    /// counters). Ends at Ctrl-C, after --duration or when the port closes,
    /// sending stop if it started the robot; the files are complete in every
    /// case (written under a temporary name, then renamed). Exit code 0, or 1
    /// on any error (one line on stderr, e.g. a port that cannot be opened,
    /// or a session in which no valid frame was heard; the files are written).
    Telemetry(commands::telemetry::Args),
}

fn main() -> ExitCode {
    // A bug must still end in one line and exit code 1, not a panic report.
    std::panic::set_hook(Box::new(|info| {
        report(&format!(
            "error: internal error: {}",
            one_line(&info.to_string())
        ));
    }));
    let outcome = std::panic::catch_unwind(run);
    match outcome {
        Ok(Ok(())) => ExitCode::SUCCESS,
        Ok(Err(Failure::Error(message))) => {
            report(&format!("error: {}", one_line(&message)));
            ExitCode::from(1)
        }
        Ok(Err(Failure::Diverged)) => ExitCode::from(2),
        Ok(Err(Failure::Held)) => ExitCode::from(3),
        Ok(Err(Failure::Interrupted)) => ExitCode::from(130),
        // The hook has printed the one line.
        Err(_) => ExitCode::from(1),
    }
}

fn run() -> Outcome {
    let cli = match Cli::try_parse() {
        Ok(cli) => cli,
        Err(e) => return clap_failure(&e),
    };
    match cli.command {
        // Their own Ctrl-C (what finished is written); sitl's is its child's.
        Command::Sweep(_) | Command::Tune(_) | Command::Telemetry(_) | Command::Sitl(_) => {}
        _ => common::abandon_on_ctrl_c(),
    }
    match cli.command {
        Command::Simulate(args) => commands::simulate::run(&args),
        Command::Reproduce(args) => commands::reproduce::run(&args),
        Command::Sweep(args) => commands::sweep::run(&args),
        Command::MinRate(args) => commands::min_rate::run(&args),
        Command::Tune(args) => commands::tune::run(&args),
        Command::SweepMerge(args) => commands::sweep_merge::run(&args),
        Command::Check(args) => commands::check::run(&args),
        Command::Presets(args) => commands::presets::run(&args),
        Command::Sitl(args) => commands::sitl::run(&args),
        Command::Telemetry(args) => commands::telemetry::run(&args),
    }
}

/// Help and version go to stdout with exit code 0; usage errors become one line.
fn clap_failure(e: &clap::Error) -> Outcome {
    match e.kind() {
        ErrorKind::DisplayHelp | ErrorKind::DisplayVersion => {
            let _ = e.print();
            Ok(())
        }
        ErrorKind::DisplayHelpOnMissingArgumentOrSubcommand | ErrorKind::MissingSubcommand => {
            let names: Vec<String> = <Cli as clap::CommandFactory>::command()
                .get_subcommands()
                .map(|c| c.get_name().to_string())
                .collect();
            Err(Failure::Error(format!(
                "no command given (commands: {}; see 'spherebot --help')",
                names.join(", ")
            )))
        }
        _ => {
            // clap's message: "error: ...", detail lines, a blank line,
            // "Usage: ..." and "For more information, try '--help'.".
            let text = e.render().to_string();
            let message: Vec<&str> = text
                .lines()
                .map(str::trim)
                .take_while(|l| !l.starts_with("Usage:"))
                .filter(|l| !l.is_empty() && !l.starts_with("For more information"))
                .collect();
            let message = message.join(" ");
            let message = message.strip_prefix("error: ").unwrap_or(&message);
            Err(Failure::Error(format!(
                "{message} (see 'spherebot --help')"
            )))
        }
    }
}
