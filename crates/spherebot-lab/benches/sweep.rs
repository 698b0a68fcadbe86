//! Scaling of `spherebot sweep` (criterion): the same 8 runs on a rayon pool
//! of 1 thread and of 2 threads. The target is ≥ 1.8× on 2 cores.
//!
//! `cargo bench -p spherebot-sim --bench sweep`; the ratio of the two
//! medians is printed at the end ("speed-up 2 threads / 1 thread").

use criterion::{criterion_group, criterion_main, Criterion};
use spherebot_lab::sweep::{run_sweep, Sweep, SweepResult};
use std::hint::black_box;
use std::sync::atomic::AtomicBool;
use std::time::{Duration, Instant};

/// Section 4 with UESMC (corrected gains), 1 s per run (10 001 RK4 steps),
/// the masses ±20 % and x1(0) drawn.
const SCENARIO: &str = r#"
name = "bench-sweep"
duration = 1.0

[initial]
x1 = 0.1

[controller]
kind = "uesmc"
gains = "corrected"

[sweep]
"robot.shell_mass" = { uniform = [2.4, 3.6] }
"robot.pendulum_mass" = { uniform = [6.4, 9.6] }
"initial.x1" = { normal = [0.1, 0.02] }
"#;

const RUNS: u64 = 8;

fn sweep_on(pool: &rayon::ThreadPool, sweep: &Sweep) -> SweepResult {
    let stop = AtomicBool::new(false);
    pool.install(|| run_sweep(sweep, RUNS, 1, &stop, &|_| {}))
}

fn scaling(c: &mut Criterion) {
    let sweep = Sweep::from_toml_str(SCENARIO).expect("the bench scenario is valid");
    let pools: Vec<(usize, rayon::ThreadPool)> = [1, 2]
        .into_iter()
        .map(|n| {
            let pool = rayon::ThreadPoolBuilder::new()
                .num_threads(n)
                .build()
                .expect("a rayon pool");
            (n, pool)
        })
        .collect();
    let mut g = c.benchmark_group("sweep_8_runs_1s");
    g.sample_size(10);
    g.measurement_time(Duration::from_secs(8));
    for (n, pool) in &pools {
        g.bench_function(format!("threads_{n}"), |b| {
            b.iter(|| black_box(sweep_on(pool, &sweep)))
        });
    }
    g.finish();

    // The ratio, from interleaved timings (so a load that comes and goes
    // hits both pools alike): the median and the best of 15 rounds each.
    let mut times: [Vec<f64>; 2] = [Vec::new(), Vec::new()];
    for _ in 0..15 {
        for (i, (_, pool)) in pools.iter().enumerate() {
            let t = Instant::now();
            black_box(sweep_on(pool, &sweep));
            times[i].push(t.elapsed().as_secs_f64());
        }
    }
    for v in &mut times {
        v.sort_by(f64::total_cmp);
    }
    let median = |v: &[f64]| v[v.len() / 2];
    let (one, two) = (median(&times[0]), median(&times[1]));
    println!(
        "sweep of {RUNS} runs: median 1 thread {:.1} ms, 2 threads {:.1} ms: \
         speed-up 2 threads / 1 thread = {:.2} (best of 15: {:.2})",
        one * 1e3,
        two * 1e3,
        one / two,
        times[0][0] / times[1][0]
    );
}

criterion_group!(benches, scaling);
criterion_main!(benches);
