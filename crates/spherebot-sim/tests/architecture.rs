//! docs/ARCHITECTURE.md is the crate layout as it is: every module of every
//! crate is named in its crate's part, the table of which crate uses which
//! is the manifests' `[dependencies]`, and the crates that say they forbid
//! `unsafe` do.

mod common;

use common::{dependencies, read_repo_file, repo_file};

/// The part of docs/ARCHITECTURE.md about `krate`: from its bold heading
/// (`**\`spherebot-sim\`**`) to the next crate's.
fn part_of(page: &str, krate: &str) -> String {
    let heading = format!("**`{krate}`**");
    let start = page
        .find(&heading)
        .unwrap_or_else(|| panic!("docs/ARCHITECTURE.md has no part {heading}"));
    let rest = &page[start + heading.len()..];
    let end = [rest.find("\n**`"), rest.find("\n## ")]
        .into_iter()
        .flatten()
        .min()
        .unwrap_or(rest.len());
    rest[..end].to_string()
}

/// The modules a crate root (lib.rs, main.rs) or a folder's mod.rs
/// declares: `pub mod x;`, `mod x;` (a `#[cfg(test)]` one left out).
fn declared_modules(file: &str) -> Vec<String> {
    let text = read_repo_file(file);
    let mut out = Vec::new();
    let mut test_only = false;
    for line in text.lines().map(str::trim) {
        if line.starts_with("#[cfg(test)]") {
            test_only = true;
            continue;
        }
        let name = line
            .strip_prefix("pub mod ")
            .or_else(|| line.strip_prefix("pub(crate) mod "))
            .or_else(|| line.strip_prefix("mod "))
            .and_then(|r| r.strip_suffix(';'));
        if let Some(name) = name {
            if !test_only {
                out.push(name.to_string());
            }
        }
        test_only = false;
    }
    out
}

/// Every module of core, link, sim, lab and plot, and every command of the CLI
/// (as its name on the command line), is named in backquotes in its
/// crate's part of the page: a module added without a word there shows here.
#[test]
fn architecture_names_every_module_of_every_crate() {
    let page = read_repo_file("docs/ARCHITECTURE.md");
    let mut missing = Vec::new();
    for (krate, root) in [
        ("spherebot-core", "crates/spherebot-core/src/lib.rs"),
        ("spherebot-link", "crates/spherebot-link/src/lib.rs"),
        ("spherebot-sim", "crates/spherebot-sim/src/lib.rs"),
        ("spherebot-lab", "crates/spherebot-lab/src/lib.rs"),
        ("spherebot-plot", "crates/spherebot-plot/src/lib.rs"),
        ("spherebot-cli", "crates/spherebot-cli/src/commands/mod.rs"),
    ] {
        let part = part_of(&page, krate);
        let modules = declared_modules(root);
        assert!(modules.len() > 3, "{root}: {modules:?}");
        for m in modules {
            let name = if krate == "spherebot-cli" {
                m.replace('_', "-")
            } else {
                m
            };
            if !part.contains(&format!("`{name}`")) {
                missing.push(format!("{krate}: `{name}`"));
            }
        }
    }
    assert!(
        missing.is_empty(),
        "docs/ARCHITECTURE.md does not name {missing:?}"
    );
}

/// The table "which crate uses which" is the manifests: each row's list
/// is the crate's `[dependencies]` among the repository's own crates.
#[test]
fn architecture_lists_what_each_crate_uses() {
    let page = read_repo_file("docs/ARCHITECTURE.md");
    let table = &page[page.find("Which crate uses which").expect("the table")..];
    let table = &table[table.find("```text").unwrap() + 7..];
    let table = &table[..table.find("```").unwrap()];
    let mut rows = 0;
    for line in table.lines().filter(|l| !l.trim().is_empty()) {
        let (name, rest) = line.split_once(' ').unwrap();
        let manifest = match name {
            "python/" => "python/Cargo.toml".to_string(),
            "embedded/sitl" => "embedded/sitl/Cargo.toml".to_string(),
            krate => format!("crates/{krate}/Cargo.toml"),
        };
        // "core, link, sim   the engine": the names before the first gap.
        let listed = rest.trim().split("  ").next().unwrap().trim();
        let mut listed: Vec<String> = if listed.starts_with("none") {
            Vec::new()
        } else {
            listed
                .split(", ")
                .map(|d| format!("spherebot-{}", d.split_whitespace().next().unwrap()))
                .collect()
        };
        let mut used: Vec<String> = dependencies(&repo_file(&manifest))
            .into_iter()
            .filter(|d| d.starts_with("spherebot-"))
            .collect();
        listed.sort();
        used.sort();
        assert_eq!(listed, used, "docs/ARCHITECTURE.md: the row of {name}");
        rows += 1;
    }
    assert_eq!(rows, 8, "{table}");
}

/// The engine, the lab, the figures and the CLI hold no `unsafe` code,
/// and say so to the compiler (`#![forbid(unsafe_code)]`, docs/ARCHITECTURE.md).
#[test]
fn sim_lab_plot_and_cli_forbid_unsafe_code() {
    for root in [
        "crates/spherebot-sim/src/lib.rs",
        "crates/spherebot-lab/src/lib.rs",
        "crates/spherebot-plot/src/lib.rs",
        "crates/spherebot-cli/src/main.rs",
    ] {
        assert!(
            read_repo_file(root)
                .lines()
                .any(|l| l.trim() == "#![forbid(unsafe_code)]"),
            "{root} does not forbid unsafe code"
        );
    }
}
