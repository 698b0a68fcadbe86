//! `spherebot telemetry` against the firmware in the loop, through the
//! pseudo-terminal of `spherebot-sitl --pty`: the same tool a robot builder
//! points at the robot's serial port, end to end without hardware. Needs the
//! test image (the stand-ins, as tests/firmware.rs) and the `spherebot` binary
//! (`SPHEREBOT_CLI`, default the workspace's target/release/spherebot);
//! without the binary it prints one "skipped" line.

use spherebot_sim::output::read_trajectory_csv;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

fn manifest(path: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join(path)
}

fn json(path: &Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap()
}

/// 20 s of section 4 (corrected UESMC at 100 Hz, the MPU6050-like sensor)
/// where the PC is `spherebot telemetry --send start`: it starts the
/// firmware and keeps it alive with its heartbeats (every frame after the
/// start is running: the 0.5 s link timeout never fired), decodes every
/// frame the bench decoded from the same UART (same count, same periods,
/// same states), loses none, and writes a trajectory that reads back and
/// plots.
#[test]
fn telemetry_over_a_pseudo_terminal_decodes_every_frame() {
    let cli = std::env::var_os("SPHEREBOT_CLI")
        .map(PathBuf::from)
        .unwrap_or_else(|| manifest("../../target/release/spherebot"));
    if !cli.is_file() {
        println!(
            "sitl: skipped: telemetry over a pseudo-terminal: no spherebot binary at {} (cargo build --release -p spherebot-cli, or set SPHEREBOT_CLI)",
            cli.display()
        );
        return;
    }
    // The test image (stand-ins, 100 Hz on the 328P): the pseudo-terminal
    // and the tool are under test here, not the image.
    let elf = std::env::var_os("SPHEREBOT_TEST_STAND_IN_ELF")
        .map(PathBuf::from)
        .unwrap_or_else(|| manifest("../target/test/firmware-nano-test-stand-in.elf"));
    assert!(
        elf.is_file(),
        "{} missing: build the test image first (bash .ci/embedded)",
        elf.display()
    );
    let dir = std::env::temp_dir().join(format!("spherebot-sitl-pty-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let link = dir.join("robot");
    let (sitl_out, tel_out) = (dir.join("sitl"), dir.join("telemetry"));

    let wall = Instant::now();
    let sitl = Command::new(env!("CARGO_BIN_EXE_spherebot-sitl"))
        .arg("--scenario")
        .arg(manifest("scenarios/section4-firmware.toml"))
        .arg("--firmware")
        .arg(&elf)
        .arg("--out")
        .arg(&sitl_out)
        .arg("--pty")
        .arg(&link)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    while !link.exists() {
        assert!(
            wall.elapsed() < Duration::from_secs(30),
            "no pseudo-terminal at {}",
            link.display()
        );
        std::thread::sleep(Duration::from_millis(20));
    }
    let tel = Command::new(&cli)
        .args([
            "telemetry",
            "--send",
            "start",
            "--duration",
            "120",
            "--port",
        ])
        .arg(&link)
        .arg("--out")
        .arg(&tel_out)
        .output()
        .unwrap();
    let sitl = sitl.wait_with_output().unwrap();
    let wall = wall.elapsed().as_secs_f64();
    let text = |b: &[u8]| String::from_utf8_lossy(b).into_owned();
    assert!(
        sitl.status.success(),
        "spherebot-sitl: {}{}",
        text(&sitl.stdout),
        text(&sitl.stderr)
    );
    assert!(
        tel.status.success(),
        "spherebot telemetry: {}",
        text(&tel.stderr)
    );
    assert!(
        text(&tel.stdout).contains("ended by the port closed"),
        "{}",
        text(&tel.stdout)
    );

    // The bench's own decode of the same UART bytes.
    let mut reader = csv::Reader::from_path(sitl_out.join("telemetry.csv")).unwrap();
    let header = reader.headers().unwrap().clone();
    let col = |name: &str| header.iter().position(|h| h == name).unwrap();
    let (period, mode, x1) = (col("period"), col("mode"), col("x1"));
    let bench: Vec<(u64, String, f32)> = reader
        .records()
        .map(|r| {
            let r = r.unwrap();
            (
                r[period].parse().unwrap(),
                r[mode].to_string(),
                r[x1].parse().unwrap(),
            )
        })
        .collect();
    let link_json = json(&tel_out.join("link.json"));
    println!(
        "sitl: telemetry over a pseudo-terminal: {} frames decoded by spherebot telemetry of {} sent, lost {}, CRC errors {}, dropped bytes {}, {:.1} frames/s over {:.1} s wall ({wall:.1} s in all)",
        link_json["frames"],
        bench.len(),
        link_json["lost"],
        link_json["crc_errors"],
        link_json["dropped_bytes"],
        link_json["frames_per_second"].as_f64().unwrap(),
        link_json["seconds"].as_f64().unwrap()
    );
    assert!(bench.len() >= 2000, "{} frames", bench.len());
    assert_eq!(link_json["frames"], bench.len(), "{link_json}");
    for key in [
        "lost",
        "crc_errors",
        "dropped_bytes",
        "malformed",
        "resyncs",
        "restarts",
    ] {
        assert_eq!(link_json[key], 0, "{key}: {link_json}");
    }
    assert_eq!(link_json["first_period"], bench[0].0);
    assert_eq!(link_json["last_period"], bench.last().unwrap().0);
    for w in bench.windows(2) {
        assert_eq!(w[1].0, w[0].0 + 1, "the firmware skipped a period");
    }
    // Started by the tool and kept running by its heartbeats to the end.
    let first_run = bench.iter().position(|b| b.1 == "Running").unwrap();
    assert!(first_run < 10, "the start came {first_run} periods late");
    assert!(
        bench[first_run..].iter().all(|b| b.1 == "Running"),
        "the loop did not stay closed"
    );

    // The tool's trajectory: one row per frame from the loop's closing, the
    // same estimated states as the bench decoded, t from the firmware's count.
    let rows =
        read_trajectory_csv(std::fs::File::open(tel_out.join("trajectory.csv")).unwrap()).unwrap();
    assert_eq!(rows.len(), bench.len() - first_run);
    for (k, (row, b)) in rows.iter().zip(&bench[first_run..]).enumerate() {
        assert_eq!(row.x[0], f64::from(b.2), "row {k}");
        assert!(
            (row.t - k as f64 * 0.01).abs() < 1e-9,
            "row {k}: t = {}",
            row.t
        );
    }
    let figures = spherebot_plot::write_figures(
        &dir.join("figures"),
        "telemetry",
        &[spherebot_plot::Series {
            label: "firmware",
            rows: &rows,
            has_estimate: true,
            diverged: None,
        }],
    )
    .unwrap();
    assert_eq!(figures.len(), 2 * spherebot_plot::STEMS.len());

    // The plant under the tool's commands (the bounds are tests/firmware.rs's subject).
    let m = json(&sitl_out.join("metrics.json"));
    println!(
        "sitl: telemetry over a pseudo-terminal: section 4 under the tool's start and heartbeats: x1(20 s) = {:.3e} rad, max |x6 - θ̇d| after 6 s = {:.3} rad/s",
        m["x1_final"].as_f64().unwrap(),
        m["max_abs_e6_after_6s"].as_f64().unwrap()
    );
    std::fs::remove_dir_all(&dir).unwrap();
}
