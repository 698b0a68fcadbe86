//! The batch engine against the scalar one (criterion): a sweep of
//! `scenarios/robustness.toml` with the robust preset (200 Hz loop, MPU6050
//! sensor, ±20 % robots), 64 runs of 0.5 s (5 001 RK4 steps each: two tasks
//! of the batch engine, which groups 32 runs a task), on rayon
//! pools of 1 and 2 threads; and the scaling with the number of runs
//! (10² and 10³ runs of 0.1 s, 1 001 steps each); and the same sweep on
//! the 3D plant (`[plant] kind = "3d"`), 32 runs of 0.2 s on 2 threads.
//!
//! `cargo bench -p spherebot-lab --bench batch`; the runs/s, the ns per
//! run-step and the ratio batch / scalar are printed at the end.

use criterion::{criterion_group, criterion_main, Criterion};
use spherebot_lab::sweep::{run_sweep_on, Sweep, SweepResult};
use spherebot_sim::batch::Engine;
use std::hint::black_box;
use std::sync::atomic::AtomicBool;
use std::time::{Duration, Instant};

const RUNS: u64 = 64;
const DURATION: f64 = 0.5;

fn robustness_text(duration: f64) -> String {
    include_str!("../../../scenarios/robustness.toml")
        .replace("duration = 20.0", &format!("duration = {duration}"))
        .replace("gains = \"corrected\"", "gains = \"robust\"")
}

fn robustness_of(duration: f64) -> Sweep {
    Sweep::from_toml_str(&robustness_text(duration)).expect("the bench scenario is valid")
}

fn robustness() -> Sweep {
    robustness_of(DURATION)
}

fn sweep_runs(engine: Engine, pool: &rayon::ThreadPool, sweep: &Sweep, runs: u64) -> SweepResult {
    let stop = AtomicBool::new(false);
    pool.install(|| run_sweep_on(engine, sweep, runs, 1, &stop, &|_| {}, &|_| {}))
}

fn sweep_on(engine: Engine, pool: &rayon::ThreadPool, sweep: &Sweep) -> SweepResult {
    sweep_runs(engine, pool, sweep, RUNS)
}

fn pools() -> Vec<(usize, rayon::ThreadPool)> {
    [1, 2]
        .into_iter()
        .map(|n| {
            let pool = rayon::ThreadPoolBuilder::new()
                .num_threads(n)
                .build()
                .expect("a rayon pool");
            (n, pool)
        })
        .collect()
}

fn engines(c: &mut Criterion) {
    let sweep = robustness();
    let pools = pools();
    let mut g = c.benchmark_group("robustness_64_runs_0.5s");
    g.sample_size(10);
    g.measurement_time(Duration::from_secs(10));
    for engine in [Engine::Scalar, Engine::Batch] {
        for (n, pool) in &pools {
            g.bench_function(format!("{engine:?}_threads_{n}").to_lowercase(), |b| {
                b.iter(|| black_box(sweep_on(engine, pool, &sweep)))
            });
        }
    }
    g.finish();

    // A summary of medians of a few timed sweeps, alternating the engines.
    let steps = RUNS as f64 * ((DURATION / 1e-4).round() + 1.0);
    for (n, pool) in &pools {
        let mut times = [Vec::new(), Vec::new()];
        for _ in 0..5 {
            for (i, engine) in [Engine::Scalar, Engine::Batch].into_iter().enumerate() {
                let start = Instant::now();
                black_box(sweep_on(engine, pool, &sweep));
                times[i].push(start.elapsed().as_secs_f64());
            }
        }
        let median = |v: &mut Vec<f64>| {
            v.sort_by(f64::total_cmp);
            v[v.len() / 2]
        };
        let (scalar, batch) = (median(&mut times[0]), median(&mut times[1]));
        println!(
            "{n} thread(s): scalar {:.0} runs/s ({:.0} ns/run-step), batch {:.0} runs/s ({:.0} ns/run-step), batch/scalar throughput {:.2}",
            RUNS as f64 / scalar,
            scalar / steps * 1e9,
            RUNS as f64 / batch,
            batch / steps * 1e9,
            scalar / batch
        );
    }
}

/// Runs/s against the number of runs and threads, both engines: 10² and
/// 10³ runs of 0.1 s (the fixed cost of a sweep spread over more runs).
fn scaling(c: &mut Criterion) {
    let duration = 0.1;
    let sweep = robustness_of(duration);
    let pools = pools();
    let mut g = c.benchmark_group("robustness_0.1s_scaling");
    g.sample_size(10);
    g.measurement_time(Duration::from_secs(10));
    for runs in [100u64, 1000] {
        for engine in [Engine::Scalar, Engine::Batch] {
            for (n, pool) in &pools {
                let name = format!("{engine:?}_runs_{runs}_threads_{n}").to_lowercase();
                g.bench_function(name, |b| {
                    b.iter(|| black_box(sweep_runs(engine, pool, &sweep, runs)))
                });
            }
        }
    }
    g.finish();
    let steps_per_run = (duration / 1e-4_f64).round() + 1.0;
    for runs in [100u64, 1000] {
        for (n, pool) in &pools {
            for engine in [Engine::Scalar, Engine::Batch] {
                let mut times: Vec<f64> = (0..3)
                    .map(|_| {
                        let start = Instant::now();
                        black_box(sweep_runs(engine, pool, &sweep, runs));
                        start.elapsed().as_secs_f64()
                    })
                    .collect();
                times.sort_by(f64::total_cmp);
                let t = times[1];
                println!(
                    "{engine:?}, {runs} runs, {n} thread(s): {:.0} runs/s, {:.0} ns/run-step",
                    runs as f64 / t,
                    t / (runs as f64 * steps_per_run) * 1e9
                );
            }
        }
    }
}

/// The 3D plant: both engines on 2 threads, 32 runs of 0.2 s.
fn three_d(c: &mut Criterion) {
    let (runs, duration) = (32u64, 0.2);
    let text = robustness_text(duration) + "\n[plant]\nkind = \"3d\"\n";
    let sweep = Sweep::from_toml_str(&text).expect("the bench scenario is valid");
    let pools = pools();
    let pool = &pools[1].1;
    let mut g = c.benchmark_group("robustness_3d_32_runs_0.2s");
    g.sample_size(10);
    g.measurement_time(Duration::from_secs(10));
    for engine in [Engine::Scalar, Engine::Batch] {
        g.bench_function(format!("{engine:?}_threads_2").to_lowercase(), |b| {
            b.iter(|| black_box(sweep_runs(engine, pool, &sweep, runs)))
        });
    }
    g.finish();
    let steps = runs as f64 * ((duration / 1e-4_f64).round() + 1.0);
    let mut times = [Vec::new(), Vec::new()];
    for _ in 0..5 {
        for (i, engine) in [Engine::Scalar, Engine::Batch].into_iter().enumerate() {
            let start = Instant::now();
            black_box(sweep_runs(engine, pool, &sweep, runs));
            times[i].push(start.elapsed().as_secs_f64());
        }
    }
    for t in &mut times {
        t.sort_by(f64::total_cmp);
    }
    let (scalar, batch) = (times[0][2], times[1][2]);
    println!(
        "3D plant, 2 threads: scalar {:.0} ns/run-step, batch {:.0} ns/run-step, batch/scalar throughput {:.2}",
        scalar / steps * 1e9,
        batch / steps * 1e9,
        scalar / batch
    );
}

criterion_group!(benches, engines, scaling, three_d);
criterion_main!(benches);
