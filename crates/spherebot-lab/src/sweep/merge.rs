//! `sweep-merge`: the shards of one sweep (`--shard K/N`, each in its own
//! folder) into the `runs.csv` and [`SweepTable`] of the unsharded sweep.
//! Shard K holds the runs i ≡ K − 1 (mod N) in ascending order, so run i is
//! the next row of shard (i mod N) + 1: the merge streams, holding one row
//! per shard.

use super::report::{csv_header, RunsCsv, ShardReport, SweepTable};
use serde::Deserialize;
use spherebot_sim::files::Staged;
use spherebot_sim::report::Provenance;
use std::path::{Path, PathBuf};

/// What a shard's `summary.json` must say to be merged.
#[derive(Deserialize)]
struct ShardSummary {
    scenario: String,
    seed: u64,
    requested: u64,
    completed: u64,
    interrupted: bool,
    shard: Option<ShardReport>,
    swept: serde_json::Map<String, serde_json::Value>,
    provenance: Provenance,
}

fn read_summary(dir: &Path) -> Result<ShardSummary, String> {
    let path = dir.join("summary.json");
    let text = std::fs::read_to_string(&path)
        .map_err(|e| format!("{}: cannot read: {e}", path.display()))?;
    let mut de = serde_json::Deserializer::from_str(&text);
    serde_path_to_error::deserialize(&mut de).map_err(|e| {
        format!(
            "{}: not a shard's summary: {}: {}",
            path.display(),
            e.path(),
            e.inner()
        )
    })
}

/// What differs between two shards' summaries, each as `what a ≠ b`.
fn differences(a: (&ShardReport, &ShardSummary), b: (&ShardReport, &ShardSummary)) -> Vec<String> {
    let mut out = Vec::new();
    let mut differ = |what: &str, x: String, y: String| {
        if x != y {
            out.push(format!("{what} {x} ≠ {y}"));
        }
    };
    differ(
        "scenario",
        format!("{:?}", a.1.scenario),
        format!("{:?}", b.1.scenario),
    );
    differ("seed", a.1.seed.to_string(), b.1.seed.to_string());
    differ("--runs", a.0.runs.to_string(), b.0.runs.to_string());
    differ("shard count", a.0.count.to_string(), b.0.count.to_string());
    let (p, q) = (&a.1.provenance, &b.1.provenance);
    let none = || "none".to_string();
    differ(
        "scenario file sha256",
        p.scenario.sha256.clone().unwrap_or_else(none),
        q.scenario.sha256.clone().unwrap_or_else(none),
    );
    differ(
        "spherebot version",
        p.spherebot.clone(),
        q.spherebot.clone(),
    );
    differ("controller", p.controller.clone(), q.controller.clone());
    differ("gains", p.preset.clone(), q.preset.clone());
    if out.is_empty() && p != q {
        out.push("provenance differs".into());
    }
    out
}

/// Refuses a shard whose `runs.csv` is not the file its sweep wrote: its
/// SHA-256 must be the one its `summary.json` records.
fn check_runs_csv(shard: &ShardReport, dir: &Path) -> Result<(), String> {
    let path = dir.join("runs.csv");
    let Some(expected) = &shard.runs_csv_sha256 else {
        return Err(format!(
            "{}: shard {}/{} records no checksum of its runs.csv (written by an older spherebot): run it again",
            dir.display(),
            shard.index,
            shard.count
        ));
    };
    let mut file =
        std::fs::File::open(&path).map_err(|e| format!("{}: cannot read: {e}", path.display()))?;
    let mut hasher = <sha2::Sha256 as sha2::Digest>::new();
    std::io::copy(&mut file, &mut hasher)
        .map_err(|e| format!("{}: cannot read: {e}", path.display()))?;
    let found: String = sha2::Digest::finalize(hasher)
        .iter()
        .map(|b| format!("{b:02x}"))
        .collect();
    if found != *expected {
        return Err(format!(
            "{}: changed since shard {}/{} wrote it (its SHA-256 is not the one in summary.json): run the shard again",
            path.display(),
            shard.index,
            shard.count
        ));
    }
    Ok(())
}

/// Merges the shard folders `dirs` (any order) into `out/runs.csv` (staged:
/// the caller commits it) and returns the table of the whole sweep. Every
/// shard 1..N must be there once, complete, from the same scenario, seed
/// and run count.
pub fn merge(dirs: &[PathBuf], out: &Path) -> Result<(SweepTable, Staged), String> {
    if dirs.is_empty() {
        return Err("no shard folders given".into());
    }
    // Writing into a shard folder would replace that shard's files with the
    // merged ones: the shards could never be merged again.
    let out_real = std::fs::canonicalize(out).ok();
    for dir in dirs {
        if out_real.is_some() && std::fs::canonicalize(dir).ok() == out_real {
            return Err(format!(
                "{}: is also the output folder; the merge would overwrite this shard (write it elsewhere)",
                dir.display()
            ));
        }
    }
    let mut shards: Vec<(ShardReport, ShardSummary, &PathBuf)> = Vec::new();
    for dir in dirs {
        let s = read_summary(dir)?;
        let Some(shard) = s.shard.clone() else {
            return Err(format!(
                "{}: not a shard (its summary.json has no \"shard\"; it is a whole sweep)",
                dir.display()
            ));
        };
        if s.interrupted || s.completed != s.requested {
            return Err(format!(
                "{}: shard {}/{} is incomplete ({} of {} runs): run it again",
                dir.display(),
                shard.index,
                shard.count,
                s.completed,
                s.requested
            ));
        }
        shards.push((shard, s, dir));
    }
    shards.sort_by_key(|(k, _, _)| k.index);
    let (first, head, first_dir) = (&shards[0].0, &shards[0].1, shards[0].2);
    let n = first.count;
    for (k, s, dir) in &shards {
        let differ = differences((first, head), (k, s));
        if !differ.is_empty() {
            return Err(format!(
                "{} and {} are not shards of one sweep: {}",
                first_dir.display(),
                dir.display(),
                differ.join(", ")
            ));
        }
    }
    for (k, _, dir) in &shards {
        check_runs_csv(k, dir)?;
    }
    let indices: Vec<u64> = shards.iter().map(|(k, _, _)| k.index).collect();
    if indices != (1..=n).collect::<Vec<_>>() {
        let missing: Vec<String> = (1..=n)
            .filter(|i| !indices.contains(i))
            .map(|i| format!("{i}/{n}"))
            .collect();
        return Err(if missing.is_empty() {
            format!("a shard is given twice (shards {indices:?} of {n})")
        } else {
            format!("shards missing: {}", missing.join(", "))
        });
    }

    let mut readers = Vec::new();
    let mut keys: Option<Vec<String>> = None;
    for (_, _, dir) in &shards {
        let path = dir.join("runs.csv");
        let mut r = csv::Reader::from_path(&path)
            .map_err(|e| format!("{}: cannot read: {e}", path.display()))?;
        let header: Vec<String> = r
            .headers()
            .map_err(|e| format!("{}: {e}", path.display()))?
            .iter()
            .map(String::from)
            .collect();
        let k: Vec<String> = header
            .get(
                2..header
                    .len()
                    .saturating_sub(spherebot_sim::metrics::METRICS.len() + 4),
            )
            .unwrap_or_default()
            .to_vec();
        if header != csv_header(&k) {
            return Err(format!("{}: not a sweep's runs.csv header", path.display()));
        }
        match &keys {
            Some(known) if *known != k => {
                return Err(format!(
                    "{}: other swept keys than {}",
                    path.display(),
                    first_dir.join("runs.csv").display()
                ))
            }
            _ => keys = Some(k),
        }
        readers.push((r.into_records(), path));
    }
    let keys = keys.unwrap_or_default();
    let distributions = keys
        .iter()
        .map(|k| {
            head.swept
                .get(k)
                .and_then(|v| v.get("distribution"))
                .and_then(|v| v.as_str())
                .map(String::from)
                .ok_or_else(|| {
                    format!(
                        "{}: summary.json has no distribution of {k}",
                        first_dir.display()
                    )
                })
        })
        .collect::<Result<Vec<_>, _>>()?;
    let mut table = SweepTable::new(
        head.scenario.clone(),
        head.seed,
        keys.clone(),
        distributions,
        first.runs,
        head.provenance.clone(),
    );
    crate::sweep::check_capacity(first.runs, keys.len())?;
    let path = out.join("runs.csv");
    let mut staged = Staged::create(&path)?;
    let fail = |e: std::io::Error| format!("cannot write {}: {e}", path.display());
    let mut csv = RunsCsv::new(staged.writer(), &keys).map_err(fail)?;
    for i in 0..first.runs {
        let (records, from) = &mut readers[(i % n) as usize];
        let record = records
            .next()
            .ok_or_else(|| format!("{}: ends before run {i}", from.display()))?
            .map_err(|e| format!("{}: {e}", from.display()))?;
        if record.get(0) != Some(i.to_string().as_str()) {
            return Err(format!(
                "{}: expected run {i}, found {:?}",
                from.display(),
                record.get(0).unwrap_or("")
            ));
        }
        let cells: Vec<&str> = record.iter().collect();
        table
            .push_cells(&cells)
            .map_err(|e| format!("{}: run {i}: {e}", from.display()))?;
        csv.push(&cells).map_err(fail)?;
    }
    for (records, from) in &mut readers {
        if records.next().is_some() {
            return Err(format!(
                "{}: more rows than its shard has runs",
                from.display()
            ));
        }
    }
    csv.finish().map_err(fail)?;
    Ok((table, staged))
}
