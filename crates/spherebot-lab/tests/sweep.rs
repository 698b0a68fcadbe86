//! Monte-Carlo sweeps: reproducible sampling, the distributions, the
//! percentiles, the checks of the [sweep] table, and a short sweep with one
//! diverging run.

use spherebot_lab::sweep::{percentile, run_sweep, stats, Sweep, SweepResult};
use std::sync::atomic::{AtomicBool, Ordering};
use toml::Value;

/// A 0.5 s section-4 scenario (UESMC, corrected gains) with `sweep` as its
/// [sweep] table.
fn scenario(sweep: &str) -> String {
    format!(
        r#"
name = "sweep-test"
duration = 0.5

[initial]
x1 = 0.1

[controller]
kind = "uesmc"
gains = "corrected"

[sweep]
{sweep}
"#
    )
}

const MASSES: &str = r#"
"robot.shell_mass" = { uniform = [2.4, 3.6] }
"initial.x1" = { normal = [0.1, 0.02] }
"reference.velocity" = { choice = [0.3, 0.5, 0.7] }
"#;

fn sweep_of(table: &str) -> Sweep {
    Sweep::from_toml_str(&scenario(table)).unwrap_or_else(|e| panic!("{e}"))
}

fn run_in_pool(sweep: &Sweep, runs: u64, seed: u64, threads: usize) -> SweepResult {
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .unwrap();
    let stop = AtomicBool::new(false);
    pool.install(|| run_sweep(sweep, runs, seed, &stop, &|_| {}))
}

fn csv_text(r: &SweepResult) -> String {
    let mut out = Vec::new();
    r.write_runs_csv(&mut out).unwrap();
    String::from_utf8(out).unwrap()
}

fn float(v: &Value) -> f64 {
    match v {
        Value::Float(x) => *x,
        Value::Integer(i) => *i as f64,
        other => panic!("not a number: {other}"),
    }
}

#[test]
fn same_seed_same_runs_whatever_the_threads() {
    let sweep = sweep_of(MASSES);
    let a = run_in_pool(&sweep, 4, 7, 1);
    let b = run_in_pool(&sweep, 4, 7, 2);
    assert_eq!(csv_text(&a), csv_text(&b));
    // Run i's values depend on (seed, i) only, not on how many runs there are.
    let more = run_in_pool(&sweep, 6, 7, 2);
    assert!(csv_text(&more).starts_with(&csv_text(&a)));
    // Another seed gives other values.
    assert_ne!(sweep.sample(7, 0), sweep.sample(8, 0));
    // Different runs differ in every continuous key.
    let values: Vec<Vec<Value>> = (0..4).map(|i| sweep.sample(7, i)).collect();
    for i in 0..4 {
        for j in 0..i {
            for (k, p) in sweep.parameters().iter().enumerate() {
                if p.key != "reference.velocity" {
                    assert_ne!(values[i][k], values[j][k], "runs {i}, {j}: {}", p.key);
                }
            }
        }
    }
    assert_eq!(
        values,
        (0..4).map(|i| sweep.sample(7, i)).collect::<Vec<_>>()
    );
}

#[test]
fn the_csv_has_the_keys_and_every_metric() {
    let r = run_in_pool(&sweep_of(MASSES), 2, 1, 2);
    let text = csv_text(&r);
    let mut reader = csv::Reader::from_reader(text.as_bytes());
    let header: Vec<String> = reader.headers().unwrap().iter().map(String::from).collect();
    let mut expected: Vec<String> = [
        "run",
        "seed",
        "initial.x1",
        "reference.velocity",
        "robot.shell_mass",
        "success",
        "failure",
        "reason",
    ]
    .map(String::from)
    .to_vec();
    // Every metric of the table, the 3D path metrics too (empty cells here).
    expected.extend(
        spherebot_sim::metrics::METRICS
            .iter()
            .map(|m| m.name.to_string()),
    );
    expected.push(spherebot_sim::metrics::DIVERGED.to_string());
    assert_eq!(header, expected);
    let rows: Vec<csv::StringRecord> = reader.records().map(Result::unwrap).collect();
    assert_eq!(rows.len(), 2);
    for (i, row) in rows.iter().enumerate() {
        assert_eq!(&row[0], i.to_string());
        // The sampled value, read back exactly.
        let mass: f64 = row[4].parse().unwrap();
        assert_eq!(mass, float(&r.runs[i].values[2]));
        assert!((2.4..3.6).contains(&mass));
        assert_eq!(&row[5], "true", "{row:?}");
        assert_eq!(&row[6], "");
        assert_eq!(&row[7], "");
        // iae_x1 is a number, xi estimates present for UESMC, diverged false.
        assert!(row[8].parse::<f64>().unwrap() > 0.0);
        assert_eq!(row.iter().next_back(), Some("false"));
    }
}

/// 10 000 draws, one per run index, so the test also covers the seeding of
/// runs. Bounds are 5 standard errors (a false alarm has probability < 1e-6,
/// and the draws are fixed by the seed anyway): for the mean of U[lo, hi),
/// (hi − lo)/√12/√n; for the mean of N(μ, σ), σ/√n; for the sample std,
/// σ/√(2(n − 1)); for a choice's frequency p, √(p(1 − p)/n).
#[test]
fn distributions_have_their_moments() {
    let sweep = sweep_of(MASSES);
    let n = 10_000;
    let draws: Vec<Vec<Value>> = (0..n).map(|i| sweep.sample(42, i)).collect();
    let column = |k: usize| -> Vec<f64> { draws.iter().map(|d| float(&d[k])).collect() };
    let mean = |v: &[f64]| v.iter().sum::<f64>() / v.len() as f64;
    let nf = n as f64;

    // robot.shell_mass ~ U[2.4, 3.6).
    let u = column(2);
    assert!(u.iter().all(|x| (2.4..3.6).contains(x)));
    let se = 1.2 / 12f64.sqrt() / nf.sqrt();
    assert!((mean(&u) - 3.0).abs() < 5.0 * se, "{}", mean(&u));
    // It fills the interval: both tenths at the ends are visited.
    assert!(u.iter().any(|&x| x < 2.52) && u.iter().any(|&x| x > 3.48));

    // initial.x1 ~ N(0.1, 0.02).
    let z = column(0);
    let m = mean(&z);
    let sd = (z.iter().map(|x| (x - m).powi(2)).sum::<f64>() / (nf - 1.0)).sqrt();
    assert!((m - 0.1).abs() < 5.0 * 0.02 / nf.sqrt(), "mean {m}");
    assert!(
        (sd - 0.02).abs() < 5.0 * 0.02 / (2.0 * (nf - 1.0)).sqrt(),
        "std {sd}"
    );
    // About 68.27 % within one std.
    let inside = z.iter().filter(|x| (*x - 0.1).abs() < 0.02).count() as f64 / nf;
    let p = 0.682_689;
    assert!(
        (inside - p).abs() < 5.0 * (p * (1.0 - p) / nf).sqrt(),
        "{inside}"
    );

    // reference.velocity: each choice a third of the time.
    let c = column(1);
    for value in [0.3, 0.5, 0.7] {
        let f = c.iter().filter(|x| **x == value).count() as f64 / nf;
        let p = 1.0 / 3.0;
        assert!(
            (f - p).abs() < 5.0 * (p * (1.0 - p) / nf).sqrt(),
            "{value}: {f}"
        );
    }
    assert!(c.iter().all(|x| [0.3, 0.5, 0.7].contains(x)));
}

/// Linear interpolation between closest ranks (type 7): rank h = (n − 1)·p.
#[test]
fn percentiles_by_hand() {
    let x = [1.0, 2.0, 3.0, 4.0, 5.0];
    // h = 4·0.05 = 0.2 → 1 + 0.2·1; h = 2 → 3; h = 3.8 → 4 + 0.8·1.
    assert!((percentile(&x, 5.0) - 1.2).abs() < 1e-12);
    assert_eq!(percentile(&x, 50.0), 3.0);
    assert!((percentile(&x, 95.0) - 4.8).abs() < 1e-12);
    assert_eq!(percentile(&x, 0.0), 1.0);
    assert_eq!(percentile(&x, 100.0), 5.0);
    // Two values: h = 0.05, 0.5, 0.95 of the gap.
    let y = [10.0, 20.0];
    assert!((percentile(&y, 5.0) - 10.5).abs() < 1e-12);
    assert_eq!(percentile(&y, 50.0), 15.0);
    assert!((percentile(&y, 95.0) - 19.5).abs() < 1e-12);
    assert_eq!(percentile(&[7.0], 95.0), 7.0);
    assert!(percentile(&[], 50.0).is_nan());

    // stats sorts, skips non-finite values and counts the rest.
    let s = stats([4.0, f64::NAN, 1.0, 3.0, 2.0, f64::INFINITY]).unwrap();
    assert_eq!((s.min, s.max, s.count), (1.0, 4.0, 4));
    assert_eq!(s.mean, 2.5);
    // h = 3·0.05 = 0.15 → 1.15; h = 1.5 → 2.5; h = 2.85 → 3.85.
    assert!((s.p5 - 1.15).abs() < 1e-12 && s.p50 == 2.5 && (s.p95 - 3.85).abs() < 1e-12);
    assert_eq!(stats([f64::NAN]), None);
}

#[test]
fn a_bad_sweep_table_is_one_line_naming_the_key() {
    let cases = [
        (
            r#""robot.shell_mass" = { uniform = [3.6, 2.4] }"#,
            "robot.shell_mass",
            "lo must not exceed hi",
        ),
        (
            r#""initial.x1" = { normal = [0.1, -0.02] }"#,
            "initial.x1",
            "std must not be negative",
        ),
        (
            r#""initial.x1" = { gaussian = [0.1, 0.02] }"#,
            "initial.x1",
            "unknown distribution \"gaussian\" (valid: uniform, normal, integer, choice)",
        ),
        (
            r#""initial.x1" = { uniform = [0.1] }"#,
            "initial.x1",
            "uniform must be [lo, hi]",
        ),
        (
            r#""initial.x1" = { uniform = [0.0, 1.0], normal = [0.0, 1.0] }"#,
            "initial.x1",
            "one-key table",
        ),
        (r#""initial.x1" = 0.3"#, "initial.x1", "one-key table"),
        (
            r#""initial.x1" = { choice = [] }"#,
            "initial.x1",
            "non-empty array",
        ),
        (
            r#""robot.shell_masss" = { uniform = [2.4, 3.6] }"#,
            "robot.shell_masss",
            "robot.shell_masss: unknown key",
        ),
        (
            r#""robot.shell_mass" = { uniform = [-2.0, -1.0] }"#,
            "robot.shell_mass",
            "the scenario rejects the value -2.0: robot.shell_mass: must be positive",
        ),
        // Every value of the support is checked, not only the centre (1.0
        // is a valid ζ(0); 2.0 is not).
        (
            r#""initial.x3" = { uniform = [0.0, 2.0] }"#,
            "initial.x3",
            "rejects the value 2.0: initial.x3: pendulum angle must be inside",
        ),
        // A normal's support stands as mean ± 6 std: 3 − 6·1 < 0.
        (
            r#""robot.shell_mass" = { normal = [3.0, 1.0] }"#,
            "robot.shell_mass",
            "rejects the value -3.0: robot.shell_mass: must be positive",
        ),
        (
            r#""controller.kind" = { choice = ["uesmc", "lqr"] }"#,
            "controller.kind",
            "rejects the value \"lqr\": controller.kind: unknown controller",
        ),
        (
            r#""initial.x3" = { integer = [0, 2] }"#,
            "initial.x3",
            "rejects the value 2: initial.x3: pendulum angle must be inside",
        ),
        (
            r#""name.x" = { uniform = [0.0, 1.0] }"#,
            "name.x",
            "name is \"sweep-test\", not a table",
        ),
    ];
    for (table, key, message) in cases {
        let e = Sweep::from_toml_str(&scenario(table))
            .expect_err(table)
            .to_string();
        assert!(!e.contains('\n'), "{e}");
        assert!(e.starts_with(&format!("[sweep] \"{key}\": ")), "{e}");
        assert!(e.contains(message), "{table}: {e}");
    }
}

#[test]
fn other_errors_name_their_key_too() {
    let no_table = scenario("").replace("[sweep]", "");
    let e = Sweep::from_toml_str(&no_table).unwrap_err().to_string();
    assert!(e.starts_with("no [sweep] table"), "{e}");
    let e = Sweep::from_toml_str(&scenario("")).unwrap_err().to_string();
    assert!(e.starts_with("[sweep] is empty"), "{e}");
    // An error outside [sweep] keeps the file's line.
    let bad_base = scenario(MASSES).replace("duration = 0.5", "duration = -1.0");
    let e = Sweep::from_toml_str(&bad_base).unwrap_err().to_string();
    assert_eq!(e, "line 3: duration: must be positive (got -1)");
    // Fixing a swept key on the command line is refused.
    let e = sweep_of(MASSES)
        .with_fixed("robot.shell_mass", Value::Float(3.0))
        .unwrap_err()
        .to_string();
    assert!(
        e.starts_with("[sweep] \"robot.shell_mass\": is swept"),
        "{e}"
    );
    let fixed = sweep_of(MASSES)
        .with_fixed("controller.kind", Value::String("pid".into()))
        .unwrap();
    assert_eq!(
        fixed.central().controller.kind,
        spherebot_sim::scenario::ControllerKind::Pid
    );
}

#[test]
fn unquoted_dotted_keys_and_array_indices_work() {
    let sweep = sweep_of(
        r#"robot.shell_mass = { uniform = [2.4, 3.6] }
robot.pendulum_mass = { uniform = [7.0, 9.0] }"#,
    );
    let keys: Vec<&str> = sweep.parameters().iter().map(|p| p.key.as_str()).collect();
    assert_eq!(keys, ["robot.pendulum_mass", "robot.shell_mass"]);
    let text = scenario("").replace(
        "[sweep]",
        "[disturbance]\nrolling_friction = [[0.0, 0.5], [6.0, 0.5]]\n[sweep]",
    );
    let text = format!("{text}\n\"disturbance.rolling_friction.1.1\" = {{ choice = [0.25] }}");
    let s = Sweep::from_toml_str(&text).unwrap();
    let sc = s.scenario(&s.sample(1, 0)).unwrap();
    assert_eq!(sc.rolling_friction.at(10.0), 0.25);
}

/// Four 0.5 s runs, one started with ζ̇ = 60 rad/s: its pendulum passes
/// π/2 within a few hundredths of a second, the others balance.
#[test]
fn a_diverging_run_is_a_failed_row_and_the_sweep_completes() {
    let sweep = sweep_of(
        r#""robot.shell_mass" = { uniform = [2.7, 3.3] }
"initial.x4" = { choice = [0.0, 0.0, 0.0, 60.0] }"#,
    );
    let huge = |seed: u64, i: u64| sweep.sample(seed, i)[0] == Value::Float(60.0);
    // The first seed whose four runs draw 60 exactly once.
    let seed = (1..)
        .find(|&s| (0..4).filter(|&i| huge(s, i)).count() == 1)
        .unwrap();
    let result = run_in_pool(&sweep, 4, seed, 2);
    assert_eq!(result.completed(), 4);
    assert!(!result.interrupted());
    for r in &result.runs {
        if huge(seed, r.index) {
            assert!(!r.success());
            assert!(
                r.reason().starts_with("diverged at t = ") && r.reason().contains("x3"),
                "{}",
                r.reason()
            );
        } else {
            assert!(r.success(), "run {}: {}", r.index, r.reason());
        }
    }
    let dir = std::env::temp_dir().join(format!("spherebot-sweep-test-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("summary.json");
    spherebot_sim::output::write_json_file(&result.summary_json(), &path).unwrap();
    let j: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&path).unwrap()).unwrap();
    std::fs::remove_dir_all(&dir).unwrap();
    let csv = csv_text(&result);

    assert_eq!(j["success_rate"], 0.75);
    assert_eq!(j["requested"], 4);
    assert_eq!(j["completed"], 4);
    assert_eq!(j["interrupted"], false);
    assert_eq!(j["succeeded"], 3);
    let failures = j["failures"].as_object().unwrap();
    assert_eq!(failures.len(), 1);
    assert!(failures.keys().next().unwrap().starts_with("diverged: x3"));
    let iae = &j["metrics"]["iae_x1"];
    // Statistics are over the 3 successful runs only.
    assert_eq!(iae["count"], 3);
    assert_eq!(j["metrics_over"], "successful runs");
    let (p5, p50, p95) = (
        iae["p5"].as_f64().unwrap(),
        iae["p50"].as_f64().unwrap(),
        iae["p95"].as_f64().unwrap(),
    );
    assert!(iae["min"].as_f64().unwrap() <= p5 && p5 <= p50 && p50 <= p95);
    assert!(p95 <= iae["max"].as_f64().unwrap());
    assert!(j["metrics"].get("diverged").is_none());
    let mass = &j["swept"]["robot.shell_mass"];
    assert_eq!(mass["distribution"], "uniform = [2.7, 3.3]");
    assert_eq!(mass["count"], 4);
    assert!(mass["min"].as_f64().unwrap() >= 2.7 && mass["max"].as_f64().unwrap() < 3.3);

    let mut reader = csv::Reader::from_reader(csv.as_bytes());
    let rows: Vec<csv::StringRecord> = reader.records().map(Result::unwrap).collect();
    let failed: Vec<&csv::StringRecord> = rows.iter().filter(|r| &r[4] == "false").collect();
    assert_eq!(failed.len(), 1);
    assert_eq!(&failed[0][2], "60.0");
    // success, failure (the kind), reason; diverged, the last column, repeats the reason.
    assert!(failed[0][5].starts_with("diverged: x3"), "{failed:?}");
    assert!(failed[0][6].starts_with("diverged at t = "));
    assert_eq!(failed[0].iter().next_back(), Some(&failed[0][6]));
}

#[test]
fn a_stop_keeps_what_finished() {
    let sweep = sweep_of(MASSES);
    let stop = AtomicBool::new(false);
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build()
        .unwrap();
    let result = pool.install(|| {
        run_sweep(&sweep, 5, 1, &stop, &|done| {
            if done == 2 {
                stop.store(true, Ordering::SeqCst);
            }
        })
    });
    assert_eq!(result.completed(), 2);
    assert!(result.interrupted());
    let j = result.summary_json();
    assert_eq!(j["completed"], 2);
    assert_eq!(j["requested"], 5);
    assert_eq!(j["interrupted"], true);
    assert_eq!(j["metrics"]["iae_x1"]["count"], 2);
    assert_eq!(csv_text(&result).lines().count(), 3);
}

/// The path metrics of the metric table in a sweep: a 3D sweep's runs.csv
/// has them in every row, equal to the run's own metrics (and consistent
/// as a path), and summary.json has their statistics; the same sweep on
/// the decoupled plant leaves the cells empty and the statistics null.
#[test]
fn the_path_metrics_are_columns_and_statistics_of_a_3d_sweep() {
    let text = |kind: &str| {
        format!(
            "name = \"sweep-3d\"\nduration = 0.5\n[controller]\nkind = \"uesmc\"\ngains = \"corrected\"\n\
             [plant]\nkind = \"{kind}\"\n[sweep]\n\"initial.x1\" = {{ uniform = [0.05, 0.1] }}\n"
        )
    };
    let columns = |r: &SweepResult| -> (Vec<String>, Vec<csv::StringRecord>) {
        let text = csv_text(r);
        let mut reader = csv::Reader::from_reader(text.as_bytes());
        let header = reader.headers().unwrap().iter().map(String::from).collect();
        (header, reader.records().map(Result::unwrap).collect())
    };
    // Path-following metrics are null without [guidance] (tests/guidance.rs).
    let paths: Vec<&str> = spherebot_sim::metrics::METRICS
        .iter()
        .filter(|m| m.path && !m.guided)
        .map(|m| m.name)
        .collect();
    assert_eq!(paths.len(), 8);
    let three = run_in_pool(&Sweep::from_toml_str(&text("3d")).unwrap(), 3, 2, 2);
    let flat = run_in_pool(&Sweep::from_toml_str(&text("decoupled")).unwrap(), 3, 2, 2);
    let (h3, rows3) = columns(&three);
    let (h2, rows2) = columns(&flat);
    assert_eq!(h3, h2);
    let summary3 = three.summary_json();
    let summary2 = flat.summary_json();
    for name in &paths {
        let c = h3.iter().position(|h| h == name).unwrap();
        if name.ends_with("_after_6s") {
            // Null for these 0.5 s runs, by definition: empty cells everywhere.
            assert!(
                rows3.iter().chain(&rows2).all(|r| r[c].is_empty()),
                "{name}"
            );
            continue;
        }
        for (i, row) in rows3.iter().enumerate() {
            let v: f64 = row[c]
                .parse()
                .unwrap_or_else(|_| panic!("{name}: {:?}", &row[c]));
            let m = three.runs[i].metrics.as_ref().unwrap();
            let json = serde_json::to_value(m).unwrap();
            assert_eq!(json[*name].as_f64(), Some(v), "{name}");
            assert_eq!(&rows2[i][c], "", "{name} on the decoupled plant");
        }
        assert_eq!(summary3["metrics"][*name]["count"], 3, "{name}");
        assert!(summary2["metrics"][*name]["p50"].is_null(), "{name}");
        assert_eq!(summary2["metrics"][*name]["count"], 0, "{name}");
    }
    // Invariants of a path: |y − y(0)| ≤ the path's length, |ψ(end)| ≤ max |ψ|,
    // the drift per metre times the length is the final heading; the shaft
    // starts tilted by x1(0) ∈ [0.05, 0.1).
    for (i, r) in three.runs.iter().enumerate() {
        let p = r.metrics.as_ref().unwrap().path.unwrap();
        assert!(p.path_length > 0.0, "run {i}");
        assert!(p.lateral_deviation_max <= p.path_length, "run {i}: {p:?}");
        assert!(
            p.lateral_deviation_final.abs() <= p.lateral_deviation_max,
            "run {i}"
        );
        assert!(p.heading_final.abs() <= p.heading_max, "run {i}");
        let drift = p.heading_drift_per_metre * p.path_length - p.heading_final;
        assert!(drift.abs() <= 1e-15, "run {i}");
        assert!(p.tilt_max >= 0.05, "run {i}: {}", p.tilt_max);
    }
}
