//! Helpers every CLI test file shares: temporary paths, running the binary,
//! reading its stderr.
#![allow(dead_code)] // each test file uses some of them

use std::path::{Path, PathBuf};
use std::process::{Command, Output};
use std::sync::atomic::{AtomicUsize, Ordering};

/// A path in the repository.
pub fn repo_file(path: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../..")
        .join(path)
}

/// A fresh path in the temp directory, unique per process and call (not created).
pub fn unique_temp(stem: &str) -> PathBuf {
    static COUNTER: AtomicUsize = AtomicUsize::new(0);
    let nanos = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0, |d| d.as_nanos());
    std::env::temp_dir().join(format!(
        "spherebot-cli-{stem}-{}-{nanos}-{}",
        std::process::id(),
        COUNTER.fetch_add(1, Ordering::Relaxed)
    ))
}

/// A fresh, created directory in the temp directory.
pub fn temp_dir(stem: &str) -> PathBuf {
    let dir = unique_temp(stem);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// A fresh, created directory holding one file `name` with `text`.
pub fn dir_with(stem: &str, name: &str, text: &str) -> PathBuf {
    let dir = temp_dir(stem);
    std::fs::write(dir.join(name), text).unwrap();
    dir
}

/// The binary under test.
pub fn binary() -> Command {
    Command::new(env!("CARGO_BIN_EXE_spherebot"))
}

/// Runs the binary with `args` in the current directory.
pub fn spherebot(args: &[&str]) -> Output {
    binary()
        .args(args)
        .output()
        .expect("the spherebot binary runs")
}

/// Runs the binary with `args` in `dir`.
pub fn spherebot_in(dir: &Path, args: &[&str]) -> Output {
    binary()
        .args(args)
        .current_dir(dir)
        .output()
        .expect("the spherebot binary runs")
}

/// stderr as text.
pub fn stderr(out: &Output) -> String {
    String::from_utf8_lossy(&out.stderr).into_owned()
}

/// stderr as lines.
pub fn stderr_lines(out: &Output) -> Vec<String> {
    stderr(out).lines().map(String::from).collect()
}

/// Files whose name marks them as being written (`.<name>.partial-<pid>`),
/// anywhere under `dir`.
pub fn partial_files(dir: &Path) -> Vec<PathBuf> {
    let mut found = Vec::new();
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        for e in std::fs::read_dir(&d).into_iter().flatten().flatten() {
            let p = e.path();
            if e.file_name().to_string_lossy().contains(".partial-") {
                found.push(p.clone());
            }
            if p.is_dir() {
                stack.push(p);
            }
        }
    }
    found
}
