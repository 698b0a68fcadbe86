//! `spherebot sweep` as a user runs it: the files it writes, its progress
//! lines on a non-terminal stderr, its exit codes and one-line errors.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};
use std::sync::atomic::{AtomicUsize, Ordering};

/// A fresh directory in the temp directory, unique per process and call.
fn temp_dir(stem: &str) -> PathBuf {
    static COUNTER: AtomicUsize = AtomicUsize::new(0);
    let nanos = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0, |d| d.as_nanos());
    let dir = std::env::temp_dir().join(format!(
        "spherebot-sweep-{stem}-{}-{nanos}-{}",
        std::process::id(),
        COUNTER.fetch_add(1, Ordering::Relaxed)
    ));
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

fn spherebot_in(dir: &Path, args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_spherebot"))
        .args(args)
        .current_dir(dir)
        .output()
        .expect("the spherebot binary runs")
}

fn stderr(out: &Output) -> String {
    String::from_utf8_lossy(&out.stderr).into_owned()
}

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
        lines[0].starts_with("run,seed,initial.x4,robot.shell_mass,success,reason,iae_x1,"),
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
            "bad.toml: [sweep] \"robot.shell_mas\": uniform = [2.4, 3.6]: the scenario rejects the value 3.0: robot.shell_mas: unknown key",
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

/// SIGINT (Ctrl-C) during a sweep: the runs not yet started are skipped, the
/// files hold what finished, and the exit code is 130.
#[cfg(unix)]
#[test]
fn ctrl_c_writes_what_finished() {
    let dir = temp_dir("interrupt");
    // 400 runs of 5 s (about 15 ms each on one core): seconds of work.
    let text = SHORT
        .replace("duration = 0.5", "duration = 5.0")
        .replace(r#""initial.x4" = { choice = [0.0, 0.0, 0.0, 60.0] }"#, "");
    std::fs::write(dir.join("long.toml"), text).unwrap();
    let child = Command::new(env!("CARGO_BIN_EXE_spherebot"))
        .args([
            "sweep",
            "--scenario",
            "long.toml",
            "--runs",
            "400",
            "--out",
            "result",
        ])
        .current_dir(&dir)
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    // The figures folder is made just before the handler is set.
    let start = std::time::Instant::now();
    while !dir.join("result/figures").exists() && start.elapsed().as_secs() < 30 {
        std::thread::sleep(std::time::Duration::from_millis(10));
    }
    std::thread::sleep(std::time::Duration::from_millis(300));
    let killed = Command::new("kill")
        .args(["-INT", &child.id().to_string()])
        .status()
        .unwrap();
    assert!(killed.success());
    let out = child.wait_with_output().unwrap();
    assert_eq!(out.status.code(), Some(130), "{out:?}");
    let err = stderr(&out);
    assert!(
        err.contains("sweep: Ctrl-C: finishing the runs in progress"),
        "{err}"
    );
    assert!(err.contains("sweep: interrupted: "), "{err}");

    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("result/summary.json")).unwrap())
            .unwrap();
    assert_eq!(summary["interrupted"], true);
    assert_eq!(summary["requested"], 400);
    let completed = summary["completed"].as_u64().unwrap();
    assert!(completed < 400, "{summary}");
    let csv = std::fs::read_to_string(dir.join("result/runs.csv")).unwrap();
    assert_eq!(csv.lines().count() as u64, completed + 1);
    std::fs::remove_dir_all(&dir).unwrap();
}
