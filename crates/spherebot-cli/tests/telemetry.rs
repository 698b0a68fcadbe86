//! `spherebot telemetry` on a pseudo-terminal that plays the robot: frames
//! with garbage, a corrupted and a missing one; the commands it sends; the
//! files it writes, plotted like any other run. (The same tool against the
//! firmware itself in simavr: embedded/sitl/tests/pty.rs.)
#![cfg(unix)]

use serialport::{SerialPort, TTYPort};
use spherebot_link::{
    Boot, Calibration, Command, Decoder, Message, Mode, Setpoint, Telemetry, BOOT_FRAME,
    CALIBRATION_FRAME, COMMAND_FRAME_MAX, LINK_VERSION, TELEMETRY_FRAME,
};
use spherebot_sim::output::read_trajectory_csv;
use std::io::{Read, Write};
use std::os::fd::AsRawFd;
use std::path::PathBuf;
use std::process::{Child, Command as Process, Output, Stdio};
use std::time::{Duration, Instant};

fn temp_dir(stem: &str) -> PathBuf {
    let nanos = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0, |d| d.as_nanos());
    std::env::temp_dir().join(format!(
        "spherebot-telemetry-{stem}-{}-{nanos}",
        std::process::id()
    ))
}

/// A pseudo-terminal: the master (the robot's side) and the slave's path.
fn robot() -> (TTYPort, String) {
    let (mut master, slave) = TTYPort::pair().unwrap();
    master.set_timeout(Duration::from_millis(20)).unwrap();
    let name = slave.name().unwrap();
    // Not inherited by the tool we spawn: our close must hang up its port.
    for fd in [master.as_raw_fd(), slave.as_raw_fd()] {
        // SAFETY: setting a flag on our own open descriptor.
        assert_eq!(
            unsafe { libc::fcntl(fd, libc::F_SETFD, libc::FD_CLOEXEC) },
            0
        );
    }
    // Kept open: bytes written before the tool opens the port wait in the pty.
    std::mem::forget(slave);
    (master, name)
}

fn telemetry(port: &str, out: &PathBuf, extra: &[&str]) -> Child {
    Process::new(env!("CARGO_BIN_EXE_spherebot"))
        .args(["telemetry", "--port", port, "--out"])
        .arg(out)
        .args(extra)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap()
}

fn frame(period: u32, mode: Mode) -> Vec<u8> {
    frame_with(period, mode, 0.5)
}

/// A frame reporting the setpoint θ̇d = `velocity`, x1d = 0.
fn frame_with(period: u32, mode: Mode, velocity: f32) -> Vec<u8> {
    let mut state = [0.0f32; 8];
    state[0] = 0.1 - 0.001 * period as f32;
    state[5] = 0.5;
    let t = Telemetry {
        period,
        mode,
        state,
        torque: [0.5, -0.25],
        setpoint: Setpoint {
            velocity,
            lean: 0.0,
        },
        estimate: [1.0, 0.2],
        reference: [0.1, 0.02],
        servo_half_us: 3000,
        ..Telemetry::default()
    };
    let mut buf = [0u8; TELEMETRY_FRAME];
    let n = t.encode(&mut buf).unwrap();
    buf[..n].to_vec()
}

/// A boot frame as the firmware sends it in period `period` (after a
/// reset, then every 100 periods): the default image.
fn boot_frame(period: u32) -> Vec<u8> {
    boot_frame_of(Boot {
        period,
        ..Boot::default()
    })
}

fn boot_frame_of(b: Boot) -> Vec<u8> {
    let mut buf = [0u8; BOOT_FRAME];
    let n = b.encode(&mut buf).unwrap();
    buf[..n].to_vec()
}

/// Reads what the tool sent until it exits; returns its output and the commands.
fn finish(mut child: Child, master: &mut TTYPort, limit: Duration) -> (Output, Vec<Command>) {
    let mut decoder = Decoder::<Command, COMMAND_FRAME_MAX>::new();
    let mut commands = Vec::new();
    let until = Instant::now() + limit;
    let mut buf = [0u8; 256];
    while child.try_wait().unwrap().is_none() {
        assert!(Instant::now() < until, "spherebot telemetry did not end");
        if let Ok(n) = master.read(&mut buf) {
            for &b in &buf[..n] {
                decoder.push(b);
                commands.extend(std::iter::from_fn(|| decoder.next_message()));
            }
        }
    }
    while let Ok(n) = master.read(&mut buf) {
        if n == 0 {
            break;
        }
        for &b in &buf[..n] {
            decoder.push(b);
            commands.extend(std::iter::from_fn(|| decoder.next_message()));
        }
    }
    (child.wait_with_output().unwrap(), commands)
}

fn json(path: PathBuf) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(&path).unwrap()).unwrap()
}

/// 5 idle then 200 running frames (periods 100..304) with garbage, period
/// 150 corrupted and 200 left out: 203 decoded, 2 lost, at least one CRC
/// error, rows from the first running frame with t from the firmware's
/// count; the CSV reads back and plots; the session ends when the port closes.
#[test]
fn frames_with_noise_and_losses_become_a_run() {
    let (mut master, port) = robot();
    let out = temp_dir("noise");
    let mut bytes = vec![0x5A, 0x00, 0xA5];
    for p in 100..305u32 {
        let mode = if p < 105 { Mode::Idle } else { Mode::Running };
        let mut f = frame(p, mode);
        if p == 150 {
            f[30] ^= 0x01;
        }
        if p == 200 {
            continue;
        }
        if p == 250 {
            bytes.extend([0xA5, 0x5A, 0x81, 0x51, 0x00]);
        }
        bytes.extend(f);
        if p % 100 == 0 {
            bytes.extend(boot_frame(p));
        }
        if p == 101 {
            let c = Calibration {
                gyro_bias: [0.02, -0.015, 0.01],
                lean: -0.4321,
                pitch: 0.0,
                restarts: 1,
            };
            let mut buf = [0u8; CALIBRATION_FRAME];
            let n = c.encode(&mut buf).unwrap();
            bytes.extend(&buf[..n]);
        }
    }
    let child = telemetry(&port, &out, &["--duration", "20", "--mcap"]);
    std::thread::sleep(Duration::from_millis(300));
    master.write_all(&bytes).unwrap();
    // No --send: nothing comes back. Hang up once the tool has read it all.
    std::thread::sleep(Duration::from_millis(500));
    let mut back = [0u8; 64];
    assert!(master.read(&mut back).is_err(), "the tool sent something");
    drop(master);
    let output = child.wait_with_output().unwrap();
    assert!(
        output.status.success(),
        "{}",
        String::from_utf8_lossy(&output.stderr)
    );
    let stdout = String::from_utf8_lossy(&output.stdout);
    assert!(stdout.contains("ended by the port closed"), "{stdout}");
    assert!(
        output.stderr.is_empty(),
        "quiet when stderr is no terminal: {}",
        String::from_utf8_lossy(&output.stderr)
    );

    let link = json(out.join("link.json"));
    assert_eq!(
        link["identity"],
        "spherebot-firmware board=nano33ble controller=uesmc preset=robust period_ms=10 features=",
        "{link}"
    );
    assert_eq!(link["reset"], "power-on", "{link}");
    let c = &link["calibration"];
    assert_eq!(c["restarts"], 1, "{link}");
    assert!(
        (c["lean_rad"].as_f64().unwrap() + 0.4321).abs() < 1e-6,
        "{link}"
    );
    assert!(
        (c["gyro_bias_rad_s"][1].as_f64().unwrap() + 0.015).abs() < 1e-6,
        "{link}"
    );
    assert_eq!(link["malformed"], 0, "{link}");
    assert_eq!(link["frames"], 203, "{link}");
    assert_eq!(link["lost"], 2, "{link}");
    assert!(link["crc_errors"].as_u64().unwrap() >= 1, "{link}");
    assert!(link["resyncs"].as_u64().unwrap() >= 2, "{link}");
    assert_eq!(link["restarts"], 0);
    assert_eq!(
        (link["first_period"].as_u64(), link["last_period"].as_u64()),
        (Some(100), Some(304))
    );
    assert_eq!(link["rows"], 198);

    let text = std::fs::read(out.join("trajectory.csv")).unwrap();
    let rows = read_trajectory_csv(text.as_slice()).unwrap();
    assert_eq!(rows.len(), 198);
    assert_eq!(rows[0].t, 0.0);
    let last = rows.last().unwrap();
    assert!((last.t - 1.99).abs() < 1e-12, "{}", last.t);
    assert_eq!(last.x[0], f64::from(0.1 - 0.001 * 304f32));
    assert_eq!(last.torque, [0.5, -0.25]);
    assert!(last.disturbance[0].is_nan());
    // run.mcap: a /state and a /link message per row, the link's counters
    // at the last row those of the session's end.
    let mcap = std::fs::read(out.join("run.mcap")).unwrap();
    let mut counts = std::collections::BTreeMap::new();
    let mut last_link = serde_json::Value::Null;
    for m in mcap::MessageStream::new(&mcap).unwrap() {
        let m = m.unwrap();
        *counts.entry(m.channel.topic.clone()).or_insert(0) += 1;
        if m.channel.topic == "/link" {
            last_link = serde_json::from_slice(&m.data).unwrap();
        }
    }
    for topic in ["/state", "/estimate", "/pose", "/link"] {
        assert_eq!(counts.get(topic), Some(&198), "{topic}: {counts:?}");
    }
    assert_eq!(last_link["frames"], 203, "{last_link}");
    assert_eq!(last_link["lost"], 2, "{last_link}");
    let metrics = json(out.join("metrics.json"));
    assert_eq!(metrics["max_abs_tau_x"], 0.5);
    assert_eq!(metrics["x3_err_final"], serde_json::Value::Null);
    assert_eq!(metrics["diverged"], false);
    // No temporary file left behind.
    let names: Vec<String> = std::fs::read_dir(&out)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    assert!(names.iter().all(|n| !n.contains(".partial-")), "{names:?}");

    let figures = out.join("figures");
    let series = [spherebot_plot::Series {
        label: "telemetry",
        rows: &rows,
        has_estimate: true,
        diverged: None,
    }];
    let written = spherebot_plot::write_figures(&figures, "telemetry", &series).unwrap();
    assert_eq!(written.len(), 2 * spherebot_plot::STEMS.len());
    for p in written {
        assert!(
            std::fs::metadata(&p).unwrap().len() > 1000,
            "{}",
            p.display()
        );
    }
    std::fs::remove_dir_all(&out).unwrap();
}

/// --send start setpoint=…: sent in order once the robot is heard, Start
/// repeated while it stays idle (three times in all), heartbeats every
/// 100 ms, Stop at the end (--duration); the loop never closed, so no rows
/// and no metrics.json.
#[test]
fn commands_go_out_once_the_robot_is_heard() {
    let (mut master, port) = robot();
    let out = temp_dir("commands");
    let child = telemetry(
        &port,
        &out,
        &[
            "--duration",
            "2",
            "--send",
            "start",
            "--send",
            "setpoint=0.3,0.01",
        ],
    );
    // Silent for 0.3 s (nothing may be sent), then idle frames at 100 Hz.
    let begin = Instant::now();
    let mut decoder = Decoder::<Command, COMMAND_FRAME_MAX>::new();
    let mut early = Vec::new();
    let mut buf = [0u8; 256];
    while begin.elapsed() < Duration::from_millis(300) {
        if let Ok(n) = master.read(&mut buf) {
            for &b in &buf[..n] {
                decoder.push(b);
                early.extend(std::iter::from_fn(|| decoder.next_message()));
            }
        }
    }
    assert!(early.is_empty(), "{early:?}");
    let mut commands = Vec::new();
    let mut p = 0;
    while begin.elapsed() < Duration::from_millis(1900) {
        master.write_all(&frame(p, Mode::Idle)).unwrap();
        p += 1;
        if let Ok(n) = master.read(&mut buf) {
            for &b in &buf[..n] {
                decoder.push(b);
                commands.extend(std::iter::from_fn(|| decoder.next_message()));
            }
        }
    }
    let (output, rest) = finish(child, &mut master, Duration::from_secs(20));
    commands.extend(rest);
    assert!(
        output.status.success(),
        "{}",
        String::from_utf8_lossy(&output.stderr)
    );
    assert_eq!(commands[0], Command::Start, "{commands:?}");
    let asked = Command::Setpoint(Setpoint {
        velocity: 0.3,
        lean: 0.01,
    });
    assert_eq!(commands[1], asked);
    // The robot keeps reporting its own setpoint: sent again three times, identical.
    let setpoints: Vec<_> = commands
        .iter()
        .filter(|c| matches!(c, Command::Setpoint(_)))
        .collect();
    assert_eq!(setpoints, vec![&asked; 4], "{commands:?}");
    assert_eq!(commands.last(), Some(&Command::Stop));
    let starts = commands.iter().filter(|c| **c == Command::Start).count();
    assert_eq!(starts, 3, "{commands:?}");
    // About 1.6 s of heartbeats at 10 Hz.
    let beats = commands
        .iter()
        .filter(|c| **c == Command::Heartbeat)
        .count();
    assert!(
        (10..=20).contains(&beats),
        "{beats} heartbeats: {commands:?}"
    );
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert!(
        stderr.contains("still reports idle after 3 starts"),
        "{stderr}"
    );
    assert!(stderr.contains("loop never closed"), "{stderr}");
    let text = std::fs::read_to_string(out.join("trajectory.csv")).unwrap();
    assert_eq!(text.lines().count(), 1, "{text}");
    assert!(!out.join("metrics.json").exists());
    assert_eq!(json(out.join("link.json"))["ended_by"], "--duration");
    std::fs::remove_dir_all(&out).unwrap();
}

/// A port that does not exist, or is no terminal: one line, exit code 1.
#[test]
fn a_bad_port_is_a_one_line_error() {
    for port in ["/nonexistent/tty", "/dev/null"] {
        let out = temp_dir("bad");
        let output = telemetry(port, &out, &[]).wait_with_output().unwrap();
        assert_eq!(output.status.code(), Some(1));
        let stderr = String::from_utf8_lossy(&output.stderr);
        assert_eq!(stderr.lines().count(), 1, "{stderr}");
        assert!(
            stderr.starts_with(&format!("error: cannot open serial port {port}: ")),
            "{stderr}"
        );
        assert!(!out.exists());
    }
}

/// Ctrl-C (SIGINT) ends the session like --duration: files complete, the
/// end named; a command typed on stdin (--stdin) goes out, a bad one is a
/// one-line complaint, not the end of the session.
#[test]
fn ctrl_c_finishes_and_writes_and_stdin_takes_commands() {
    let (mut master, port) = robot();
    let out = temp_dir("ctrl-c");
    let mut child = Process::new(env!("CARGO_BIN_EXE_spherebot"))
        .args(["telemetry", "--stdin", "--port", &port, "--out"])
        .arg(&out)
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let mut stdin = child.stdin.take().unwrap();
    // A line that is not UTF-8 (then the next still counts), a bad command.
    stdin
        .write_all(b"warp 9\n\xff\xfe stop\nsetpoint=0.25\n")
        .unwrap();
    let mut decoder = Decoder::<Command, COMMAND_FRAME_MAX>::new();
    let mut commands = Vec::new();
    let mut buf = [0u8; 256];
    let begin = Instant::now();
    for p in 0..60u32 {
        let mode = if p < 10 { Mode::Idle } else { Mode::Running };
        // The robot reports the setpoint the tool sends.
        master.write_all(&frame_with(p, mode, 0.25)).unwrap();
        if let Ok(n) = master.read(&mut buf) {
            for &b in &buf[..n] {
                decoder.push(b);
                commands.extend(std::iter::from_fn(|| decoder.next_message()));
            }
        }
    }
    assert!(begin.elapsed() < Duration::from_secs(10));
    std::thread::sleep(Duration::from_millis(200));
    // SAFETY: signalling our own child.
    assert_eq!(unsafe { libc::kill(child.id() as i32, libc::SIGINT) }, 0);
    let (output, rest) = finish(child, &mut master, Duration::from_secs(20));
    commands.extend(rest);
    assert!(
        output.status.success(),
        "{}",
        String::from_utf8_lossy(&output.stderr)
    );
    assert_eq!(
        commands,
        vec![Command::Setpoint(Setpoint {
            velocity: 0.25,
            lean: 0.0
        })],
        "no start asked for: no heartbeat, no stop"
    );
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert!(stderr.contains("unknown command \"warp 9\""), "{stderr}");
    assert!(stderr.contains("not UTF-8"), "{stderr}");
    let link = json(out.join("link.json"));
    assert_eq!(link["ended_by"], "Ctrl-C");
    assert_eq!(link["frames"], 60);
    let rows =
        read_trajectory_csv(std::fs::File::open(out.join("trajectory.csv")).unwrap()).unwrap();
    assert_eq!(rows.len(), 50);
    assert!(out.join("metrics.json").exists());
    std::fs::remove_dir_all(&out).unwrap();
}

/// A session that hears only noise, whatever it sends: exit code 1 with
/// one line, and the files (link.json) still written.
#[test]
fn telemetry_exits_1_when_no_valid_frame_was_heard() {
    let (mut master, port) = robot();
    let out = temp_dir("no-frame");
    master.write_all(b"\x00\xffnot a frame\r\n").unwrap();
    let child = telemetry(&port, &out, &["--duration", "0.5", "--send", "start"]);
    let (output, _) = finish(child, &mut master, Duration::from_secs(20));
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert_eq!(output.status.code(), Some(1), "{stderr}");
    assert!(stderr.contains("no valid frame heard"), "{stderr}");
    assert!(out.join("link.json").exists());
    std::fs::remove_dir_all(&out).unwrap();
}

/// An image that speaks another link version ends the session at its boot
/// frame: one line naming both versions, exit 1, Stop sent, files written;
/// an image that sends no boot frame is talked to, with one warning.
#[test]
fn the_boot_frame_is_checked() {
    let (mut master, port) = robot();
    let out = temp_dir("incompatible");
    let mut bytes = frame(0, Mode::Idle);
    bytes.extend(boot_frame_of(Boot {
        link_version: LINK_VERSION + 1,
        ..Boot::default()
    }));
    for p in 1..50 {
        bytes.extend(frame(p, Mode::Idle));
    }
    // The tool first: the pty holds only a few kB unread.
    let child = telemetry(&port, &out, &["--duration", "10", "--send", "start"]);
    master.write_all(&bytes).unwrap();
    let (output, commands) = finish(child, &mut master, Duration::from_secs(20));
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert_eq!(output.status.code(), Some(1), "{stderr}");
    let line = format!(
        "link version {}, this tool version {LINK_VERSION}",
        LINK_VERSION + 1
    );
    assert!(stderr.contains(&line), "{stderr}");
    assert_eq!(stderr.trim().lines().count(), 1, "{stderr}");
    assert_eq!(commands.last(), Some(&Command::Stop), "{commands:?}");
    let link = json(out.join("link.json"));
    assert_eq!(link["ended_by"], "an incompatible image", "{link}");
    std::fs::remove_dir_all(&out).unwrap();

    let (mut master, port) = robot();
    let out = temp_dir("no-boot");
    let bytes: Vec<u8> = (0..250).flat_map(|p| frame(p, Mode::Idle)).collect();
    let child = telemetry(&port, &out, &["--duration", "3"]);
    master.write_all(&bytes).unwrap();
    let (output, _) = finish(child, &mut master, Duration::from_secs(20));
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert!(output.status.success(), "{stderr}");
    assert!(stderr.contains("sent no boot frame"), "{stderr}");
    assert!(json(out.join("link.json"))["identity"].is_null());
    std::fs::remove_dir_all(&out).unwrap();
}
