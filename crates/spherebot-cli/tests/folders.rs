//! Output folders as careful users trip over them: nested folders held by
//! two commands, the default folder of `reproduce --plant 3d`, and the
//! hidden temporary files a Ctrl-C leaves.

mod common;

use common::{binary, partial_files, repo_file, spherebot_in, stderr, temp_dir};
use std::path::Path;
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

/// A `simulate` that runs for minutes (10⁴ s of the section-4 robot),
/// streaming its trajectory into `out`.
fn long_simulate(dir: &Path, out: &Path) -> Child {
    std::fs::write(
        dir.join("long.toml"),
        "name = \"long\"\nduration = 10000.0\nstep = 1e-3\ncontrol_period = 1e-3\noutput_period = 0.1\n",
    )
    .unwrap();
    binary()
        .arg("simulate")
        .arg("--scenario")
        .arg(dir.join("long.toml"))
        .arg("--out")
        .arg(out)
        .current_dir(dir)
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap()
}

/// The hidden temporary files directly in `dir` (not in its subfolders).
fn partial_files_in(dir: &Path) -> Vec<std::path::PathBuf> {
    partial_files(dir)
        .into_iter()
        .filter(|p| p.parent() == Some(dir))
        .collect()
}

/// Waits until `child` is writing into `out` (its hidden temporary file
/// exists, so it holds the folder's lock and its Ctrl-C handler is set).
fn wait_until_writing(child: &mut Child, out: &Path) {
    let start = Instant::now();
    while partial_files_in(out).is_empty() {
        assert!(
            child.try_wait().unwrap().is_none(),
            "simulate ended before writing"
        );
        assert!(
            start.elapsed() < Duration::from_secs(60),
            "simulate did not start writing"
        );
        std::thread::sleep(Duration::from_millis(20));
    }
}

fn end(mut child: Child) {
    let _ = child.kill();
    let _ = child.wait();
}

/// `reproduce --out X` used to delete a running `simulate --out X/figures`'s
/// files (both exit 0): a folder that contains one another command holds
/// is refused in one line, exit 1, before anything is written; and the
/// other way round, a folder inside a held one.
#[cfg(unix)]
#[test]
fn a_folder_inside_or_around_a_held_one_is_refused() {
    let dir = temp_dir("nested");
    let outer = dir.join("x");
    let inner = outer.join("figures");
    let mut child = long_simulate(&dir, &inner);
    wait_until_writing(&mut child, &inner);

    let around = spherebot_in(
        &dir,
        &[
            "reproduce",
            "--duration",
            "0.01",
            "--scenario",
            repo_file("scenarios/paper-section-4.toml")
                .to_str()
                .unwrap(),
            "--section5",
            repo_file("scenarios/paper-section-5.toml")
                .to_str()
                .unwrap(),
            "--out",
            "x",
        ],
    );
    let err = stderr(&around);
    assert_eq!(around.status.code(), Some(1), "{err}");
    assert_eq!(err.lines().count(), 1, "{err}");
    assert!(
        err.contains("contains") && err.contains("spherebot simulate"),
        "{err}"
    );
    // The running command's files are untouched, and nothing was written.
    assert!(!partial_files(&inner).is_empty());
    assert!(!outer.join("summary.md").exists());
    assert!(child.try_wait().unwrap().is_none());
    end(child);

    let mut child = long_simulate(&dir, &outer);
    wait_until_writing(&mut child, &outer);
    let inside = spherebot_in(
        &dir,
        &["simulate", "--scenario", "long.toml", "--out", "x/figures"],
    );
    let err = stderr(&inside);
    assert_eq!(inside.status.code(), Some(1), "{err}");
    assert_eq!(err.lines().count(), 1, "{err}");
    assert!(
        err.contains("lies inside") && err.contains("spherebot simulate"),
        "{err}"
    );
    end(child);
    std::fs::remove_dir_all(&dir).unwrap();
}

/// `reproduce --plant 3d` used to write into `out/reproduce`, replacing the
/// paper's comparison: it has its own default folder.
#[test]
fn reproduce_plant_3d_has_its_own_default_folder() {
    let dir = temp_dir("reproduce-3d-default");
    let scenarios = repo_file("scenarios");
    let run = |plant: &[&str]| {
        let out = Command::new(env!("CARGO_BIN_EXE_spherebot"))
            .args(["reproduce", "--duration", "0.05"])
            .args(plant)
            .arg("--scenario")
            .arg(scenarios.join("paper-section-4.toml"))
            .arg("--section5")
            .arg(scenarios.join("paper-section-5.toml"))
            .current_dir(&dir)
            .output()
            .unwrap();
        assert!(out.status.success(), "{}", stderr(&out));
    };
    run(&[]);
    let paper = std::fs::read(dir.join("out/reproduce/summary.md")).unwrap();
    run(&["--plant", "3d"]);
    let three_d = std::fs::read_to_string(dir.join("out/reproduce-3d/summary.md")).unwrap();
    assert!(three_d.contains("path_length"), "{three_d}");
    assert_eq!(
        std::fs::read(dir.join("out/reproduce/summary.md")).unwrap(),
        paper
    );
    std::fs::remove_dir_all(&dir).unwrap();
}

/// Sends `signal` (`-INT`, `-TERM`, …) to a `simulate` writing into a
/// folder that holds a previous complete trajectory: it exits 130, leaves
/// no hidden temporary file and keeps the previous file; returns its stderr.
#[cfg(unix)]
fn signal_during_simulate(signal: &str) -> String {
    let dir = temp_dir("signal-partial");
    let out = dir.join("out");
    std::fs::create_dir_all(&out).unwrap();
    std::fs::write(out.join("trajectory.csv"), "previous\n").unwrap();
    let mut child = long_simulate(&dir, &out);
    wait_until_writing(&mut child, &out);
    let killed = Command::new("kill")
        .args([signal, &child.id().to_string()])
        .status()
        .unwrap();
    assert!(killed.success());
    let output = child.wait_with_output().unwrap();
    let err = stderr(&output);
    assert_eq!(output.status.code(), Some(130), "{signal}: {err}");
    assert_eq!(
        partial_files(&out),
        Vec::<std::path::PathBuf>::new(),
        "{signal}"
    );
    assert_eq!(
        std::fs::read_to_string(out.join("trajectory.csv")).unwrap(),
        "previous\n"
    );
    std::fs::remove_dir_all(&dir).unwrap();
    err
}

/// Ctrl-C during `simulate` used to leave the large hidden
/// `.trajectory.csv.partial-<pid>` until the next run there: it is removed
/// on exit (code 130), and the previous complete files stay.
#[cfg(unix)]
#[test]
fn ctrl_c_removes_the_partial_files() {
    signal_during_simulate("-INT");
}

/// Ctrl-C was handled but SIGTERM (what `kill` and Slurm send) and SIGHUP
/// (a closed terminal) still killed `simulate` at once, leaving the large
/// hidden `.trajectory.csv.partial-<pid>`: both take the Ctrl-C path now.
#[cfg(unix)]
#[test]
fn sigterm_and_sighup_leave_no_partial_files() {
    for signal in ["-TERM", "-HUP"] {
        let err = signal_during_simulate(signal);
        assert!(err.contains("SIGTERM or SIGHUP"), "{signal}: {err}");
    }
}
