//! `spherebot telemetry`: a session with the robot over its serial link.
//!
//! Reads the firmware's telemetry frames (spherebot-link's decoder), shows
//! live values and link health on stderr when it is a terminal, sends the
//! command frames asked for (and heartbeats while the robot is started), and
//! writes trajectory.csv and metrics.json as `simulate` does (spherebot-sim's
//! writer and metrics, through `spherebot_sim::telemetry`) plus link.json.
//! Files are written under a temporary name and renamed when complete.
//!
//! The image's boot frame (after a reset, then once a second) is checked:
//! an image that speaks another link version or runs at another period
//! ends the session with one line. Without `--port` the one Bluetooth or
//! USB-serial port is used (`ports`); `--list-ports` lists them.

mod ports;

use crate::common::{report, Failure, Outcome};
use spherebot_core::gains::{Gain, GAIN_NAMES};
use spherebot_core::RobotParams;
use spherebot_link::board::BAUD;
use spherebot_link::session::START_ATTEMPTS;
use spherebot_link::{
    fault_names, setpoint_in_range, Boot, Calibration, Command, Decoder, LinkHealth, Message, Poll,
    Session, Setpoint, Telemetry, Uplink, BRINGUP_DUTY_MAX, COMMAND_FRAME_MAX, JOG_HALF_US,
    MAX_SETPOINT_LEAN, MAX_SETPOINT_VELOCITY, UPLINK_FRAME_MAX,
};
use spherebot_sim::files::{commit_all, stage_json, OutputDir, Staged};
use spherebot_sim::mcap_log::McapRows;
use spherebot_sim::output::one_line;
use spherebot_sim::report::{MetricsReport, Provenance, Source};
use spherebot_sim::sink::{CsvRows, RowSink};
use spherebot_sim::telemetry::{Recording, PERIOD};
use std::collections::VecDeque;
use std::io::{BufRead, IsTerminal, Read, Write};
use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc;
use std::time::{Duration, Instant};

/// The options of the command.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// The serial device: the robot's Bluetooth or USB serial port, or the
    /// SITL's pseudo-terminal (e.g. /dev/rfcomm0, /dev/ttyUSB0, COM5)
    /// [default: the only Bluetooth or USB-serial port of this computer;
    /// --list-ports shows them].
    #[arg(long, value_name = "DEV")]
    pub port: Option<String>,

    /// List this computer's serial ports (name, kind, what USB says it is)
    /// and exit.
    #[arg(long, conflicts_with_all = ["port", "send", "stdin", "duration", "mcap", "out"])]
    pub list_ports: bool,

    /// Serial rate, baud (the firmware's is 115200).
    #[arg(long, value_name = "B", default_value_t = BAUD, value_parser = clap::value_parser!(u32).range(50..=4_000_000))]
    pub baud: u32,

    /// Directory for trajectory.csv, metrics.json and link.json, created if
    /// missing [default: out/telemetry].
    #[arg(long, value_name = "DIR")]
    pub out: Option<PathBuf>,

    /// End the session after this many seconds (wall clock) [default: at
    /// Ctrl-C or when the port closes].
    #[arg(long, value_name = "S", value_parser = positive_seconds, allow_hyphen_values = true)]
    pub duration: Option<f64>,

    /// A command to send once the robot is heard, in order (repeatable):
    /// start, stop, heartbeat, setpoint=VELOCITY[,LEAN] (θ̇d rad/s, x1d rad),
    /// drive=SPEED,HEADING (m/s, rad), waypoint=X,Y (m, appended to the
    /// path; stop clears it), gain=NAME=VALUE (a name of spherebot's gain table, e.g. k1=20;
    /// checked as the firmware checks it; the robot answers with the fault
    /// bit gain-set or gain-refused in the next period's frame); bring-up,
    /// only while the robot is idle: servo=US (hold the servo at this pulse,
    /// 500..2500 µs) and motor=DUTY (open-loop duty, -63..63), each for
    /// 0.5 s (send again to hold on; start or stop ends it).
    ///
    /// Commands go one per 5 ms at most. After start, a heartbeat goes when
    /// nothing was sent for 100 ms (the firmware fails safe after 0.5 s
    /// without a command), start is repeated if the robot still reports idle
    /// 0.5 s later (at most 3 times in a row), the last setpoint is sent
    /// again when the robot reports another (at most 3 times), and the
    /// session ends by sending stop (spherebot_link::session).
    #[arg(long, value_name = "CMD", value_parser = parse_command)]
    pub send: Vec<Command>,

    /// Also read commands from stdin, one per line, in the syntax of --send.
    #[arg(long)]
    pub stdin: bool,

    /// Also write DIR/run.mcap for Foxglove or PlotJuggler (channels /state,
    /// /estimate, /pose, and /link with the link's health; docs/VIEWING.md).
    #[arg(long)]
    pub mcap: bool,
}

fn positive_seconds(s: &str) -> Result<f64, String> {
    match s.parse::<f64>() {
        Ok(v) if v.is_finite() && v > 0.0 => Ok(v),
        _ => Err(format!("must be a positive number of seconds (got {s:?})")),
    }
}

fn number(what: &str, s: &str) -> Result<f32, String> {
    match s.trim().parse::<f32>() {
        Ok(v) if v.is_finite() => Ok(v),
        _ => Err(format!("{what}: not a finite number: {s:?}")),
    }
}

/// One command in the syntax of `--send`.
pub fn parse_command(s: &str) -> Result<Command, String> {
    let s = s.trim();
    let (name, value) = s.split_once('=').unwrap_or((s, ""));
    match (name, value) {
        ("start", "") => Ok(Command::Start),
        ("stop", "") => Ok(Command::Stop),
        ("heartbeat", "") => Ok(Command::Heartbeat),
        ("setpoint", v) if !v.is_empty() => {
            let (velocity, lean) = v.split_once(',').unwrap_or((v, "0"));
            let setpoint = Setpoint {
                velocity: number("setpoint velocity", velocity)?,
                lean: number("setpoint lean", lean)?,
            };
            // The firmware's own check (it would refuse it with SETPOINT_REFUSED).
            if !setpoint_in_range(&setpoint) {
                return Err(format!(
                    "setpoint: |velocity| must be <= {MAX_SETPOINT_VELOCITY} rad/s and |lean| <= {MAX_SETPOINT_LEAN} rad (got {v:?})"
                ));
            }
            Ok(Command::Setpoint(setpoint))
        }
        ("servo", v) if !v.is_empty() => {
            let us = number("servo pulse", v)?;
            let half_us = (2.0 * us).round();
            let (lo, hi) = (f32::from(JOG_HALF_US.0), f32::from(JOG_HALF_US.1));
            if !(lo..=hi).contains(&half_us) {
                return Err(format!(
                    "servo: the pulse must be within {}..{} us (got {v:?})",
                    lo / 2.0,
                    hi / 2.0
                ));
            }
            Ok(Command::ServoJog {
                half_us: half_us as u16,
            })
        }
        ("motor", v) if !v.is_empty() => match v.trim().parse::<i16>() {
            Ok(duty) if duty.unsigned_abs() <= BRINGUP_DUTY_MAX as u16 => {
                Ok(Command::MotorDuty { duty })
            }
            _ => Err(format!(
                "motor: the duty must be an integer within -{BRINGUP_DUTY_MAX}..{BRINGUP_DUTY_MAX} (got {v:?})"
            )),
        },
        ("drive", v) if !v.is_empty() => {
            let (speed, heading) = v
                .split_once(',')
                .ok_or_else(|| format!("drive: expected drive=SPEED,HEADING (got {s:?})"))?;
            Ok(Command::Drive {
                speed: number("drive speed", speed)?,
                heading: number("drive heading", heading)?,
            })
        }
        ("waypoint", v) if !v.is_empty() => {
            let (x, y) = v
                .split_once(',')
                .ok_or_else(|| format!("waypoint: expected waypoint=X,Y (got {s:?})"))?;
            Ok(Command::Waypoint {
                x: number("waypoint x", x)?,
                y: number("waypoint y", y)?,
            })
        }
        ("gain", v) => {
            let (gain, value) = v
                .split_once('=')
                .ok_or_else(|| format!("gain: expected gain=NAME=VALUE (got {s:?})"))?;
            let gain = Gain::from_name(gain.trim())
                .ok_or_else(|| format!("gain: unknown gain {gain:?} (gains: {})", GAIN_NAMES.join(", ")))?;
            let value = value
                .trim()
                .parse::<f32>()
                .map_err(|_| format!("gain value: not a number: {value:?}"))?;
            // The firmware's own check (it would refuse it with GAIN_REFUSED).
            gain.check_running(value).map_err(|e| format!("gain: {e}"))?;
            Ok(Command::SetGain {
                index: gain.index(),
                value,
            })
        }
        _ => Err(format!(
            "unknown command {s:?} (commands: start, stop, heartbeat, setpoint=VELOCITY[,LEAN], gain=NAME=VALUE, servo=US, motor=DUTY, drive=SPEED,HEADING, waypoint=X,Y)"
        )),
    }
}

/// How a session ends when the device goes away.
const PORT_CLOSED: &str = "the port closed";

/// Set by Ctrl-C: finish the session and write.
static STOP: AtomicBool = AtomicBool::new(false);

/// The status line's refresh.
const REFRESH: Duration = Duration::from_millis(200);

/// Writes one command frame to the port.
fn write_command(port: &mut dyn Write, c: &Command) -> Result<(), String> {
    let mut buf = [0u8; COMMAND_FRAME_MAX];
    let n = c
        .encode(&mut buf)
        .map_err(|e| format!("cannot encode {c:?}: {e}"))?;
    port.write_all(&buf[..n])
        .and_then(|()| port.flush())
        .map_err(|e| format!("cannot write to the port: {e}"))
}

/// What the session sends and when: the commands asked for, in a queue
/// that spherebot-link's [`Session`] takes from at its pace, with its
/// heartbeats, Start retries and setpoint re-sends.
struct Sender {
    queue: VecDeque<Command>,
    session: Session,
    begin: Instant,
}

impl Sender {
    /// The session's clock, ms.
    fn ms(&self, now: Instant) -> u64 {
        now.saturating_duration_since(self.begin).as_millis() as u64
    }

    fn received(&mut self, frame: &Telemetry, now: Instant) {
        let ms = self.ms(now);
        self.session.received(frame, ms);
    }

    /// Sends what is due at `now`.
    fn poll(&mut self, port: &mut dyn Write, now: Instant) -> Result<(), String> {
        let ms = self.ms(now);
        loop {
            match self.session.poll(ms, self.queue.front()) {
                Poll::Wait => return Ok(()),
                Poll::Send { command, queued } => {
                    if queued {
                        self.queue.pop_front();
                    }
                    return write_command(port, &command);
                }
                Poll::Refused(c) => {
                    self.queue.pop_front();
                    report(&format!(
                        "telemetry: not sent, the robot would refuse it: {c:?}"
                    ));
                }
                Poll::StartUnanswered => report(&format!(
                    "telemetry: warning: the robot still reports idle after {START_ATTEMPTS} starts"
                )),
            }
        }
    }
}

/// Frames per second over the last second or so.
struct Rate {
    mark: (Instant, u32),
    value: f64,
}

impl Rate {
    fn update(&mut self, now: Instant, frames: u32) -> f64 {
        let dt = (now - self.mark.0).as_secs_f64();
        if dt >= 1.0 {
            self.value = f64::from(frames - self.mark.1) / dt;
            self.mark = (now, frames);
        }
        self.value
    }
}

fn status(f: &Telemetry, h: &LinkHealth, rate: f64, elapsed: f64) -> String {
    let faults: Vec<&str> = fault_names(f.faults).collect();
    let faults = if faults.is_empty() {
        "none".to_string()
    } else {
        faults.join(",")
    };
    let x = &f.state;
    format!(
        "{elapsed:6.1} s {:<8} {rate:5.1} fr/s  frames {} lost {} crc {} resync {}  x1 {:+.4} x3 {:+.3} x6 {:+.3} (θ̇d {:+.2}) x7 {:+.3}  τ {:+.2} {:+.2}  awake {} µs  faults {faults}",
        format!("{:?}", f.mode).to_lowercase(),
        h.frames, h.lost, h.crc_errors, h.resyncs, x[0], x[2], x[5], f.setpoint.velocity, x[6], f.torque[0], f.torque[1], f.awake_us,
    )
}

/// Frames heard without a boot frame before `telemetry` warns that the
/// image's identity is unchecked (2 s: two of its once-a-second boot frames).
const BOOT_WAIT_FRAMES: u32 = 200;

/// The port given, or the one found.
fn port_name(args: &Args) -> Result<String, Failure> {
    if let Some(p) = &args.port {
        return Ok(p.clone());
    }
    let found = ports::available().map_err(Failure::Error)?;
    let chosen = ports::choose(&found).map_err(Failure::Error)?;
    report(&format!(
        "telemetry: no --port given: using {}",
        ports::mention(chosen)
    ));
    Ok(chosen.port_name.clone())
}

/// `--list-ports`.
fn list_ports() -> Outcome {
    let found = ports::available().map_err(Failure::Error)?;
    let mut out = std::io::stdout().lock();
    if found.is_empty() {
        let _ = writeln!(out, "no serial ports");
    }
    for p in &found {
        let _ = writeln!(out, "{}", ports::describe(p));
    }
    Ok(())
}

/// The calibration report for a builder: the gyro's bias and the pose the
/// robot was switched on in, in degrees.
fn calibration_line(c: &Calibration) -> String {
    let [x, y, z] = c.gyro_bias.map(|v| v.to_degrees());
    format!(
        "telemetry: calibration: gyro bias {x:+.3} {y:+.3} {z:+.3} °/s, box lean {:+.2}°, pitch {:+.2}° at rest, {} restart(s) (the robot moved)",
        c.lean.to_degrees(),
        c.pitch.to_degrees(),
        c.restarts
    )
}

/// Says what the robot runs when it is first heard (on a terminal: the
/// identity is in link.json either way), and when it reset.
fn heard_boot(before: Option<&Boot>, b: &Boot, live: bool) {
    match before {
        None if live => report(&format!(
            "telemetry: robot: {b} (last reset: {})",
            b.reset.name()
        )),
        Some(old) if b.period < old.period => report(&format!(
            "telemetry: warning: the robot reset ({}): {b}",
            b.reset.name()
        )),
        _ => {}
    }
}

/// Runs the command.
pub fn run(args: &Args) -> Outcome {
    if args.list_ports {
        return list_ports();
    }
    let port_name = port_name(args)?;
    let dir = args
        .out
        .clone()
        .unwrap_or_else(|| PathBuf::from("out/telemetry"));
    let mut port = serialport::new(&port_name, args.baud)
        .timeout(Duration::from_millis(20))
        .open()
        .map_err(|e| Failure::Error(format!("cannot open serial port {port_name}: {e}")))?;
    let out = OutputDir::lock(&dir, "spherebot telemetry")?;
    let csv_path = out.join("trajectory.csv");
    // Rows stream into the CSV as frames come; the files are put in place
    // together when the session ends.
    let mut trajectory = Staged::create(&csv_path)?;
    let name = csv_path.display().to_string();
    let run_fail = |e: spherebot_sim::error::RunError| Failure::Error(e.to_string());
    let mut writer = CsvRows::new(trajectory.writer(), PERIOD, &name).map_err(run_fail)?;
    let mcap_path = out.join("run.mcap");
    let mut mcap_file = args.mcap.then(|| Staged::create(&mcap_path)).transpose()?;
    let mcap_name = mcap_path.display().to_string();
    let mut mcap = match &mut mcap_file {
        Some(f) => Some(
            McapRows::new(
                f.writer(),
                PERIOD,
                RobotParams::section4().shell_radius,
                &mcap_name,
            )
            .map_err(run_fail)?,
        ),
        None => None,
    };

    if let Err(e) = ctrlc::set_handler(|| STOP.store(true, Ordering::SeqCst)) {
        report(&one_line(&format!(
            "telemetry: warning: Ctrl-C will end the session without writing: {e}"
        )));
    }
    let commands = args.stdin.then(|| {
        let (tx, rx) = mpsc::channel();
        std::thread::spawn(move || {
            let mut stdin = std::io::stdin().lock();
            let mut line = Vec::new();
            loop {
                line.clear();
                match stdin.read_until(b'\n', &mut line) {
                    Ok(0) => break,
                    Ok(_) => {}
                    Err(e) if e.kind() == std::io::ErrorKind::Interrupted => continue,
                    Err(e) => {
                        report(&format!("telemetry: stdin: {e}; no more commands from it"));
                        break;
                    }
                }
                // A line that is not UTF-8 is refused alone: the next ones still count.
                let Ok(text) = std::str::from_utf8(&line) else {
                    report("telemetry: stdin: a line that is not UTF-8 text, ignored");
                    continue;
                };
                if text.trim().is_empty() {
                    continue;
                }
                match parse_command(text) {
                    Ok(c) => {
                        if tx.send(c).is_err() {
                            break;
                        }
                    }
                    Err(e) => report(&format!("telemetry: {e}")),
                }
            }
        });
        rx
    });

    let live = std::io::stderr().is_terminal();
    let begin = Instant::now();
    let end = args.duration.map(|s| begin + Duration::from_secs_f64(s));
    let mut decoder = Decoder::<Uplink, UPLINK_FRAME_MAX>::new();
    let mut boot: Option<Boot> = None;
    let mut calibration: Option<Calibration> = None;
    let mut incompatible: Option<String> = None;
    let mut warned_no_boot = false;
    let mut health = LinkHealth::default();
    let mut recording = Recording::new();
    let mut latest: Option<Telemetry> = None;
    let mut sender = Sender {
        queue: args.send.iter().copied().collect(),
        session: Session::new(),
        begin,
    };
    let mut rate = Rate {
        mark: (begin, 0),
        value: 0.0,
    };
    let mut next_refresh = begin;
    let mut buf = [0u8; 512];
    let ended_by = 'session: loop {
        if STOP.load(Ordering::SeqCst) {
            break "Ctrl-C";
        }
        let now = Instant::now();
        if end.is_some_and(|e| now >= e) {
            break "--duration";
        }
        match port.read(&mut buf) {
            Ok(0) => break PORT_CLOSED,
            Ok(n) => {
                for &b in &buf[..n] {
                    decoder.push(b);
                    while let Some(message) = decoder.next_message() {
                        let frame = match message {
                            Uplink::Telemetry(frame) => frame,
                            Uplink::Boot(b) => {
                                if let Err(e) = b.compatible() {
                                    incompatible = Some(format!("telemetry: {e} ({b})"));
                                    break 'session "an incompatible image";
                                }
                                heard_boot(boot.as_ref(), &b, live);
                                boot = Some(b);
                                continue;
                            }
                            Uplink::Calibration(c) => {
                                if live {
                                    report(&calibration_line(&c));
                                }
                                calibration = Some(c);
                                continue;
                            }
                        };
                        health.record(&frame, decoder.stats());
                        if let Some((index, row)) = recording.push(&frame) {
                            writer.push(index, &row).map_err(run_fail)?;
                            if let Some(m) = &mut mcap {
                                m.push(index, &row).map_err(run_fail)?;
                                m.push_link(row.t, &health).map_err(run_fail)?;
                            }
                        }
                        sender.received(&frame, now);
                        latest = Some(frame);
                    }
                }
                health.update(decoder.stats());
                if boot.is_none() && !warned_no_boot && health.frames >= BOOT_WAIT_FRAMES {
                    warned_no_boot = true;
                    report("telemetry: warning: the robot sent no boot frame: its image's identity is unchecked (an AVR image, or one built before the boot frame)");
                }
            }
            Err(e) if e.kind() == std::io::ErrorKind::TimedOut => {}
            Err(e) if e.kind() == std::io::ErrorKind::Interrupted => {}
            Err(_) => break PORT_CLOSED,
        }
        if let Some(rx) = &commands {
            sender.queue.extend(rx.try_iter());
        }
        sender.poll(&mut port, now).map_err(Failure::Error)?;
        let fps = rate.update(now, health.frames);
        if live && now >= next_refresh {
            next_refresh = now + REFRESH;
            if let Some(f) = &latest {
                let line = status(f, &health, fps, (now - begin).as_secs_f64());
                eprint!("\r{line}\x1b[K");
            } else {
                eprint!(
                    "\rwaiting for telemetry on {} ({} bytes of noise)\x1b[K",
                    port_name, health.dropped_bytes
                );
            }
        }
    };
    if live {
        eprintln!();
    }
    let mut sent = sender.session.sent();
    if (sender.session.started() || incompatible.is_some()) && ended_by != PORT_CLOSED {
        // Leave the robot idle rather than to its link timeout.
        match write_command(&mut port, &Command::Stop) {
            Ok(()) => sent += 1,
            Err(e) => report(&format!("telemetry: warning: stop not sent: {e}")),
        }
    }
    let elapsed = begin.elapsed().as_secs_f64();

    writer.finish().map_err(run_fail)?;
    mcap.map(McapRows::finish).transpose().map_err(run_fail)?;
    let mut staged: Vec<Staged> = std::iter::once(trajectory).chain(mcap_file).collect();
    let metrics_path = out.join("metrics.json");
    let metrics = recording.metrics();
    match &metrics {
        Some(m) => {
            // No scenario behind a robot's run: the firmware and the port instead.
            let provenance = Provenance {
                spherebot: env!("CARGO_PKG_VERSION").to_string(),
                scenario: Source {
                    name: format!("telemetry from {port_name}"),
                    sha256: None,
                },
                controller: "firmware".to_string(),
                preset: "firmware".to_string(),
                overrides: Default::default(),
                seed: 0,
            };
            staged.push(stage_json(
                &MetricsReport::new(provenance, m),
                &metrics_path,
            )?);
        }
        None => {
            // No run: no metrics, and none left from an earlier session.
            let _ = std::fs::remove_file(&metrics_path);
        }
    }
    let link = serde_json::json!({
        "port": port_name,
        "baud": args.baud,
        "seconds": elapsed,
        "ended_by": ended_by,
        "frames": health.frames,
        "frames_per_second": if elapsed > 0.0 { f64::from(health.frames) / elapsed } else { 0.0 },
        "lost": health.lost,
        "crc_errors": health.crc_errors,
        "dropped_bytes": health.dropped_bytes,
        "malformed": health.malformed,
        "resyncs": health.resyncs,
        "restarts": health.restarts,
        "first_period": health.first_period,
        "last_period": health.last_period,
        "faults_seen": fault_names(health.faults_seen).collect::<Vec<_>>(),
        "commands_sent": sent,
        "rows": recording.rows(),
        "identity": boot.map(|b| b.to_string()),
        "reset": boot.map(|b| b.reset.name()),
        "calibration": calibration.map(|c| serde_json::json!({
            "gyro_bias_rad_s": c.gyro_bias,
            "lean_rad": c.lean,
            "pitch_rad": c.pitch,
            "restarts": c.restarts,
        })),
    });
    staged.push(stage_json(&link, &out.join("link.json"))?);
    commit_all(staged)?;

    let _ = writeln!(
        std::io::stdout(),
        "telemetry on {} ended by {ended_by} after {elapsed:.1} s: {} frames ({:.1}/s), lost {}, CRC errors {}, resyncs {}, restarts {}; {} rows written to {}",
        port_name,
        health.frames,
        if elapsed > 0.0 { f64::from(health.frames) / elapsed } else { 0.0 },
        health.lost,
        health.crc_errors,
        health.resyncs,
        health.restarts,
        recording.rows(),
        csv_path.display()
    );
    if let Some(e) = incompatible {
        return Err(Failure::Error(e));
    }
    // Whatever was sent, a session that never heard the robot failed.
    if health.frames == 0 {
        return Err(Failure::Error(format!(
            "telemetry: no valid frame heard on {} in {elapsed:.1} s (link.json has the link's counters)",
            port_name
        )));
    }
    if metrics.is_none() {
        report("telemetry: warning: the robot's loop never closed (no running frame): trajectory.csv has no rows, no metrics.json");
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn commands_parse() {
        assert_eq!(parse_command("start"), Ok(Command::Start));
        assert_eq!(parse_command(" stop "), Ok(Command::Stop));
        assert_eq!(
            parse_command("setpoint=0.5"),
            Ok(Command::Setpoint(Setpoint {
                velocity: 0.5,
                lean: 0.0
            }))
        );
        assert_eq!(
            parse_command("setpoint=-1,0.02"),
            Ok(Command::Setpoint(Setpoint {
                velocity: -1.0,
                lean: 0.02
            }))
        );
        assert_eq!(
            parse_command("servo=1800"),
            Ok(Command::ServoJog { half_us: 3600 })
        );
        assert_eq!(
            parse_command("motor=-40"),
            Ok(Command::MotorDuty { duty: -40 })
        );
        assert_eq!(
            parse_command("drive=0.5,1.57"),
            Ok(Command::Drive {
                speed: 0.5,
                heading: 1.57
            })
        );
        assert_eq!(
            parse_command("waypoint=4,-2.5"),
            Ok(Command::Waypoint { x: 4.0, y: -2.5 })
        );
        assert!(parse_command("drive=0.5")
            .unwrap_err()
            .contains("SPEED,HEADING"));
        assert!(parse_command("waypoint=1,nan")
            .unwrap_err()
            .contains("waypoint y"));
        let k = GAIN_NAMES.iter().position(|n| *n == "c1").unwrap() as u8;
        assert_eq!(
            parse_command("gain=c1=0.5"),
            Ok(Command::SetGain {
                index: k,
                value: 0.5
            })
        );
    }

    #[test]
    fn bad_commands_are_one_line_errors() {
        for bad in [
            "go",
            "start=1",
            "setpoint=",
            "setpoint=x",
            "setpoint=1,nan",
            "setpoint=1e30",
            "setpoint=0.5,2",
            "gain=c1",
            "gain=zz=1",
            "gain=c1=inf",
            "gain=k1=-1",
            "gain=phi_x=-0.1",
            "gain=two_component_ue=1",
            "servo=400",
            "servo=x",
            "motor=64",
            "motor=1.5",
        ] {
            let e = parse_command(bad).unwrap_err();
            assert!(!e.contains('\n') && !e.is_empty(), "{bad}: {e}");
        }
    }
}
