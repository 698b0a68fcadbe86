//! `spherebot sweep` as a user runs it: the files it writes, its progress
//! lines on a non-terminal stderr, its exit codes and one-line errors.

mod common;

use common::{binary, partial_files, spherebot_in, stderr, temp_dir};
use std::io::BufRead;
use std::path::Path;
use std::process::Command;

/// 0.5 s runs; a quarter of them start with ζ̇ = 60 rad/s and diverge.
const SHORT: &str = r#"
name = "short-sweep"
duration = 0.5

[initial]
x1 = 0.1

[controller]
kind = "uesmc"
gains = "corrected"

[sweep]
"robot.shell_mass" = { uniform = [2.4, 3.6] }
"initial.x4" = { choice = [0.0, 0.0, 0.0, 60.0] }
"#;

#[test]
fn a_short_sweep_writes_csv_summary_and_figures() {
    let dir = temp_dir("ok");
    std::fs::write(dir.join("short.toml"), SHORT).unwrap();
    let out = spherebot_in(
        &dir,
        &[
            "sweep",
            "--scenario",
            "short.toml",
            "--runs",
            "10",
            "--seed",
            "3",
            "--out",
            "result",
        ],
    );
    assert!(out.status.success(), "{out:?}");
    let err = stderr(&out);
    // Not a terminal: a start line and plain progress lines, no error.
    assert!(
        err.starts_with("sweep: 10 runs of short-sweep on "),
        "{err}"
    );
    assert!(err.contains("sweep: 10/10 runs, "), "{err}");
    assert!(err.contains(" elapsed, ETA "), "{err}");
    assert!(!err.contains("error"), "{err}");
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        stdout.starts_with("sweep short-sweep: 10 of 10 runs, "),
        "{stdout}"
    );

    let result = dir.join("result");
    let csv = std::fs::read_to_string(result.join("runs.csv")).unwrap();
    let lines: Vec<&str> = csv.lines().collect();
    assert_eq!(lines.len(), 11, "{csv}");
    assert!(
        lines[0].starts_with("run,seed,initial.x4,robot.shell_mass,success,failure,reason,iae_x1,"),
        "{}",
        lines[0]
    );
    let failed = lines[1..].iter().filter(|l| l.contains(",false,")).count();
    let huge = lines[1..].iter().filter(|l| l.contains(",60.0,")).count();
    assert_eq!(failed, huge, "{csv}");

    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(result.join("summary.json")).unwrap())
            .unwrap();
    assert_eq!(summary["requested"], 10);
    assert_eq!(summary["completed"], 10);
    assert_eq!(summary["interrupted"], false);
    let rate = summary["success_rate"].as_f64().unwrap();
    assert_eq!(rate, (10 - failed) as f64 / 10.0);
    assert!(summary["metrics"]["iae_x1"]["p50"].is_number());
    assert!(summary["swept"]["robot.shell_mass"]["p95"].is_number());

    for stem in [
        "hist_iae_x1",
        "hist_max_abs_e6_after_6s",
        "hist_x1_final",
        "scatter_robot.shell_mass",
        "scatter_initial.x4",
    ] {
        for ext in ["png", "svg"] {
            let path = result.join("figures").join(format!("{stem}.{ext}"));
            let size = std::fs::metadata(&path).map_or(0, |m| m.len());
            assert!(size > 1000, "{} ({size} bytes)", path.display());
        }
    }
    // The PNG is a real image of the stated size.
    let png = std::fs::File::open(result.join("figures/hist_iae_x1.png")).unwrap();
    let reader = png::Decoder::new(std::io::BufReader::new(png))
        .read_info()
        .unwrap();
    assert_eq!(
        (reader.info().width, reader.info().height),
        spherebot_plot::sweep::SWEEP_SIZE
    );

    // The same seed gives the same file.
    let again = spherebot_in(
        &dir,
        &[
            "sweep",
            "--scenario",
            "short.toml",
            "--runs",
            "10",
            "--seed",
            "3",
            "--out",
            "again",
        ],
    );
    assert!(again.status.success(), "{again:?}");
    assert_eq!(
        std::fs::read_to_string(dir.join("again/runs.csv")).unwrap(),
        csv
    );
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn the_default_output_is_named_after_the_scenario() {
    let dir = temp_dir("default");
    std::fs::write(dir.join("short.toml"), SHORT).unwrap();
    let out = spherebot_in(&dir, &["sweep", "--scenario", "short.toml", "--runs", "1"]);
    assert!(out.status.success(), "{out:?}");
    assert!(dir.join("out/sweep-short-sweep/runs.csv").is_file());
    assert!(dir.join("out/sweep-short-sweep/summary.json").is_file());
    std::fs::remove_dir_all(&dir).unwrap();
}

/// Each error is one line `error: ...` naming the file and the key, exit
/// code 1, and nothing is run or written.
#[test]
fn errors_are_one_line_before_any_run() {
    let dir = temp_dir("errors");
    let cases: [(&str, &[&str], &str); 5] = [
        (
            r#""robot.shell_mass" = { uniform = [3.6, 2.4] }"#,
            &[],
            "bad.toml: [sweep] \"robot.shell_mass\": uniform: lo must not exceed hi (got uniform = [3.6, 2.4])",
        ),
        (
            r#""robot.shell_mas" = { uniform = [2.4, 3.6] }"#,
            &[],
            "bad.toml: [sweep] \"robot.shell_mas\": uniform = [2.4, 3.6]: the scenario rejects the value 2.4: robot.shell_mas: unknown key",
        ),
        (
            r#""initial.x1" = { lognormal = [0.1, 0.02] }"#,
            &[],
            "bad.toml: [sweep] \"initial.x1\": unknown distribution \"lognormal\"",
        ),
        (
            r#""controller.kind" = { choice = ["uesmc", "pid"] }"#,
            &["--controller", "nnsmc"],
            "--controller with bad.toml: [sweep] \"controller.kind\": is swept",
        ),
        (
            r#""initial.x1" = { normal = [0.1, 0.02] }"#,
            &["--runs", "0"],
            "--runs",
        ),
    ];
    for (table, extra, expected) in cases {
        let text = SHORT.replace(r#""initial.x4" = { choice = [0.0, 0.0, 0.0, 60.0] }"#, "");
        let text = text.replace(r#""robot.shell_mass" = { uniform = [2.4, 3.6] }"#, table);
        std::fs::write(dir.join("bad.toml"), text).unwrap();
        let mut args = vec!["sweep", "--scenario", "bad.toml", "--out", "never"];
        if !extra.contains(&"--runs") {
            args.extend(["--runs", "3"]);
        }
        args.extend(extra);
        let out = spherebot_in(&dir, &args);
        assert_eq!(out.status.code(), Some(1), "{table}: {out:?}");
        let err = stderr(&out);
        assert_eq!(err.lines().count(), 1, "{err}");
        assert!(err.starts_with("error: "), "{err}");
        assert!(err.contains(expected), "{table}: {err}");
        assert!(!dir.join("never").exists(), "{table}: wrote output");
    }
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn sweep_is_listed_among_the_commands() {
    let dir = temp_dir("help");
    let out = spherebot_in(&dir, &[]);
    assert_eq!(out.status.code(), Some(1));
    assert!(
        stderr(&out).contains("commands: simulate, reproduce, sweep"),
        "{out:?}"
    );
    let help = spherebot_in(&dir, &["sweep", "--help"]);
    assert!(help.status.success());
    let text = String::from_utf8_lossy(&help.stdout);
    for word in [
        "--scenario",
        "--runs",
        "--seed",
        "--out",
        "--controller",
        "--gains",
        "Ctrl-C",
    ] {
        assert!(text.contains(word), "{word}: {text}");
    }
    std::fs::remove_dir_all(&dir).unwrap();
}

/// A sweep that cannot finish before it is interrupted: 10⁶ runs of 5 s.
fn endless_sweep(dir: &Path, out: &str) -> std::process::Child {
    let text = SHORT
        .replace("duration = 0.5", "duration = 5.0")
        .replace(r#""initial.x4" = { choice = [0.0, 0.0, 0.0, 60.0] }"#, "");
    std::fs::write(dir.join("long.toml"), text).unwrap();
    binary()
        .args([
            "sweep",
            "--scenario",
            "long.toml",
            "--runs",
            "1000000",
            "--out",
            out,
        ])
        .current_dir(dir)
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap()
}

/// Reads stderr lines until one starts with `prefix` (the lines read are
/// kept in `seen`); panics if stderr ends first.
fn wait_for(lines: &mut impl Iterator<Item = String>, prefix: &str, seen: &mut Vec<String>) {
    for line in lines.by_ref() {
        let found = line.starts_with(prefix);
        seen.push(line);
        if found {
            return;
        }
    }
    panic!("stderr ended without {prefix:?}: {seen:?}");
}

fn interrupt(child: &std::process::Child) {
    send(child, "-INT");
}

/// Sends `signal` (`-INT`, `-TERM`) to `child`.
fn send(child: &std::process::Child, signal: &str) {
    let killed = Command::new("kill")
        .args([signal, &child.id().to_string()])
        .status()
        .unwrap();
    assert!(killed.success());
}

/// runs.csv and summary.json of `dir` agree: as many rows as runs completed.
fn consistent(dir: &Path) -> serde_json::Value {
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("summary.json")).unwrap()).unwrap();
    let mut reader = csv::Reader::from_path(dir.join("runs.csv")).unwrap();
    let width = reader.headers().unwrap().len();
    let rows: Vec<csv::StringRecord> = reader.records().map(Result::unwrap).collect();
    assert!(rows.iter().all(|r| r.len() == width));
    assert_eq!(rows.len() as u64, summary["completed"].as_u64().unwrap());
    summary
}

/// SIGINT (Ctrl-C) during a sweep: the runs not yet started are skipped, the
/// files hold what finished, marked interrupted, and the exit code is 130.
/// The signal is sent once the sweep says it has started (its handler is
/// set by then), and 10⁶ runs of 5 s cannot finish first: no timing.
#[cfg(unix)]
#[test]
fn ctrl_c_writes_what_finished() {
    let dir = temp_dir("interrupt");
    let mut child = endless_sweep(&dir, "result");
    let err = std::io::BufReader::new(child.stderr.take().unwrap());
    let mut lines = err.lines().map_while(Result::ok);
    let mut seen = Vec::new();
    wait_for(&mut lines, "sweep: 1000000 runs of short-sweep", &mut seen);
    interrupt(&child);
    seen.extend(lines);
    let status = child.wait().unwrap();
    assert_eq!(status.code(), Some(130), "{seen:?}");
    let err = seen.join("\n");
    assert!(
        err.contains("sweep: Ctrl-C: finishing the runs in progress"),
        "{err}"
    );
    assert!(err.contains("sweep: interrupted: "), "{err}");

    let summary = consistent(&dir.join("result"));
    assert_eq!(summary["interrupted"], true);
    assert_eq!(summary["requested"], 1_000_000);
    assert!(summary["completed"].as_u64().unwrap() < 1_000_000);
    assert!(summary["note"].as_str().unwrap().starts_with("interrupted"));
    assert!(partial_files(&dir).is_empty(), "{:?}", partial_files(&dir));
    std::fs::remove_dir_all(&dir).unwrap();
}

/// SIGTERM (what Slurm sends at a job's time limit, and `kill`) used to
/// kill a sweep at once, leaving its hidden `.partial` files: it is taken
/// as a Ctrl-C, so what finished is written, marked interrupted, exit 130,
/// and no temporary file is left.
#[cfg(unix)]
#[test]
fn sigterm_leaves_no_partial_files() {
    let dir = temp_dir("sigterm");
    let mut child = endless_sweep(&dir, "result");
    let err = std::io::BufReader::new(child.stderr.take().unwrap());
    let mut lines = err.lines().map_while(Result::ok);
    let mut seen = Vec::new();
    wait_for(&mut lines, "sweep: 1000000 runs of short-sweep", &mut seen);
    send(&child, "-TERM");
    seen.extend(lines);
    let status = child.wait().unwrap();
    assert_eq!(status.code(), Some(130), "{seen:?}");
    let summary = consistent(&dir.join("result"));
    assert_eq!(summary["interrupted"], true);
    assert!(partial_files(&dir).is_empty(), "{:?}", partial_files(&dir));
    std::fs::remove_dir_all(&dir).unwrap();
}

/// A second Ctrl-C quits at once: whatever it interrupts, every file in the
/// folder is complete — the previous sweep's, or (if the first Ctrl-C's
/// writing was already done) the new one's — and runs.csv agrees with
/// summary.json; nothing half-written is left.
#[cfg(unix)]
#[test]
fn a_second_ctrl_c_leaves_complete_files_only() {
    let dir = temp_dir("interrupt-twice");
    std::fs::write(dir.join("short.toml"), SHORT).unwrap();
    let first = spherebot_in(
        &dir,
        &[
            "sweep",
            "--scenario",
            "short.toml",
            "--runs",
            "4",
            "--out",
            "result",
        ],
    );
    assert!(first.status.success(), "{first:?}");
    let mut child = endless_sweep(&dir, "result");
    let err = std::io::BufReader::new(child.stderr.take().unwrap());
    let mut lines = err.lines().map_while(Result::ok);
    let mut seen = Vec::new();
    wait_for(&mut lines, "sweep: 1000000 runs of short-sweep", &mut seen);
    interrupt(&child);
    wait_for(&mut lines, "sweep: Ctrl-C: finishing", &mut seen);
    interrupt(&child);
    seen.extend(lines);
    let status = child.wait().unwrap();
    assert_eq!(status.code(), Some(130), "{seen:?}");
    let summary = consistent(&dir.join("result"));
    let requested = summary["requested"].as_u64().unwrap();
    assert!(requested == 4 || requested == 1_000_000, "{summary}");
    assert!(partial_files(&dir).is_empty(), "{:?}", partial_files(&dir));
    std::fs::remove_dir_all(&dir).unwrap();
}

/// Two processes cannot write one folder: the second gets one line naming
/// the first, exit 1, and the first is not disturbed.
#[cfg(unix)]
#[test]
fn a_locked_output_folder_names_its_holder() {
    let dir = temp_dir("lock");
    let mut child = endless_sweep(&dir, "result");
    let err = std::io::BufReader::new(child.stderr.take().unwrap());
    let mut lines = err.lines().map_while(Result::ok);
    let mut seen = Vec::new();
    wait_for(&mut lines, "sweep: 1000000 runs of short-sweep", &mut seen);
    std::fs::write(dir.join("short.toml"), SHORT).unwrap();
    let second = spherebot_in(
        &dir,
        &[
            "sweep",
            "--scenario",
            "short.toml",
            "--runs",
            "2",
            "--out",
            "result",
        ],
    );
    let third = spherebot_in(
        &dir,
        &["simulate", "--scenario", "short.toml", "--out", "result"],
    );
    interrupt(&child);
    seen.extend(lines);
    assert_eq!(child.wait().unwrap().code(), Some(130), "{seen:?}");
    // simulate runs the file without its [sweep] table, and says so first.
    assert!(stderr(&third).starts_with("note: short.toml: the [sweep] table is ignored"));
    for out in [second, third] {
        assert_eq!(out.status.code(), Some(1), "{out:?}");
        let err = stderr(&out);
        let err = err
            .lines()
            .filter(|l| !l.starts_with("note: "))
            .collect::<Vec<_>>()
            .join("\n");
        assert_eq!(err.lines().count(), 1, "{err}");
        let holder = format!("spherebot sweep (pid {})", child.id());
        assert!(
            err.starts_with("error: result is in use by ") && err.contains(&holder),
            "{err}"
        );
    }
    consistent(&dir.join("result"));
    std::fs::remove_dir_all(&dir).unwrap();
}

/// Three shards of a sweep, merged, are the unsharded sweep byte for byte
/// (runs.csv and summary.json), whatever order the shards are given in.
#[test]
fn three_shards_merge_into_the_unsharded_sweep() {
    let dir = temp_dir("shards");
    std::fs::write(dir.join("short.toml"), SHORT).unwrap();
    let sweep = |extra: &[&str], out: &str| {
        let mut args = vec![
            "sweep",
            "--scenario",
            "short.toml",
            "--runs",
            "11",
            "--seed",
            "5",
            "--out",
            out,
        ];
        args.extend(extra);
        let o = spherebot_in(&dir, &args);
        assert!(o.status.success(), "{o:?}");
    };
    sweep(&[], "whole");
    for k in 1..=3 {
        sweep(&["--shard", &format!("{k}/3")], &format!("shard{k}"));
    }
    let shard2: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("shard2/summary.json")).unwrap())
            .unwrap();
    // Shard 2 of 3 among runs 0..11: runs 1, 4, 7, 10.
    assert_eq!(shard2["requested"], 4);
    assert_eq!(shard2["shard"]["index"], 2);
    let merged = spherebot_in(
        &dir,
        &[
            "sweep-merge",
            "shard3",
            "shard1",
            "shard2",
            "--out",
            "merged",
        ],
    );
    assert!(merged.status.success(), "{merged:?}");
    for file in ["runs.csv", "summary.json"] {
        let a = std::fs::read(dir.join("whole").join(file)).unwrap();
        let b = std::fs::read(dir.join("merged").join(file)).unwrap();
        assert!(a == b, "{file} differs");
    }
    assert!(dir.join("merged/figures/hist_iae_x1.png").exists());
    assert!(!dir.join("merged/figures/scatter_old.key.png").exists());
    // A missing shard is one line, and nothing is written.
    let missing = spherebot_in(&dir, &["sweep-merge", "shard1", "shard3", "--out", "bad"]);
    assert_eq!(missing.status.code(), Some(1));
    assert!(
        stderr(&missing).contains("shards missing: 2/3"),
        "{missing:?}"
    );
    assert!(!dir.join("bad/runs.csv").exists());
    std::fs::remove_dir_all(&dir).unwrap();
}

/// A sweep whose statistics could not be held is refused before any run.
#[test]
fn a_sweep_too_large_to_summarise_is_refused_at_once() {
    let dir = temp_dir("huge");
    std::fs::write(dir.join("short.toml"), SHORT).unwrap();
    let out = spherebot_in(
        &dir,
        &[
            "sweep",
            "--scenario",
            "short.toml",
            "--runs",
            "100000000",
            "--out",
            "huge",
        ],
    );
    assert_eq!(out.status.code(), Some(1), "{out:?}");
    let err = stderr(&out);
    assert_eq!(err.lines().count(), 1, "{err}");
    assert!(err.starts_with("error: --runs 100000000: "), "{err}");
    assert!(!dir.join("huge").exists());
    std::fs::remove_dir_all(&dir).unwrap();
}

/// A sweep runs on the 3D plant like on the decoupled one: every run
/// succeeds, each with the mass it drew, and the runs differ (the drawn
/// pendulum mass reaches the 3D plant).
#[test]
fn a_sweep_runs_on_the_3d_plant() {
    let dir = temp_dir("sweep-3d");
    std::fs::write(
        dir.join("s.toml"),
        "name = \"s3d\"\nduration = 1.0\ncontrol_period = 1e-3\n\
         [plant]\nkind = \"3d\"\n[controller]\nkind = \"pid\"\n\
         [sweep]\n\"robot.pendulum_mass\" = { uniform = [7.6, 8.4] }\n",
    )
    .unwrap();
    let out = spherebot_in(
        &dir,
        &["sweep", "--scenario", "s.toml", "--runs", "3", "--out", "o"],
    );
    assert_eq!(out.status.code(), Some(0), "{out:?}");
    let csv = std::fs::read_to_string(dir.join("o/runs.csv")).unwrap();
    let mut reader = csv::Reader::from_reader(csv.as_bytes());
    let header = reader.headers().unwrap().clone();
    let col = |name: &str| header.iter().position(|h| h == name).unwrap();
    let (success, x1) = (col("success"), col("x1_final"));
    let finals: Vec<f64> = reader
        .records()
        .map(|r| {
            let r = r.unwrap();
            assert_eq!(&r[success], "true", "{r:?}");
            r[x1].parse().unwrap()
        })
        .collect();
    assert_eq!(finals.len(), 3);
    assert!(
        finals[0] != finals[1] && finals[1] != finals[2],
        "{finals:?}"
    );
    std::fs::remove_dir_all(&dir).unwrap();
}

/// `--threads` changes where the runs go, not what they give: runs.csv is
/// the same byte for byte on 1 thread and on 3.
#[test]
fn the_threads_do_not_change_the_runs() {
    let dir = temp_dir("threads");
    std::fs::write(dir.join("short.toml"), SHORT).unwrap();
    let mut csv = Vec::new();
    for threads in ["1", "3"] {
        let out = spherebot_in(
            &dir,
            &[
                "sweep",
                "--scenario",
                "short.toml",
                "--runs",
                "6",
                "--threads",
                threads,
                "--out",
                threads,
            ],
        );
        assert!(out.status.success(), "{out:?}");
        assert!(
            stderr(&out).contains(&format!(" on {threads} threads, seed 1")),
            "{}",
            stderr(&out)
        );
        csv.push(std::fs::read(dir.join(threads).join("runs.csv")).unwrap());
    }
    assert_eq!(csv[0], csv[1]);
    let zero = spherebot_in(
        &dir,
        &[
            "sweep",
            "--scenario",
            "short.toml",
            "--runs",
            "6",
            "--threads",
            "0",
        ],
    );
    assert_eq!(zero.status.code(), Some(1), "{zero:?}");
    assert!(stderr(&zero).contains("--threads"), "{}", stderr(&zero));
}

/// The numbers of a runs.csv, row by row (the text cells left out).
fn csv_numbers(path: &std::path::Path) -> Vec<Vec<f64>> {
    std::fs::read_to_string(path)
        .unwrap()
        .lines()
        .skip(1)
        .map(|l| l.split(',').filter_map(|c| c.parse::<f64>().ok()).collect())
        .collect()
}

/// `--engine batch` (the default) and `--engine scalar` give the same runs
/// to rounding (docs/PERFORMANCE.md: the lanes' sin/cos differ in the last
/// bits); a scenario the batch engine does not cover goes to the scalar
/// engine with one line on stderr; a wrong engine is refused.
#[test]
fn the_engines_agree_and_the_batch_engine_names_what_it_does_not_cover() {
    let dir = temp_dir("engines");
    std::fs::write(dir.join("short.toml"), SHORT).unwrap();
    for engine in ["batch", "scalar"] {
        let out = spherebot_in(
            &dir,
            &[
                "sweep",
                "--scenario",
                "short.toml",
                "--runs",
                "6",
                "--engine",
                engine,
                "--out",
                engine,
            ],
        );
        assert!(out.status.success(), "{out:?}");
        assert!(!stderr(&out).contains("does not cover"), "{}", stderr(&out));
    }
    let (batch, scalar) = (
        csv_numbers(&dir.join("batch").join("runs.csv")),
        csv_numbers(&dir.join("scalar").join("runs.csv")),
    );
    assert_eq!(batch.len(), 6);
    for (b, s) in batch.iter().zip(&scalar) {
        assert_eq!(b.len(), s.len());
        for (x, y) in b.iter().zip(s) {
            assert!(
                (x - y).abs() <= 1e-7 * x.abs().max(y.abs()).max(1e-9),
                "{x} vs {y}"
            );
        }
    }
    let three_d = format!("{SHORT}\n[plant]\nkind = \"3d\"\n");
    std::fs::write(dir.join("3d.toml"), three_d).unwrap();
    let out = spherebot_in(
        &dir,
        &[
            "sweep",
            "--scenario",
            "3d.toml",
            "--runs",
            "2",
            "--out",
            "3d",
            "--no-figures",
        ],
    );
    assert!(out.status.success(), "{out:?}");
    // The 3D plant runs in lanes too: no note.
    assert!(!stderr(&out).contains("does not cover"), "{}", stderr(&out));
    let opposing = format!("{SHORT}\n[disturbance]\nrolling_friction_opposes = true\n");
    std::fs::write(dir.join("opposing.toml"), opposing).unwrap();
    let out = spherebot_in(
        &dir,
        &[
            "sweep",
            "--scenario",
            "opposing.toml",
            "--runs",
            "2",
            "--out",
            "opposing",
            "--no-figures",
        ],
    );
    assert!(out.status.success(), "{out:?}");
    let notes = stderr(&out)
        .matches("the batch engine does not cover the opposing rolling friction")
        .count();
    assert_eq!(notes, 1, "{}", stderr(&out));
    let bad = spherebot_in(
        &dir,
        &[
            "sweep",
            "--scenario",
            "short.toml",
            "--runs",
            "1",
            "--engine",
            "simd",
        ],
    );
    assert_eq!(bad.status.code(), Some(1), "{bad:?}");
    assert!(stderr(&bad).contains("batch or scalar"), "{}", stderr(&bad));
    std::fs::remove_dir_all(&dir).unwrap();
}
