//! Helpers every CLI test file shares: temporary paths, running the binary,
//! reading its stderr.
#![allow(dead_code)] // each test file uses some of them

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

/// A path in the repository.
pub fn repo_file(path: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../..")
        .join(path)
}

/// A folder in the temp directory that is removed, with what the test
/// wrote into it, when this value is dropped (at the end of the test, or
/// as its panic unwinds). Derefs to the path of what was asked for.
pub struct Scratch {
    _dir: tempfile::TempDir,
    path: PathBuf,
}

impl std::ops::Deref for Scratch {
    type Target = Path;
    fn deref(&self) -> &Path {
        &self.path
    }
}

impl AsRef<Path> for Scratch {
    fn as_ref(&self) -> &Path {
        &self.path
    }
}

impl AsRef<std::ffi::OsStr> for Scratch {
    fn as_ref(&self) -> &std::ffi::OsStr {
        self.path.as_os_str()
    }
}

fn scratch_folder(stem: &str) -> tempfile::TempDir {
    tempfile::Builder::new()
        .prefix(&format!("spherebot-cli-{stem}-"))
        .tempdir()
        .expect("a temporary folder")
}

/// A fresh path `name` (not created) in a fresh temporary folder, both
/// removed when the value is dropped.
pub fn unique_temp(name: &str) -> Scratch {
    let dir = scratch_folder(name.split('.').next().unwrap_or(name));
    let path = dir.path().join(name);
    Scratch { _dir: dir, path }
}

/// A fresh, created temporary folder, removed when the value is dropped.
pub fn temp_dir(stem: &str) -> Scratch {
    let dir = scratch_folder(stem);
    let path = dir.path().to_path_buf();
    Scratch { _dir: dir, path }
}

/// A fresh, created temporary folder holding one file `name` with `text`.
pub fn dir_with(stem: &str, name: &str, text: &str) -> Scratch {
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
