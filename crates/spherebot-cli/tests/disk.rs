//! Full disks as a user meets them: a trajectory larger than the free space
//! is refused before the run, with its size; a sweep whose figures do not
//! fit keeps its complete data files, and says so in one line.

mod common;

use common::{binary, dir_with, partial_files, spherebot_in, stderr, temp_dir};

/// 10⁵ s with a row every step: 10⁹ rows, about 340 GB. It used to stream
/// for hours into a disk that could not hold it, with no size said: it is
/// refused at once, in one line naming the rows, the size and the free space.
#[test]
fn a_trajectory_larger_than_the_free_space_is_refused() {
    let dir = temp_dir("too-big");
    std::fs::write(
        dir.join("huge.toml"),
        "name = \"huge\"\nduration = 100000.0\nstep = 1e-4\ncontrol_period = 1e-4\noutput_period = 1e-4\n",
    )
    .unwrap();
    let started = std::time::Instant::now();
    let out = spherebot_in(&dir, &["simulate", "--scenario", "huge.toml", "--out", "o"]);
    let err = stderr(&out);
    assert_eq!(out.status.code(), Some(1), "{err}");
    assert_eq!(err.lines().count(), 1, "{err}");
    assert!(
        err.contains("1000000001 rows × 340 B = about 340.0 GB") && err.contains("free in"),
        "{err}"
    );
    // Refused before the run: no file was started.
    assert!(started.elapsed() < std::time::Duration::from_secs(30));
    assert!(!dir.join("o/trajectory.csv").exists());
    assert!(partial_files(&dir.join("o")).is_empty());
    std::fs::remove_dir_all(&dir).unwrap();
}

/// A run that will write more than 100 MB says so before it starts (it
/// streamed for minutes with no size said): one note with the rows and the
/// size, before anything else. Here a thrown pendulum ends the run at
/// once, so the 136 MB announced are never written.
#[test]
fn a_large_trajectory_announces_its_size_before_writing() {
    let dir = dir_with("announced", "thrown.toml", "duration = 40.0\noutput_period = 1e-4\n[controller]\nkind = \"none\"\n[initial]\nx3 = 0.3\nx4 = 40.0\n");
    let out = spherebot_in(
        &dir,
        &["simulate", "--scenario", "thrown.toml", "--out", "o"],
    );
    let err = stderr(&out);
    assert_eq!(out.status.code(), Some(2), "{err}");
    let first = err.lines().next().unwrap_or_default();
    assert_eq!(
        first, "note: trajectory.csv: 400001 rows × 340 B = about 136.0 MB",
        "{err}"
    );
    assert!(
        err.lines()
            .nth(1)
            .unwrap_or_default()
            .starts_with("simulation stopped"),
        "{err}"
    );
    // A small run says nothing of its size.
    std::fs::write(dir.join("small.toml"), "duration = 0.1\n").unwrap();
    let out = spherebot_in(
        &dir,
        &["simulate", "--scenario", "small.toml", "--out", "s"],
    );
    assert!(
        out.status.success() && stderr(&out).is_empty(),
        "{}",
        stderr(&out)
    );
    std::fs::remove_dir_all(&dir).unwrap();
}

const SWEEP: &str = r#"
name = "fits"
duration = 0.2

[controller]
kind = "uesmc"
gains = "corrected"

[sweep]
"robot.shell_mass" = { uniform = [2.4, 3.6] }
"#;

/// On a full disk (here: a file-size limit of 32 kB, which runs.csv and
/// summary.json are below and every PNG above) a sweep used to throw away
/// its complete runs.csv and summary.json because its figures did not fit,
/// with the plotting library's error chain as the message. The data files
/// are in place, the message is one line with the system's error, no
/// temporary file or stale figure is left; `--no-figures` writes the data alone.
#[cfg(target_os = "linux")]
#[test]
fn a_sweep_whose_figures_do_not_fit_keeps_runs_csv_and_summary() {
    use std::os::unix::process::CommandExt;
    let dir = temp_dir("figures-do-not-fit");
    std::fs::write(dir.join("fits.toml"), SWEEP).unwrap();
    let sweep = |extra: &[&str], limited: bool| {
        let mut cmd = binary();
        cmd.args([
            "sweep",
            "--scenario",
            "fits.toml",
            "--runs",
            "6",
            "--out",
            "o",
        ])
        .args(extra)
        .current_dir(&dir);
        if limited {
            // SAFETY: between fork and exec only async-signal-safe calls.
            unsafe {
                cmd.pre_exec(|| {
                    let limit = libc::rlimit {
                        rlim_cur: 32 << 10,
                        rlim_max: 32 << 10,
                    };
                    // A write beyond the limit is EFBIG, not a signal.
                    libc::signal(libc::SIGXFSZ, libc::SIG_IGN);
                    if libc::setrlimit(libc::RLIMIT_FSIZE, &limit) != 0 {
                        return Err(std::io::Error::last_os_error());
                    }
                    Ok(())
                });
            }
        }
        cmd.output().unwrap()
    };
    // A complete sweep first: its figures must not outlive its data.
    let first = sweep(&[], false);
    assert!(first.status.success(), "{}", stderr(&first));
    assert!(dir.join("o/figures").is_dir());

    let full = sweep(&["--seed", "2"], true);
    let err = stderr(&full);
    assert_eq!(full.status.code(), Some(1), "{err}");
    let last = err.lines().last().unwrap_or_default();
    assert!(
        last.starts_with("error: runs.csv and summary.json are written to o, the figures not: cannot write o/figures/")
            && last.ends_with("File too large (os error 27)"),
        "{err}"
    );
    assert!(
        !err.contains("ImageError") && !err.contains(".partial-"),
        "{err}"
    );
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("o/summary.json")).unwrap())
            .unwrap();
    assert_eq!(summary["seed"], 2);
    assert_eq!(summary["completed"], 6);
    let rows = csv::Reader::from_path(dir.join("o/runs.csv"))
        .unwrap()
        .records()
        .count();
    assert_eq!(rows, 6);
    assert!(!dir.join("o/figures").exists());
    assert!(partial_files(&dir.join("o")).is_empty());

    // --no-figures: the data alone, exit 0, even under the limit.
    let data_only = sweep(&["--seed", "3", "--no-figures"], true);
    assert!(data_only.status.success(), "{}", stderr(&data_only));
    assert!(dir.join("o/summary.json").is_file() && !dir.join("o/figures").exists());
    std::fs::remove_dir_all(&dir).unwrap();
}
