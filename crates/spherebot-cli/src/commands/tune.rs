//! `spherebot tune`: optimise chosen gains against a robustness objective
//! over a sweep (spherebot_lab::tune), then validate the winner on a fresh seed.

use crate::common::{controller_kind, gain_preset, load_sweep, report, Failure, Outcome};
use crate::progress::{seconds, thread_pool, ProgressLog};
use spherebot_core::gains::GainSet;
use spherebot_core::Preset;
use spherebot_lab::sweep::{check_capacity, run_sweep_on, Sweep};
use spherebot_lab::tune::{
    check_bounds, known_metric, max_evaluations, outcome_of, read_log_csv, repeated, tune,
    write_log_csv, Ceiling, Objective, Score, TunedGain,
};
use spherebot_sim::batch::Engine;
use spherebot_sim::files::{commit_all, stage_json, write_atomic, OutputDir, Staged};
use spherebot_sim::scenario::ControllerKind;
use std::io::Write;
use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};

/// The options of the command.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// The scenario file with a [sweep] table (required), e.g. scenarios/robustness.toml.
    #[arg(long, value_name = "FILE")]
    pub scenario: PathBuf,

    /// A gain to tune, NAME=START:LOWER:UPPER with 0 < LOWER ≤ START ≤ UPPER (repeatable, at least one).
    ///
    /// NAME is a [controller.overrides] name (k1, c3, n2, phi_x, ...).
    #[arg(long = "tune", value_name = "NAME=START:LOWER:UPPER", required = true)]
    pub tuned: Vec<String>,

    /// Runs per candidate (the same seeded robots for every candidate).
    #[arg(long, value_name = "N", default_value_t = 100, value_parser = clap::value_parser!(u64).range(1..))]
    pub runs: u64,

    /// Seed of the candidates' sweep.
    #[arg(long, value_name = "S", default_value_t = 1)]
    pub seed: u64,

    /// Seed of the held-out validation sweep of the winner [default: seed + 1].
    #[arg(long, value_name = "S")]
    pub validation_seed: Option<u64>,

    /// Runs of the validation sweep [default: --runs].
    #[arg(long, value_name = "N", value_parser = clap::value_parser!(u64).range(1..))]
    pub validation_runs: Option<u64>,

    /// Metric whose percentile is minimised after the failures (a metrics.json name, by magnitude, or bounds_ratio).
    #[arg(long, value_name = "NAME", default_value = "bounds_ratio")]
    pub metric: String,

    /// Which percentile of the metric over the successful runs.
    #[arg(long, value_name = "P", default_value_t = 95.0)]
    pub percentile: f64,

    /// Typical size of the metric (the cost uses m/(1+m) of metric/scale).
    #[arg(long, value_name = "X", default_value_t = 1.0)]
    pub scale: f64,

    /// A ceiling METRIC=VALUE on a metric's median over the successful runs; exceeding it counts like a failure (repeatable).
    #[arg(long = "ceiling", value_name = "METRIC=VALUE")]
    pub ceilings: Vec<String>,

    /// Nelder–Mead iterations (each one to n + 2 candidates).
    #[arg(long, value_name = "N", default_value_t = 40)]
    pub iterations: u64,

    /// Initial simplex: each gain in turn times this factor.
    #[arg(long, value_name = "F", default_value_t = 1.5)]
    pub spread: f64,

    /// Controller of every run [default: the scenario's].
    #[arg(long, value_name = "KIND", value_parser = controller_kind())]
    pub controller: Option<ControllerKind>,

    /// Gain preset the tuned gains are set on [default: the scenario's].
    #[arg(long, value_name = "PRESET", value_parser = gain_preset())]
    pub gains: Option<Preset>,

    /// Output directory, created if missing [default: out/tune-<scenario name>].
    #[arg(long, value_name = "DIR")]
    pub out: Option<PathBuf>,

    /// Resumes the search of the same options from DIR's evaluation log
    /// (evaluations-so-far.csv of a search cut short, else evaluations.csv):
    /// the candidates it holds are not run again.
    #[arg(long)]
    pub resume: bool,

    /// Threads the runs go on [default: one per core]. The results do not depend on it.
    #[arg(long, value_name = "N", value_parser = clap::value_parser!(u64).range(1..=1024))]
    pub threads: Option<u64>,

    /// The engine: batch (eight runs at a time in SIMD lanes; a scenario it
    /// does not cover runs on the scalar engine, said once on stderr) or
    /// scalar (one run at a time). docs/PERFORMANCE.md compares them.
    #[arg(long, value_name = "ENGINE", value_parser = Engine::parse, default_value = "batch")]
    pub engine: Engine,
}

/// The evaluation log kept during the search (rewritten after every
/// candidate), for `--resume` after a search that was killed.
const RUNNING_LOG: &str = "evaluations-so-far.csv";

/// Set at the first Ctrl-C: the candidate in progress is dropped and the
/// search ends with what it has.
static STOP: AtomicBool = AtomicBool::new(false);

fn parse_tuned(text: &str) -> Result<TunedGain, String> {
    let bad = || format!("--tune {text:?}: expected NAME=START:LOWER:UPPER");
    let (name, rest) = text.split_once('=').ok_or_else(bad)?;
    let numbers: Vec<f64> = rest
        .split(':')
        .map(|v| v.trim().parse::<f64>())
        .collect::<Result<_, _>>()
        .map_err(|_| bad())?;
    let [start, lower, upper] = numbers[..] else {
        return Err(bad());
    };
    let name = name.trim();
    if GainSet::<f64>::canonical_name(name).is_none() {
        return Err(format!("--tune {name}: no gain has this name"));
    }
    Ok(TunedGain {
        name: name.to_string(),
        start,
        lower,
        upper,
    })
}

fn parse_ceiling(text: &str) -> Result<Ceiling, String> {
    let bad = || format!("--ceiling {text:?}: expected METRIC=VALUE");
    let (metric, value) = text.split_once('=').ok_or_else(bad)?;
    let at_most: f64 = value.trim().parse().map_err(|_| bad())?;
    if !at_most.is_finite() {
        // A NaN ceiling would never be exceeded: silently no ceiling.
        return Err(format!("--ceiling {text:?}: VALUE must be a finite number"));
    }
    if !known_metric(metric.trim()) {
        return Err(format!(
            "--ceiling {}: no metric has this name",
            metric.trim()
        ));
    }
    Ok(Ceiling {
        metric: metric.trim().to_string(),
        at_most,
    })
}

fn score_line(label: &str, s: &Score, objective: &Objective) -> String {
    let ceilings: Vec<String> = objective
        .ceilings
        .iter()
        .zip(&s.ceiling_medians)
        .map(|(c, m)| format!("p50 {} {m:.4} (≤ {})", c.metric, c.at_most))
        .collect();
    format!(
        "{label}: {}/{} failed, p{} {} = {:.4e}{}{}, cost {:.4}",
        s.failures,
        s.runs,
        objective.percentile,
        objective.metric,
        s.metric,
        if ceilings.is_empty() { "" } else { ", " },
        ceilings.join(", "),
        s.cost
    )
}

/// Runs the command.
pub fn run(args: &Args) -> Outcome {
    let gains: Vec<TunedGain> = args
        .tuned
        .iter()
        .map(|t| parse_tuned(t))
        .collect::<Result<_, _>>()?;
    // Each gain named by its option as written: no file has a `tune` table.
    for (text, g) in args.tuned.iter().zip(&gains) {
        check_bounds(g).map_err(|e| format!("--tune {}: {e}", text.trim()))?;
    }
    if let Some(i) = repeated(&gains) {
        return Err(Failure::Error(format!(
            "--tune {}: {} is tuned twice",
            args.tuned[i].trim(),
            gains[i].name
        )));
    }
    if !known_metric(&args.metric) {
        return Err(Failure::Error(format!(
            "--metric {}: no metric has this name",
            args.metric
        )));
    }
    if !(0.0..=100.0).contains(&args.percentile) {
        return Err(Failure::Error(format!(
            "--percentile {}: must be in [0, 100]",
            args.percentile
        )));
    }
    if !(args.scale.is_finite() && args.scale > 0.0) {
        return Err(Failure::Error(format!(
            "--scale {}: must be positive",
            args.scale
        )));
    }
    let objective = Objective {
        metric: args.metric.clone(),
        percentile: args.percentile,
        scale: args.scale,
        ceilings: args
            .ceilings
            .iter()
            .map(|c| parse_ceiling(c))
            .collect::<Result<_, _>>()?,
    };
    let sweep = load_sweep(&args.scenario, args.controller, args.gains)?;
    // A gain the controller does not read: every candidate would be the same.
    if !sweep
        .parameters()
        .iter()
        .any(|p| p.key == "controller.kind")
    {
        let kind = sweep.central().controller.kind;
        if let Some(g) = gains.iter().find(|g| !kind.uses_gain(&g.name)) {
            return Err(Failure::Error(format!(
                "--tune {}: {}, so tuning it changes nothing",
                g.name,
                kind.unused_gain_reason(&g.name)
            )));
        }
    }
    // Every candidate's runs are held at once, as a sweep's are: the same
    // bound, checked before the first run rather than after the training.
    let keys = sweep.parameters().len();
    check_capacity(args.runs, keys).map_err(|e| Failure::Error(format!("tune: {e}")))?;
    if let Some(n) = args.validation_runs {
        check_capacity(n, keys).map_err(|e| {
            Failure::Error(format!(
                "tune: {}",
                e.replacen("--runs", "--validation-runs", 1)
            ))
        })?;
    }
    let name = sweep.central().name.clone();
    let dir = args
        .out
        .clone()
        .unwrap_or_else(|| PathBuf::from("out").join(format!("tune-{name}")));
    // Locked for the whole search: a second tune into the same folder is
    // refused before it runs anything, not interleaved with this one.
    let out = OutputDir::lock(&dir, "spherebot tune")?;

    let with_gains = |values: &[f64]| -> Result<Sweep, String> {
        let mut s = sweep.clone();
        for (g, v) in gains.iter().zip(values) {
            s = s
                .with_fixed(&format!("controller.overrides.{}", g.name), *v)
                .map_err(|e| e.to_string())?;
        }
        Ok(s)
    };
    let known = if args.resume {
        let running = out.join(RUNNING_LOG);
        let path = if running.exists() {
            running
        } else {
            out.join("evaluations.csv")
        };
        let text = std::fs::read_to_string(&path).map_err(|e| {
            Failure::Error(format!(
                "--resume: cannot read {} (no log of an earlier search in {}): {e}",
                path.display(),
                dir.display()
            ))
        })?;
        let known = read_log_csv(&text, &gains, &objective, args.runs)
            .map_err(|e| Failure::Error(format!("--resume: {}: {e}", path.display())))?;
        report(&format!(
            "tune: resuming from {}: {} candidates evaluated",
            path.display(),
            known.len()
        ));
        known
    } else {
        Vec::new()
    };
    let (pool, threads) = thread_pool(args.threads.map(|n| n as usize))?;
    crate::common::stop_on_ctrl_c(
        "tune",
        "stopping; writing the candidates finished",
        "candidates",
        &STOP,
    );
    let stop = &STOP;
    let tty = std::io::IsTerminal::is_terminal(&std::io::stderr());
    let max_evaluations = max_evaluations(gains.len(), args.iterations);
    // Said once the first candidate's sweep is built (an error before it is one line alone).
    let start_line = std::cell::Cell::new(!tty);
    // For a log: the runs of the whole search, its end an upper bound.
    let runs_log = ProgressLog::new("tune", max_evaluations.saturating_mul(args.runs));
    let runs_before = std::sync::atomic::AtomicU64::new(0);
    let started = std::time::Instant::now();
    let ran = std::cell::Cell::new(0u64);
    let mut so_far: Vec<spherebot_lab::tune::Evaluation> = Vec::new();
    let bar = if tty {
        let bar = indicatif::ProgressBar::new(args.runs);
        let style = indicatif::ProgressStyle::with_template(
            "tune {msg} [{elapsed_precise}] [{wide_bar}] {pos}/{len} runs",
        )
        .map(|s| s.progress_chars("=> "))
        .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar());
        bar.set_style(style);
        bar
    } else {
        indicatif::ProgressBar::hidden()
    };
    let evaluations_seen = std::cell::Cell::new(0usize);
    // Said once for the whole search, not once per candidate.
    let noted = AtomicBool::new(false);
    let note = |feature: &str| {
        if !noted.swap(true, Ordering::SeqCst) {
            eprintln!(
                "tune: the batch engine does not cover {feature}: those runs go on the scalar engine"
            );
        }
    };
    let mut evaluate = |values: &[f64]| {
        let s = with_gains(values)?;
        if start_line.replace(false) {
            report(&format!(
                "tune: at most {max_evaluations} candidates of {} runs each on {threads} threads, seed {}",
                args.runs, args.seed
            ));
        }
        bar.reset();
        bar.set_message(format!("candidate {}", evaluations_seen.get()));
        let before = runs_before.load(Ordering::SeqCst);
        let progress = |done: u64| {
            if tty {
                bar.inc(1);
            } else {
                runs_log.record(before + done);
            }
        };
        let result = pool.install(|| {
            run_sweep_on(
                args.engine,
                &s,
                args.runs,
                args.seed,
                stop,
                &progress,
                &note,
            )
        });
        if result.interrupted() {
            // A candidate on part of the runs would not compare with the others.
            return Ok(None);
        }
        runs_before.fetch_add(args.runs, Ordering::SeqCst);
        ran.set(ran.get() + 1);
        Ok(Some(outcome_of(&result, &objective)))
    };
    let mut on_evaluation = |e: &spherebot_lab::tune::Evaluation| {
        evaluations_seen.set(e.index + 1);
        let values: Vec<String> = gains
            .iter()
            .zip(&e.gains)
            .map(|(g, v)| format!("{}={v:.4}", g.name))
            .collect();
        // Time per candidate run in this session: the ETA of the most
        // candidates the search can still ask for.
        let left = max_evaluations.saturating_sub(e.index as u64 + 1);
        let eta = if ran.get() == 0 {
            "unknown".to_string()
        } else {
            seconds(started.elapsed().as_secs_f64() / ran.get() as f64 * left as f64)
        };
        bar.suspend(|| {
            report(&format!(
                "tune {}: {} -> {}/{} failed, p{} {} {:.4e}, cost {:.4} (best {:.4}); at most {left} candidates left, ETA {eta} at most",
                e.index,
                values.join(" "),
                e.score.failures,
                e.score.runs,
                objective.percentile,
                objective.metric,
                e.score.metric,
                e.score.cost,
                e.best_cost
            ))
        });
        so_far.push(e.clone());
        let written = write_atomic(&out.join(RUNNING_LOG), |w| {
            write_log_csv(w, &gains, &objective, &so_far).map_err(std::io::Error::other)
        });
        if let Err(message) = written {
            report(&format!("tune: warning: {message}"));
        }
    };
    let mut search = || {
        tune(
            &gains,
            &objective,
            args.spread,
            args.iterations,
            &known,
            &mut evaluate,
            &mut on_evaluation,
        )
    };
    let result = if tty {
        search()
    } else {
        runs_log.with_heartbeat(search)
    };
    let result = match result {
        Ok(r) => r,
        Err(e) if stop.load(Ordering::SeqCst) => {
            report(&format!("{e}; nothing written"));
            return Err(Failure::Interrupted);
        }
        Err(e) => return Err(Failure::Error(e)),
    };
    bar.finish_and_clear();
    if result.duplicates > 0 || result.resumed > 0 {
        report(&format!(
            "tune: {} candidates run, {} from the earlier log, {} asked for again (the same after clamping) and not run",
            result.evaluations.len() as u64 - result.resumed,
            result.resumed,
            result.duplicates
        ));
    }

    let best = result.best().clone();
    let validation_seed = args.validation_seed.unwrap_or(args.seed.wrapping_add(1));
    let validation_runs = args.validation_runs.unwrap_or(args.runs);
    let validation_sweep = with_gains(&best.gains).map_err(Failure::Error)?;
    // Cut short, the search is written as it stands, without the validation.
    let validation_score = if result.interrupted {
        None
    } else {
        let validation = pool.install(|| {
            run_sweep_on(
                args.engine,
                &validation_sweep,
                validation_runs,
                validation_seed,
                stop,
                &|_| {},
                &note,
            )
        });
        if validation.interrupted() {
            None
        } else {
            Some(objective.score(&outcome_of(&validation, &objective)))
        }
    };
    let interrupted = result.interrupted || validation_score.is_none();

    // The evaluation log, the figure, the winner as a scenario, the scores:
    // the three files staged and put in place together once all are written.
    let log_path = out.join("evaluations.csv");
    let mut log = Staged::create(&log_path)?;
    write_log_csv(log.writer(), &gains, &objective, &result.evaluations)
        .map_err(|e| Failure::Error(format!("cannot write {}: {e}", log_path.display())))?;
    // The figures read plain numbers: spherebot-plot knows no lab type.
    let figure_input: Vec<spherebot_plot::tune::Evaluation> = result
        .evaluations
        .iter()
        .map(|e| spherebot_plot::tune::Evaluation {
            index: e.index,
            runs: e.score.runs,
            failures: e.score.failures,
            metric: e.score.metric,
            cost: e.score.cost,
            best_cost: e.best_cost,
        })
        .collect();
    spherebot_plot::tune::write_convergence(out.path(), &figure_input).map_err(Failure::Error)?;
    // tuned.toml is the text that was tuned, not the file as it is now.
    let mut doc: toml::Table = sweep
        .text()
        .parse()
        .map_err(|e| Failure::Error(format!("{}: {e}", args.scenario.display())))?;
    let controller = doc
        .entry("controller")
        .or_insert_with(|| toml::Value::Table(toml::Table::new()));
    if let toml::Value::Table(c) = controller {
        if let Some(kind) = args.controller {
            c.insert("kind".into(), kind.name().into());
        }
        if let Some(preset) = args.gains {
            c.insert("gains".into(), preset.name().into());
        }
        let overrides = c
            .entry("overrides")
            .or_insert_with(|| toml::Value::Table(toml::Table::new()));
        if let toml::Value::Table(o) = overrides {
            for (g, v) in gains.iter().zip(&best.gains) {
                o.insert(g.name.clone(), (*v).into());
            }
        }
    }
    let tuned_path = out.join("tuned.toml");
    let validated = if interrupted {
        "the search was interrupted: not validated".to_string()
    } else {
        format!("validated on {validation_runs} runs of seed {validation_seed}")
    };
    let header = format!(
        "# Written by `spherebot tune` from {}: the best of {} candidates on {} runs (seed {}),\n\
         # {validated}. Run it with\n\
         #   spherebot sweep --scenario {} --runs N\n",
        args.scenario.display(),
        result.evaluations.len(),
        args.runs,
        args.seed,
        tuned_path.display()
    );
    let body = toml::to_string(&doc).map_err(|e| Failure::Error(e.to_string()))?;
    let mut tuned = Staged::create(&tuned_path)?;
    tuned
        .writer()
        .write_all((header + &body).as_bytes())
        .map_err(|e| Failure::Error(format!("cannot write {}: {e}", tuned_path.display())))?;
    let score_json = |s: &Score| {
        serde_json::json!({
            "runs": s.runs, "failures": s.failures, "metric": s.metric,
            "ceiling_medians": s.ceiling_medians, "violations": s.violations, "cost": s.cost,
        })
    };
    let summary = serde_json::json!({
        "scenario": args.scenario.display().to_string(),
        "objective": { "metric": objective.metric, "percentile": objective.percentile,
            "scale": objective.scale,
            "ceilings": objective.ceilings.iter().map(|c| serde_json::json!({"metric": c.metric, "at_most": c.at_most})).collect::<Vec<_>>() },
        "gains": gains.iter().zip(&best.gains).map(|(g, v)| (g.name.clone(), serde_json::json!(v))).collect::<serde_json::Map<_, _>>(),
        "start": score_json(&result.evaluations[0].score),
        "training": { "seed": args.seed, "score": score_json(&best.score) },
        "validation": { "seed": validation_seed, "score": validation_score.as_ref().map(score_json) },
        "evaluations": result.evaluations.len(),
        "interrupted": interrupted,
        "resumed": result.resumed,
        "duplicates_not_run": result.duplicates,
    });
    let summary = stage_json(&summary, &out.join("tune.json"))?;
    commit_all(vec![summary, log, tuned])?;
    // The finished log is evaluations.csv now.
    let _ = std::fs::remove_file(out.join(RUNNING_LOG));
    let winner: Vec<String> = gains
        .iter()
        .zip(&best.gains)
        .map(|(g, v)| format!("{}={v:.4}", g.name))
        .collect();
    let mut out = format!(
        "tune {name}: {} candidates, winner {}\n",
        result.evaluations.len(),
        winner.join(" ")
    );
    out += &score_line("  start", &result.evaluations[0].score, &objective);
    out += "\n";
    out += &score_line(
        &format!("  training (seed {})", args.seed),
        &best.score,
        &objective,
    );
    out += "\n";
    match &validation_score {
        Some(v) => {
            out += &score_line(
                &format!("  validation (seed {validation_seed})"),
                v,
                &objective,
            )
        }
        None => out += "  validation: not run (interrupted)",
    }
    out += &format!(
        "\nwritten to {} (evaluations.csv, convergence*.png/svg, tuned.toml, tune.json)",
        dir.display()
    );
    let _ = writeln!(std::io::stdout(), "{out}");
    if interrupted {
        report(&format!(
            "tune: interrupted after {} candidates: the files hold them ('--resume' continues the search)",
            result.evaluations.len()
        ));
        return Err(Failure::Interrupted);
    }
    Ok(())
}
