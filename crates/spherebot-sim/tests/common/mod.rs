//! Helpers the sim's test files share: files of the repository, temporary
//! paths, and section 4's numbers.
#![allow(dead_code)] // each test file uses some of them

use spherebot_sim::scenario::Scenario;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicUsize, Ordering};

/// A path in the repository, e.g. `scenarios/paper-section-5.toml`.
pub fn repo_file(path: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../..")
        .join(path)
}

/// The text of a file of the repository.
pub fn read_repo_file(path: &str) -> String {
    let path = repo_file(path);
    std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()))
}

/// A shipped scenario, `scenarios/NAME`, parsed.
pub fn shipped_scenario(name: &str) -> Scenario {
    let path = repo_file(&format!("scenarios/{name}"));
    Scenario::from_file(&path).unwrap_or_else(|e| panic!("{e}"))
}

/// A fresh path in the temp directory, unique per process and call (not created).
pub fn unique_temp(stem: &str) -> PathBuf {
    static COUNTER: AtomicUsize = AtomicUsize::new(0);
    std::env::temp_dir().join(format!(
        "spherebot-sim-{stem}-{}-{}",
        std::process::id(),
        COUNTER.fetch_add(1, Ordering::Relaxed)
    ))
}

/// A fresh, created, empty directory in the temp directory.
pub fn temp_dir(stem: &str) -> PathBuf {
    let dir = unique_temp(stem);
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// Section 4's disturbance at t = 0: Ξx = Ms·g·47/375 (ERRATA, "Section 4
/// facts"), Ξy = 0.5 N·m (ERRATA item 8).
pub const SECTION4_DISTURBANCE: [f64; 2] = [3.0 * 9.81 * 47.0 / 375.0, 0.5];

/// The dependencies a crate's Cargo.toml names in `[dependencies]` (not
/// dev-dependencies), by package name.
pub fn dependencies(manifest: &Path) -> Vec<String> {
    let text = std::fs::read_to_string(manifest).unwrap();
    let mut inside = false;
    let mut out = Vec::new();
    for line in text.lines().map(str::trim) {
        if line.starts_with('[') {
            inside = line == "[dependencies]";
        } else if inside {
            if let Some((name, _)) = line.split_once('=') {
                out.push(name.trim().to_string());
            }
        }
    }
    out
}
