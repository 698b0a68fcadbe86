//! `spherebot sweep`: a Monte-Carlo sweep over a scenario's `[sweep]` table.

use crate::common::{controller_kind, gain_preset, load_sweep, report, Failure, Outcome};
use crate::progress::{seconds, thread_pool, ProgressLog};
use spherebot_core::Preset;
use spherebot_lab::sweep::{
    check_capacity, in_sweep_run, record_cells, sweep_runs_on, table_for, Plan, RunsCsv, Shard,
};
use spherebot_sim::batch::Engine;
use spherebot_sim::files::{
    commit_all, remove_stale_dir, replace_dir, stage_json, OutputDir, Staged,
};
use spherebot_sim::scenario::ControllerKind;
use std::io::Write;
use std::path::PathBuf;
use std::sync::atomic::AtomicBool;

/// The options of the command.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// The scenario file with a [sweep] table (required), e.g. scenarios/sweep-example.toml.
    #[arg(long, value_name = "FILE")]
    pub scenario: PathBuf,

    /// How many runs (required, at least 1).
    #[arg(long, value_name = "N", value_parser = clap::value_parser!(u64).range(1..))]
    pub runs: u64,

    /// Seed of the sampling; run i draws from a generator seeded by (S, i).
    #[arg(long, value_name = "S", default_value_t = 1)]
    pub seed: u64,

    /// Output directory, created if missing [default: out/sweep-<scenario name>].
    #[arg(long, value_name = "DIR")]
    pub out: Option<PathBuf>,

    /// Controller of every run, replacing the scenario's [controller] kind [default: the scenario's].
    ///
    /// As for simulate; cannot be combined with a swept controller.kind.
    #[arg(long, value_name = "KIND", value_parser = controller_kind())]
    pub controller: Option<ControllerKind>,

    /// Gain preset of every run, replacing the scenario's [controller] gains [default: the scenario's].
    ///
    /// As for simulate; cannot be combined with a swept controller.gains.
    #[arg(long, value_name = "PRESET", value_parser = gain_preset())]
    pub gains: Option<Preset>,

    /// Runs only part K of N of the sweep (1 <= K <= N): the runs i with i mod N = K - 1.
    ///
    /// Each run's seed and values are those of the whole sweep, so
    /// 'spherebot sweep-merge' of the N shard folders gives the runs.csv and
    /// summary.json of the unsharded sweep, byte for byte.
    #[arg(long, value_name = "K/N", value_parser = Shard::parse)]
    pub shard: Option<Shard>,

    /// Threads the runs go on [default: one per core]. The results do not depend on it.
    #[arg(long, value_name = "N", value_parser = clap::value_parser!(u64).range(1..=1024))]
    pub threads: Option<u64>,

    /// The engine: batch (eight runs at a time in SIMD lanes; a scenario it
    /// does not cover runs on the scalar engine, said once on stderr) or
    /// scalar (one run at a time). docs/PERFORMANCE.md compares them.
    #[arg(long, value_name = "ENGINE", value_parser = Engine::parse, default_value = "batch")]
    pub engine: Engine,

    /// Writes runs.csv and summary.json only, no figures/ (a figures/ of an earlier sweep there is removed).
    #[arg(long)]
    pub no_figures: bool,

    /// The metric every swept key is plotted against in figures/scatter_<key> (a name of docs/METRICS.md).
    #[arg(long, value_name = "METRIC", default_value = spherebot_plot::sweep::SCATTER_METRIC)]
    pub scatter: String,
}

/// Runs the command.
pub fn run(args: &Args) -> Outcome {
    use std::io::IsTerminal;
    use std::time::Instant;

    if !spherebot_lab::tune::known_metric(&args.scatter) {
        return Err(Failure::Error(format!(
            "--scatter {}: no metric has this name (see docs/METRICS.md)",
            args.scatter
        )));
    }
    let sweep = load_sweep(&args.scenario, args.controller, args.gains)?;
    let shard = args.shard.unwrap_or(Shard::WHOLE);
    // A shard of more shards than runs may hold none: its files are still
    // written (empty), so that the merge of a job array runs.
    let total = shard.runs_of(args.runs);
    check_capacity(total, sweep.parameters().len())?;
    let name = sweep.central().name.clone();
    let dir = args
        .out
        .clone()
        .unwrap_or_else(|| PathBuf::from("out").join(format!("sweep-{name}")));
    let out = OutputDir::lock(&dir, "spherebot sweep")?;
    crate::common::stop_on_ctrl_c(
        "sweep",
        "finishing the runs in progress, then writing what finished",
        "runs",
        &STOP,
    );
    // A panic inside a run is caught and becomes a failed row: say nothing.
    let previous_hook = std::panic::take_hook();
    std::panic::set_hook(Box::new(move |info| {
        if !in_sweep_run() {
            previous_hook(info);
        }
    }));

    let (pool, threads) = thread_pool(args.threads.map(|n| n as usize))?;
    let tty = std::io::stderr().is_terminal();
    let bar = if tty {
        let bar = indicatif::ProgressBar::new(total);
        let style = indicatif::ProgressStyle::with_template(
            "sweep {msg} [{elapsed_precise}] [{wide_bar}] {pos}/{len} runs, ETA {eta}",
        )
        .map(|s| s.progress_chars("=> "))
        .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar());
        bar.set_style(style);
        bar.set_message(name.clone());
        bar
    } else {
        let part = if shard == Shard::WHOLE {
            String::new()
        } else {
            format!(" (shard {shard} of {} runs)", args.runs)
        };
        report(&format!(
            "sweep: {total} runs of {name}{part} on {threads} threads, seed {}",
            args.seed
        ));
        indicatif::ProgressBar::hidden()
    };
    let started = Instant::now();
    let log = ProgressLog::new("sweep", total);
    let progress = |done: u64| {
        if tty {
            bar.inc(1);
        } else {
            log.record(done);
        }
    };

    // runs.csv streams as runs finish; it, summary.json and the figures are
    // put in place together at the end.
    let runs_path = out.join("runs.csv");
    let mut runs_file = Staged::create(&runs_path)?;
    let fail = |e: std::io::Error| format!("cannot write {}: {e}", runs_path.display());
    let mut table = table_for(&sweep, args.seed, total);
    table.set_shard(shard, args.runs);
    let keys = table.keys.clone();
    let mut csv = RunsCsv::new(runs_file.writer(), &keys).map_err(fail)?;
    let mut work = || {
        pool.install(|| {
            sweep_runs_on(
                args.engine,
                &sweep,
                Plan {
                    runs: args.runs,
                    seed: args.seed,
                    shard,
                },
                &STOP,
                &progress,
                &|feature| {
                    eprintln!(
                        "sweep: the batch engine does not cover {feature}: those runs go on the scalar engine"
                    )
                },
                &mut |record| {
                    let cells = record_cells(&record);
                    csv.push(&cells).map_err(fail)?;
                    table.push_cells(&cells)
                },
            )
        })
    };
    if tty {
        work()?;
    } else {
        log.with_heartbeat(work)?;
    }
    let (_, runs_sha256) = csv.finish().map_err(fail)?;
    table.set_runs_checksum(runs_sha256);
    let elapsed = started.elapsed().as_secs_f64();
    if table.interrupted() {
        bar.abandon();
    } else {
        bar.finish_and_clear();
    }

    let summary = table.summary();
    let summary_path = out.join("summary.json");
    let summary_file = stage_json(&summary, &summary_path)?;
    // The data first: figures that do not fit never cost the runs.
    commit_all(vec![runs_file, summary_file])?;
    let figures_dir = out.join("figures");
    if args.no_figures || table.completed() == 0 {
        remove_stale_dir(&figures_dir);
    } else {
        replace_dir(&figures_dir, |dir| {
            spherebot_plot::sweep::write_sweep_figures_against(
                dir,
                &crate::common::SweepFigures(&table),
                &args.scatter,
            )
            .map(|_| ())
        })
        .map_err(|e| {
            Failure::Error(format!(
                "runs.csv and summary.json are written to {}, the figures not: {e}",
                dir.display()
            ))
        })?;
    }

    let mut text = format!(
        "sweep {name}: {} of {} runs, {} succeeded ({:.1} %), {} on {threads} threads\n",
        table.completed(),
        table.requested,
        table.succeeded(),
        100.0 * table.success_rate().unwrap_or(0.0),
        seconds(elapsed)
    );
    for metric in ["iae_x1", "max_abs_e6_after_6s", "x1_final"] {
        let Some((_, s)) = summary.metrics.0.iter().find(|(m, _)| m == metric) else {
            continue;
        };
        let cell = |v: Option<f64>| v.map_or("-".into(), |v| format!("{v:.4e}"));
        text += &format!(
            "  {metric}: p5 {}, p50 {}, p95 {} ({} successful runs)\n",
            cell(s.p5),
            cell(s.p50),
            cell(s.p95),
            s.count
        );
    }
    let figures = if args.no_figures || table.completed() == 0 {
        ""
    } else {
        ", figures/"
    };
    text += &format!(
        "written to {} (runs.csv, summary.json{figures})",
        dir.display()
    );
    let _ = writeln!(std::io::stdout(), "{text}");
    if table.interrupted() {
        report(&format!(
            "sweep: interrupted: runs.csv and summary.json hold only the {} of {} runs that finished",
            table.completed(),
            table.requested
        ));
        let _ = std::io::stdout().flush();
        return Err(Failure::Interrupted);
    }
    Ok(())
}

/// Set at the first Ctrl-C: the runs not yet started are skipped.
static STOP: AtomicBool = AtomicBool::new(false);
