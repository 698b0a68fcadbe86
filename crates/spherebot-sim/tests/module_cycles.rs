//! No module cycles (docs/ARCHITECTURE.md): within every crate of the
//! workspace, the graph of which source file imports which (`crate::`,
//! `super::`, `self::` and child-module paths, grouped `use` included) has
//! no loop. A face (lib.rs, main.rs, mod.rs) re-exporting its children with
//! `pub use` is not an import of them. Read from the source text with no
//! new dependency; the scanner is tested on a made-up crate with known
//! cycles first.

mod common;

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};

/// Module path (`["sweep", "document"]`) → file, for one crate's `src`.
fn modules(src: &Path) -> BTreeMap<Vec<String>, PathBuf> {
    let mut out = BTreeMap::new();
    let mut stack = vec![src.to_path_buf()];
    while let Some(dir) = stack.pop() {
        for e in std::fs::read_dir(&dir).unwrap().flatten() {
            let p = e.path();
            if p.is_dir() {
                stack.push(p);
                continue;
            }
            if p.extension().is_none_or(|x| x != "rs") {
                continue;
            }
            let rel = p.strip_prefix(src).unwrap();
            let mut parts: Vec<String> = rel
                .iter()
                .map(|s| s.to_string_lossy().trim_end_matches(".rs").to_string())
                .collect();
            let last = parts.last().cloned().unwrap_or_default();
            if last == "mod" || (parts.len() == 1 && (last == "lib" || last == "main")) {
                parts.pop();
            }
            out.insert(parts, p);
        }
    }
    out
}

/// `text` without comments (line comments and doc comments; block comments
/// are not used in this workspace's imports).
fn code_of(text: &str) -> String {
    text.lines()
        .map(|l| match l.find("//") {
            Some(i) => &l[..i],
            None => l,
        })
        .collect::<Vec<_>>()
        .join("\n")
}

/// Every path a `use` tree starting at `text` (just after `crate::`,
/// `super::`, …) names, each as its segments: `{a::{X, Y}, b}` gives
/// `a::X`, `a::Y`, `b`.
fn use_paths(text: &str) -> Vec<Vec<String>> {
    fn tree(chars: &[char], i: &mut usize, prefix: &[String], out: &mut Vec<Vec<String>>) {
        let mut path = prefix.to_vec();
        loop {
            while *i < chars.len() && chars[*i].is_whitespace() {
                *i += 1;
            }
            if *i < chars.len() && chars[*i] == '{' {
                *i += 1;
                loop {
                    tree(chars, i, &path, out);
                    while *i < chars.len() && chars[*i].is_whitespace() {
                        *i += 1;
                    }
                    match chars.get(*i) {
                        Some(',') => *i += 1,
                        Some('}') => {
                            *i += 1;
                            break;
                        }
                        _ => break,
                    }
                    while *i < chars.len() && chars[*i].is_whitespace() {
                        *i += 1;
                    }
                    if chars.get(*i) == Some(&'}') {
                        *i += 1;
                        break;
                    }
                }
                return;
            }
            let start = *i;
            while *i < chars.len() && (chars[*i].is_alphanumeric() || chars[*i] == '_') {
                *i += 1;
            }
            if *i == start {
                out.push(path);
                return;
            }
            path.push(chars[start..*i].iter().collect());
            if chars.get(*i) == Some(&':') && chars.get(*i + 1) == Some(&':') {
                *i += 2;
            } else {
                out.push(path);
                return;
            }
        }
    }
    let chars: Vec<char> = text.chars().collect();
    let mut out = Vec::new();
    tree(&chars, &mut 0, &[], &mut out);
    out
}

/// The file `path` (absolute module segments) lands in: its longest prefix
/// that is a module.
fn resolve<'a>(mods: &'a BTreeMap<Vec<String>, PathBuf>, path: &[String]) -> Option<&'a PathBuf> {
    (0..=path.len()).rev().find_map(|n| mods.get(&path[..n]))
}

/// Which file imports which, within one crate.
fn imports(src: &Path) -> BTreeMap<PathBuf, BTreeSet<PathBuf>> {
    let mods = modules(src);
    let mut graph = BTreeMap::new();
    for (module, file) in &mods {
        let face =
            file.ends_with("lib.rs") || file.ends_with("main.rs") || file.ends_with("mod.rs");
        let code = code_of(&std::fs::read_to_string(file).unwrap());
        let mut targets = BTreeSet::new();
        // `super` is the module above: a face's folder's parent, a file's folder.
        let super_of: Vec<String> = module[..module.len().saturating_sub(1)].to_vec();
        for statement in code.split(';') {
            let reexport = face && statement.trim_start().starts_with("pub use ");
            if reexport {
                continue;
            }
            for (anchor, base) in [
                ("crate::", Vec::new()),
                ("super::", super_of.clone()),
                ("self::", module.clone()),
            ] {
                let mut rest = statement;
                while let Some(i) = rest.find(anchor) {
                    let before = rest[..i].chars().last();
                    rest = &rest[i + anchor.len()..];
                    if before.is_some_and(|c| c.is_alphanumeric() || c == '_' || c == ':') {
                        continue;
                    }
                    for p in use_paths(rest) {
                        let mut full = base.clone();
                        full.extend(p);
                        if let Some(t) = resolve(&mods, &full) {
                            targets.insert(t.clone());
                        }
                    }
                }
            }
            // `use child::X` in a face: a module declared below it.
            if face {
                if let Some(u) = statement.trim_start().strip_prefix("use ") {
                    for p in use_paths(u) {
                        let mut full = module.clone();
                        full.extend(p.clone());
                        if p.first().is_some_and(|c| {
                            mods.contains_key(&[module.clone(), vec![c.clone()]].concat())
                        }) {
                            if let Some(t) = resolve(&mods, &full) {
                                targets.insert(t.clone());
                            }
                        }
                    }
                }
            }
        }
        targets.remove(file);
        graph.insert(file.clone(), targets);
    }
    graph
}

/// Every cycle of `graph` (its strongly connected components of more than
/// one file), each as its files.
fn cycles(graph: &BTreeMap<PathBuf, BTreeSet<PathBuf>>) -> Vec<Vec<PathBuf>> {
    // Files that reach each other: a cycle's files, by reachability (small graphs).
    let reach = |from: &PathBuf| {
        let mut seen = BTreeSet::new();
        let mut stack = vec![from.clone()];
        while let Some(f) = stack.pop() {
            for t in graph.get(&f).into_iter().flatten() {
                if seen.insert(t.clone()) {
                    stack.push(t.clone());
                }
            }
        }
        seen
    };
    let reaches: BTreeMap<&PathBuf, BTreeSet<PathBuf>> =
        graph.keys().map(|f| (f, reach(f))).collect();
    let mut found: Vec<Vec<PathBuf>> = Vec::new();
    for f in graph.keys() {
        if !reaches[f].contains(f) || found.iter().any(|c| c.contains(f)) {
            continue;
        }
        let circle: Vec<PathBuf> = graph
            .keys()
            .filter(|g| reaches[f].contains(*g) && reaches[*g].contains(f))
            .cloned()
            .collect();
        found.push(circle);
    }
    found
}

fn workspace() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

/// The scanner on a made-up crate: a grouped import cycle through a
/// folder, one through `super::`, and a face's re-export (not a cycle).
#[test]
fn the_scanner_finds_a_cycle_and_ignores_re_exports() {
    let dir = std::env::temp_dir().join(format!("spherebot-cycles-{}", std::process::id()));
    let src = dir.join("src");
    std::fs::create_dir_all(src.join("sweep")).unwrap();
    let files = [
        ("lib.rs", "pub mod a;\npub mod b;\npub mod sweep;\npub use a::A;\n"),
        ("a.rs", "use crate::{b::{B, C}, sweep};\npub struct A;\n"),
        ("b.rs", "//! uses crate::a in a comment only\nuse crate::a::A as _;\npub struct B;\npub struct C;\n"),
        ("sweep/mod.rs", "pub mod document;\npub mod distribution;\npub use document::D;\n"),
        ("sweep/document.rs", "use super::distribution::Dist;\npub struct D;\n"),
        ("sweep/distribution.rs", "pub struct Dist(super::document::D);\n"),
    ];
    for (name, text) in files {
        std::fs::write(src.join(name), text).unwrap();
    }
    let mut found: Vec<Vec<String>> = cycles(&imports(&src))
        .into_iter()
        .map(|c| {
            c.iter()
                .map(|p| p.strip_prefix(&src).unwrap().display().to_string())
                .collect()
        })
        .collect();
    found.sort();
    std::fs::remove_dir_all(&dir).unwrap();
    assert_eq!(
        found,
        [
            vec!["a.rs".to_string(), "b.rs".to_string()],
            vec![
                "sweep/distribution.rs".to_string(),
                "sweep/document.rs".to_string()
            ],
        ]
    );
}

#[test]
fn no_module_cycles_in_the_workspace() {
    let mut all = Vec::new();
    for krate in [
        "spherebot-core",
        "spherebot-link",
        "spherebot-sim",
        "spherebot-lab",
        "spherebot-plot",
        "spherebot-cli",
    ] {
        let src = workspace().join("crates").join(krate).join("src");
        for c in cycles(&imports(&src)) {
            let names: Vec<String> = c
                .iter()
                .map(|p| {
                    p.strip_prefix(workspace())
                        .unwrap_or(p)
                        .display()
                        .to_string()
                })
                .collect();
            all.push(names.join(" <-> "));
        }
    }
    assert!(all.is_empty(), "module cycles:\n{}", all.join("\n"));
}

/// The engine knows nothing of the lab (sweeps, tuning, the paper's
/// comparisons): spherebot-sim does not depend on spherebot-lab, nor does
/// the SITL, which drives the engine only.
#[test]
fn the_engine_and_the_sitl_do_not_depend_on_the_lab() {
    for manifest in [
        "crates/spherebot-sim/Cargo.toml",
        "embedded/sitl/Cargo.toml",
    ] {
        let deps = common::dependencies(&workspace().join(manifest));
        assert!(
            deps.iter().any(|d| d == "spherebot-core"),
            "{manifest}: {deps:?}"
        );
        assert!(
            !deps.iter().any(|d| d == "spherebot-lab"),
            "{manifest}: {deps:?}"
        );
    }
}

/// The figures depend on the engine alone: spherebot-plot's manifest names
/// spherebot-sim and not spherebot-lab (nor do its tests), and no source or
/// test of it names a lab type; the CLI hands a sweep's table and a
/// tuning's log over as plain columns (`plot::sweep::SweepSource`,
/// `plot::tune::Evaluation`).
#[test]
fn plot_does_not_depend_on_the_lab() {
    let manifest = workspace().join("crates/spherebot-plot/Cargo.toml");
    let deps = common::dependencies(&manifest);
    assert!(deps.iter().any(|d| d == "spherebot-sim"), "{deps:?}");
    let text = std::fs::read_to_string(&manifest).unwrap();
    assert!(
        !text
            .lines()
            .any(|l| l.trim_start().starts_with("spherebot-lab")),
        "crates/spherebot-plot/Cargo.toml names spherebot-lab:\n{text}"
    );
    for dir in ["src", "tests", "src/render"] {
        let dir = workspace().join("crates/spherebot-plot").join(dir);
        for e in std::fs::read_dir(&dir).unwrap().flatten() {
            let p = e.path();
            if p.extension().is_some_and(|x| x == "rs") {
                let code = std::fs::read_to_string(&p).unwrap();
                assert!(
                    !code.contains("spherebot_lab"),
                    "{} uses the lab",
                    p.display()
                );
            }
        }
    }
}
