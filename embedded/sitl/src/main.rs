//! `spherebot-sitl --scenario FILE --firmware ELF [--out DIR]`: runs the
//! scenario with the firmware image in the loop and writes trajectory.csv and
//! metrics.json (as `spherebot simulate` does), telemetry.csv and timing.json.

use clap::Parser;
use spherebot_sim::error::one_line;
use spherebot_sim::files::OutputDir;
use spherebot_sim::scenario::Scenario;
use spherebot_sitl::bench::{run_with_peer, Peer, Script};
use spherebot_sitl::image::Image;
use spherebot_sitl::output::{write_all, Timing};
use spherebot_sitl::pty::Pty;
use std::cell::RefCell;
use std::path::PathBuf;
use std::process::ExitCode;
use std::rc::Rc;
use std::time::Duration;

/// How long --pty waits for a PC to open the pseudo-terminal.
const PTY_WAIT: Duration = Duration::from_secs(60);

/// Runs a scenario with the firmware's ELF image cycle-exact in simavr,
/// closed in a loop with spherebot's plant.
#[derive(Parser)]
#[command(name = "spherebot-sitl", version)]
struct Args {
    /// The scenario file (TOML), as for `spherebot simulate`.
    #[arg(long, value_name = "FILE")]
    scenario: PathBuf,
    /// The firmware image: the Nano's (embedded/target/firmware-nano.elf).
    #[arg(long, value_name = "ELF")]
    firmware: PathBuf,
    /// Output directory [default: out/sitl/<scenario name>].
    #[arg(long, value_name = "DIR")]
    out: Option<PathBuf>,
    /// Put the firmware's UART on a pseudo-terminal, linked from LINK, for a
    /// PC tool (`spherebot telemetry --port LINK`) instead of the bench's own
    /// commands; the run starts when the PC opens it and goes at wall-clock
    /// speed.
    #[arg(long, value_name = "LINK")]
    pty: Option<PathBuf>,
    /// Also write DIR/run.mcap for Foxglove or PlotJuggler (docs/VIEWING.md).
    #[arg(long)]
    mcap: bool,
}

fn main() -> ExitCode {
    let args = Args::parse();
    match go(&args) {
        Ok(diverged) => {
            if diverged {
                ExitCode::from(2)
            } else {
                ExitCode::SUCCESS
            }
        }
        Err(e) => {
            eprintln!("error: {}", one_line(&e));
            ExitCode::FAILURE
        }
    }
}

fn go(args: &Args) -> Result<bool, String> {
    let mut scenario = Scenario::from_file(&args.scenario).map_err(|e| e.to_string())?;
    let image = Image::read(&args.firmware)?;
    // The image's controller, gains and rate; a scenario naming others is
    // refused here, before the image runs.
    let identity = spherebot_sitl::identity::read(&args.firmware)?;
    let source = std::fs::read_to_string(&args.scenario)
        .map_err(|e| format!("{}: {e}", args.scenario.display()))?;
    identity
        .apply(&mut scenario, &source)
        .map_err(|e| format!("{}: {e}", args.scenario.display()))?;
    // The bench's side of the image: the chain's sensors and actuators
    // ([hardware] and [estimation]) or the test image's stand-ins (neither).
    let chain = scenario.onboard.hardware.is_some() && scenario.onboard.estimation.is_some();
    let stand_in = identity.features.iter().any(|f| f == "test-stand-in");
    if chain == stand_in {
        return Err(format!(
            "{}: the image runs {}, so the scenario needs {}",
            args.scenario.display(),
            if stand_in {
                "the test stand-ins"
            } else {
                "the chain"
            },
            if stand_in {
                "neither [hardware] nor [estimation]"
            } else {
                "[hardware] and [estimation] (embedded/sitl/scenarios/switch-on-nano.toml)"
            }
        ));
    }
    // Locked before the run: a second run into the same folder is refused now.
    let dir = args
        .out
        .clone()
        .unwrap_or_else(|| PathBuf::from("out/sitl").join(&scenario.name));
    let out = OutputDir::lock(&dir, "spherebot-sitl")?;
    let wall = std::time::Instant::now();
    let (script, pty) = match &args.pty {
        None => (Script::default(), None),
        Some(link) => {
            let pty = Pty::open(Some(link))?;
            eprintln!(
                "spherebot-sitl: firmware UART on {} (linked from {}); waiting for a PC to open it",
                pty.slave().display(),
                link.display()
            );
            pty.wait_for_peer(PTY_WAIT)?;
            // The PC on the pseudo-terminal sends the commands; the bench's own stay silent.
            let silent = Script {
                link_silent_from: Some(f64::NEG_INFINITY),
                ..Script::default()
            };
            (silent, Some(Rc::new(RefCell::new(pty))))
        }
    };
    let peer = pty.clone().map(|p| Box::new(p) as Box<dyn Peer>);
    let r = run_with_peer(&args.firmware, &scenario, script, peer);
    if let Some(p) = pty {
        let p = p.borrow();
        eprintln!(
            "spherebot-sitl: pseudo-terminal: {} bytes to the PC ({} dropped), {} from it",
            p.sent, p.dropped, p.received
        );
    }
    let r = r?;
    let wall = wall.elapsed().as_secs_f64();
    let timing = Timing::of(&r, &image);
    write_all(&r, &timing, &scenario, &args.scenario, &identity, &out)?;
    if args.mcap {
        spherebot_sim::mcap_log::write_mcap_file(
            &r.rows,
            scenario.output_period,
            scenario.robot.shell_radius,
            &dir.join("run.mcap"),
        )?;
    }
    println!(
        "{}: {} s in {:.1} s wall ({:.1}x real time); x1(end) = {:.3e} rad; awake max {:.0} us of {} us; overruns {}; flash {} B, RAM {} + {} B stack; written to {}",
        scenario.name,
        scenario.duration,
        wall,
        timing.simulated_s / wall,
        r.metrics.x1_final,
        timing.max_awake_us,
        u32::from(spherebot_link::board::PERIOD_MS) * 1000,
        timing.overruns,
        timing.flash,
        timing.static_ram,
        timing.max_stack,
        dir.display()
    );
    if let Some(d) = &r.diverged {
        eprintln!("{d}");
    }
    Ok(r.diverged.is_some())
}
