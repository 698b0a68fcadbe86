//! The built `spherebot` binary: a short open-loop run, the error format and
//! the help text.

mod common;

use common::{binary, partial_files, repo_file, spherebot, stderr_lines, unique_temp};
use std::path::Path;

const HEADER: &str = "t,x1,x2,x3,x4,x5,x6,x7,x8,tau_x,tau_y,xi_x,xi_y,xi_hat_x,xi_hat_y,x3d,x7d";

/// scenarios/open-loop.toml with its `duration` line replaced.
fn open_loop_with_duration(duration: f64) -> String {
    let text = std::fs::read_to_string(repo_file("scenarios/open-loop.toml")).unwrap();
    let mut replaced = 0;
    let lines: Vec<String> = text
        .lines()
        .map(|l| {
            if l.starts_with("duration") {
                replaced += 1;
                format!("duration = {duration}")
            } else {
                l.to_string()
            }
        })
        .collect();
    assert_eq!(replaced, 1, "open-loop.toml has one duration line");
    lines.join("\n")
}

#[test]
fn a_short_open_loop_run_writes_the_trajectory() {
    let scenario = unique_temp("open-loop.toml");
    std::fs::write(&scenario, open_loop_with_duration(0.5)).unwrap();
    let out_dir = unique_temp("out");
    let out = spherebot(&[
        "simulate",
        "--scenario",
        scenario.to_str().unwrap(),
        "--out",
        out_dir.to_str().unwrap(),
    ]);
    std::fs::remove_file(&scenario).unwrap();
    assert!(out.status.success(), "{out:?}");
    assert!(out.stderr.is_empty(), "{out:?}");
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(stdout.contains("51 rows"), "{stdout}");

    let csv_path = out_dir.join("trajectory.csv");
    let text = std::fs::read_to_string(&csv_path).unwrap();
    std::fs::remove_dir_all(&out_dir).unwrap();
    assert!(stdout.contains(&csv_path.display().to_string()), "{stdout}");
    let mut lines = text.lines();
    assert_eq!(lines.next(), Some(HEADER));
    let rows: Vec<Vec<f64>> = lines
        .map(|l| l.split(',').map(|v| v.parse().unwrap()).collect())
        .collect();
    // duration / output_period + 1 rows: t = 0, 0.01, ..., 0.5.
    assert_eq!(rows.len(), 51);
    assert!(rows.iter().all(|r| r.len() == 17));
    // The first row is t = 0 and the file's initial state: ζ = 0.3, the rest 0.
    assert_eq!(rows[0][0], 0.0);
    assert_eq!(&rows[0][1..9], &[0.0, 0.0, 0.3, 0.0, 0.0, 0.0, 0.0, 0.0]);
    assert!((rows[50][0] - 0.5).abs() < 1e-12, "{}", rows[50][0]);
    // Open loop: no torque, and the released pendulum has started to swing.
    assert!(rows.iter().all(|r| r[9] == 0.0 && r[10] == 0.0));
    assert!(rows[1][3] < 0.3);
}

#[test]
fn a_bad_file_is_one_error_line_naming_the_key() {
    let scenario = unique_temp("bad.toml");
    std::fs::write(&scenario, "name = \"bad\"\n[robot]\nshell_mass = -3.0\n").unwrap();
    let out_dir = unique_temp("bad-out");
    let out = spherebot(&[
        "simulate",
        "--scenario",
        scenario.to_str().unwrap(),
        "--out",
        out_dir.to_str().unwrap(),
    ]);
    std::fs::remove_file(&scenario).unwrap();
    assert_eq!(out.status.code(), Some(1), "{out:?}");
    let lines = stderr_lines(&out);
    assert_eq!(lines.len(), 1, "{lines:?}");
    assert_eq!(
        lines[0],
        format!(
            "error: {}:3: robot.shell_mass: must be positive (got -3)",
            scenario.display()
        )
    );
    assert!(!out_dir.exists(), "nothing is written for a bad file");
}

#[test]
fn a_missing_file_and_bad_options_are_one_error_line() {
    let missing = unique_temp("missing.toml");
    let open_loop = repo_file("scenarios/open-loop.toml");
    let cases: Vec<(Vec<&str>, &str)> = vec![
        (
            vec!["simulate", "--scenario", missing.to_str().unwrap()],
            "cannot read",
        ),
        (
            vec![
                "simulate",
                "--scenario",
                open_loop.to_str().unwrap(),
                "--controller",
                "lqr",
            ],
            "--controller",
        ),
        (
            vec![
                "simulate",
                "--scenario",
                open_loop.to_str().unwrap(),
                "--gains",
                "fast",
            ],
            "--gains",
        ),
        (vec!["simulate"], "--scenario"),
        (vec!["simulate", "--scenario"], "--scenario"),
        (vec!["simulate", "--scenari", "x.toml"], "--scenari"),
        (vec![], "no command"),
        (
            vec!["reproduce", "--scenario", "missing.toml"],
            "missing.toml",
        ),
        (vec!["frobnicate"], "frobnicate"),
    ];
    for (args, needle) in cases {
        let out = spherebot(&args);
        assert_eq!(out.status.code(), Some(1), "{args:?}: {out:?}");
        let lines = stderr_lines(&out);
        assert_eq!(lines.len(), 1, "{args:?}: {lines:?}");
        assert!(lines[0].starts_with("error: "), "{args:?}: {lines:?}");
        assert!(lines[0].contains(needle), "{args:?}: {lines:?}");
    }
}

#[test]
fn a_diverged_run_still_writes_its_csv_and_exits_with_2() {
    // Thrown hard enough, the free pendulum passes ζ = π/2, where the model ends.
    let text = open_loop_with_duration(2.0).replace("x3 = 0.3", "x3 = 0.3\nx4 = 40.0");
    let scenario = unique_temp("thrown.toml");
    std::fs::write(&scenario, text).unwrap();
    let out_dir = unique_temp("thrown-out");
    let out = spherebot(&[
        "simulate",
        "--scenario",
        scenario.to_str().unwrap(),
        "--out",
        out_dir.to_str().unwrap(),
    ]);
    std::fs::remove_file(&scenario).unwrap();
    assert_eq!(out.status.code(), Some(2), "{out:?}");
    let lines = stderr_lines(&out);
    assert_eq!(lines.len(), 1, "{lines:?}");
    assert!(lines[0].contains("simulation stopped at t ="), "{lines:?}");
    let text = std::fs::read_to_string(out_dir.join("trajectory.csv")).unwrap();
    std::fs::remove_dir_all(&out_dir).unwrap();
    assert!(text.starts_with(HEADER));
    assert!(text.lines().count() >= 2, "{text}");
}

#[test]
fn the_controller_and_gains_options_override_the_file() {
    // The open-loop file run with --controller pid --gains corrected is the
    // run of the same file saying so itself: the same trajectory, byte for
    // byte, and torques where the open loop has none.
    let text = open_loop_with_duration(0.05);
    let edited = text
        .replace("kind = \"none\"", "kind = \"pid\"")
        .replace("gains = \"paper\"", "gains = \"corrected\"");
    assert_ne!(edited, text);
    let run = |contents: &str, options: &[&str]| {
        let scenario = unique_temp("override.toml");
        std::fs::write(&scenario, contents).unwrap();
        let out_dir = unique_temp("override-out");
        let mut args = vec![
            "simulate",
            "--scenario",
            scenario.to_str().unwrap(),
            "--out",
            out_dir.to_str().unwrap(),
        ];
        args.extend(options);
        let out = spherebot(&args);
        std::fs::remove_file(&scenario).unwrap();
        assert!(out.status.success(), "{out:?}");
        let csv = std::fs::read_to_string(out_dir.join("trajectory.csv")).unwrap();
        std::fs::remove_dir_all(&out_dir).unwrap();
        (String::from_utf8_lossy(&out.stdout).into_owned(), csv)
    };
    let (stdout, by_options) = run(&text, &["--controller", "pid", "--gains", "corrected"]);
    assert!(stdout.contains("pid, corrected gains"), "{stdout}");
    let (_, by_file) = run(&edited, &[]);
    assert_eq!(by_options, by_file);
    let (_, open_loop) = run(&text, &[]);
    let torques = |csv: &str| -> Vec<f64> {
        csv.lines()
            .skip(1)
            .map(|l| l.split(',').nth(9).unwrap().parse().unwrap())
            .collect()
    };
    assert!(torques(&open_loop).iter().all(|t| *t == 0.0));
    assert!(torques(&by_options).iter().any(|t| *t != 0.0));
}

#[test]
fn help_explains_every_option() {
    let out = spherebot(&["simulate", "--help"]);
    assert!(out.status.success(), "{out:?}");
    let help = String::from_utf8_lossy(&out.stdout);
    for needle in [
        "--scenario",
        "--out",
        "out/<scenario name>",
        "--controller",
        "none",
        "uesmc",
        "nnsmc",
        "pid",
        "--gains",
        "paper",
        "corrected",
        "--help",
    ] {
        assert!(
            help.contains(needle),
            "simulate --help lacks {needle}:\n{help}"
        );
    }
    let top = spherebot(&["--help"]);
    assert!(top.status.success(), "{top:?}");
    assert!(String::from_utf8_lossy(&top.stdout).contains("simulate"));
}

/// A write that fails (here a file-size limit, as a full disk would) is one
/// line naming the file, exit 1, and the previous run's files stay as they
/// were — never a truncated trajectory.csv beside an older metrics.json.
#[cfg(unix)]
#[test]
fn a_failed_write_leaves_the_previous_complete_files() {
    let scenario = unique_temp("full-disk.toml");
    let out_dir = unique_temp("full-disk-out");
    let simulate = |duration: f64, limit_blocks: Option<u32>| {
        std::fs::write(&scenario, open_loop_with_duration(duration)).unwrap();
        let args = [
            "simulate",
            "--scenario",
            scenario.to_str().unwrap(),
            "--out",
            out_dir.to_str().unwrap(),
        ];
        match limit_blocks {
            None => spherebot(&args),
            // Writes beyond the limit fail with EFBIG once SIGXFSZ is ignored.
            Some(blocks) => std::process::Command::new("sh")
                .arg("-c")
                .arg(format!(
                    "trap '' XFSZ; ulimit -f {blocks}; exec \"$0\" \"$@\""
                ))
                .arg(binary().get_program())
                .args(args)
                .output()
                .unwrap(),
        }
    };
    let first = simulate(1.0, None);
    assert!(first.status.success(), "{first:?}");
    let csv = std::fs::read(out_dir.join("trajectory.csv")).unwrap();
    let metrics = std::fs::read(out_dir.join("metrics.json")).unwrap();
    // 5 s of rows (~150 kB) into at most 40 blocks of 512 bytes.
    let second = simulate(5.0, Some(40));
    std::fs::remove_file(&scenario).unwrap();
    assert_eq!(second.status.code(), Some(1), "{second:?}");
    let lines = stderr_lines(&second);
    assert_eq!(lines.len(), 1, "{lines:?}");
    assert!(
        lines[0].starts_with(&format!(
            "error: cannot write {}: ",
            out_dir.join("trajectory.csv").display()
        )),
        "{lines:?}"
    );
    assert_eq!(std::fs::read(out_dir.join("trajectory.csv")).unwrap(), csv);
    assert_eq!(
        std::fs::read(out_dir.join("metrics.json")).unwrap(),
        metrics
    );
    assert!(
        partial_files(&out_dir).is_empty(),
        "{:?}",
        partial_files(&out_dir)
    );
    std::fs::remove_dir_all(&out_dir).unwrap();
}

/// `check` prints the resolved scenario; `simulate` of that text gives the
/// very trajectory and metrics of the original file.
#[test]
fn check_prints_a_scenario_that_simulates_the_same_run() {
    let file = repo_file("scenarios/open-loop.toml");
    let checked = spherebot(&["check", "--scenario", file.to_str().unwrap()]);
    assert!(checked.status.success(), "{checked:?}");
    let text = String::from_utf8(checked.stdout).unwrap();
    assert!(
        text.contains("[robot]") && text.contains("[sensor]"),
        "{text}"
    );
    let resolved = unique_temp("resolved.toml");
    std::fs::write(&resolved, &text).unwrap();
    let run = |scenario: &Path, out: &Path| {
        let o = spherebot(&[
            "simulate",
            "--scenario",
            scenario.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
        ]);
        assert!(o.status.success(), "{o:?}");
        std::fs::read(out.join("trajectory.csv")).unwrap()
    };
    let (a, b) = (unique_temp("check-a"), unique_temp("check-b"));
    assert_eq!(run(&file, &a), run(&resolved, &b));
    let metrics = |d: &Path| -> serde_json::Value {
        let mut m: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(d.join("metrics.json")).unwrap())
                .unwrap();
        // The provenance names each file's own hash.
        m.as_object_mut().unwrap().remove("provenance");
        m
    };
    assert_eq!(metrics(&a), metrics(&b));
    for d in [&a, &b] {
        std::fs::remove_dir_all(d).unwrap();
    }
    std::fs::remove_file(&resolved).unwrap();
}

/// `presets` lists every gain of both presets with its paper symbol.
#[test]
fn presets_lists_every_gain() {
    let out = spherebot(&["presets"]);
    assert!(out.status.success(), "{out:?}");
    let text = String::from_utf8(out.stdout).unwrap();
    for name in spherebot_core::gains::GAIN_NAMES {
        assert!(text.lines().any(|l| l.starts_with(name)), "{name}: {text}");
    }
    let line = |name: &str| {
        text.lines()
            .find(|l| l.starts_with(name))
            .unwrap()
            .to_string()
    };
    // The corrected set differs from the printed one in n2, c1 and k2 only;
    // the robust column follows (GainSet::ROBUST).
    assert!(
        line("n2 ")
            .split_whitespace()
            .eq(["n2", "n2", "1", "20", "46.04"]),
        "{}",
        line("n2 ")
    );
    assert!(line("lambda1").contains("λ1"));
    assert!(line("k2 ")
        .split_whitespace()
        .eq(["k2", "k2", "0.35", "5", "5.09116"]));
}
