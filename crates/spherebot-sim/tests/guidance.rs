//! Path following on the 3D plant (docs/GUIDANCE.md): the must-show runs
//! with the exact heading-frame state and pose, and `[guidance]`'s bad input.

use spherebot_sim::run::simulate;
use spherebot_sim::runner::run_scenario;
use spherebot_sim::scenario::Scenario;

fn scenario(name: &str) -> String {
    let path = format!("{}/../../scenarios/{name}.toml", env!("CARGO_MANIFEST_DIR"));
    std::fs::read_to_string(path).expect("the scenario file")
}

/// The file with the controller fed the exact heading-frame state and the
/// guidance law the exact pose (no `[estimation]`).
fn exact(name: &str) -> Scenario {
    let text = scenario(name)
        .replace("enabled = true", "enabled = false")
        .replace(
            "spin = \"none\"",
            "spin = \"none\"\nobserve = \"heading-frame\"",
        );
    Scenario::from_toml_str(&text).expect("a valid scenario")
}

/// The largest |cross-track| over t ≥ `from` (true pose against the path).
fn worst_after(s: &Scenario, from: f64) -> (f64, f64) {
    let log = simulate(s).unwrap();
    assert!(log.diverged.is_none(), "{:?}", log.diverged);
    let mut worst = 0.0f64;
    let mut tilt = 0.0f64;
    for r in &log.rows {
        if r.t >= from {
            worst = worst.max(r.guidance.unwrap().cross_track.abs());
        }
        if r.t >= 6.0 {
            tilt = tilt.max(r.pose.unwrap().tilt.abs());
        }
    }
    (worst, tilt)
}

/// The file as shipped: through the on-board chain (the simulated MPU6050
/// and encoder through the state estimate and the dead-reckoned pose, the
/// servo and gear-motor models).
fn onboard(name: &str) -> Scenario {
    Scenario::from_toml_str(&scenario(name)).expect("a valid scenario")
}

/// RMS and peak |cross-track| over t ≥ `from`.
fn rms_peak_after(s: &Scenario, from: f64) -> (f64, f64) {
    let log = simulate(s).unwrap();
    assert!(log.diverged.is_none(), "{:?}", log.diverged);
    let after: Vec<f64> = log
        .rows
        .iter()
        .filter(|r| r.t >= from)
        .map(|r| r.guidance.unwrap().cross_track)
        .collect();
    let rms = (after.iter().map(|e| e * e).sum::<f64>() / after.len() as f64).sqrt();
    let peak = after.iter().fold(0.0f64, |a, e| a.max(e.abs()));
    // More than 1.5 turns: the unwrapped heading is past 2π.
    assert!(log.rows.last().unwrap().pose.unwrap().heading > 2.0 * std::f64::consts::PI);
    (rms, peak)
}

/// The corner's peak over the run, its worst over the last 10 s of 40, the
/// tilt after 6 s and the final heading's distance from the second leg's
/// π/2; it turned the corner (far up the second leg).
fn corner(s: &Scenario) -> (f64, f64, f64, f64) {
    let m = run_scenario::<f64>(s, &mut spherebot_sim::sink::NoRows)
        .unwrap()
        .metrics;
    let p = m.path.unwrap();
    assert!(p.path_progress.unwrap() > 19.0);
    let (late, tilt) = worst_after(s, 30.0);
    let heading = (p.heading_final - std::f64::consts::FRAC_PI_2).abs();
    (p.cross_track_max.unwrap(), late, tilt, heading)
}

/// The line-of-sight distance Δ = v/p of the scenarios, m: 0.5 m/s and the
/// guidance bandwidth p = 0.2 rad/s (docs/GUIDANCE.md, "The law").
const LOOKAHEAD: f64 = 0.5 / 0.2;

/// Where the law points the robot when it is `e` off the path: the
/// line-of-sight ψ_d = ψ_p − atan(e/Δ), plus 0.05 rad for the heading loop
/// that follows it.
fn heading_bound(e: f64) -> f64 {
    (e / LOOKAHEAD).atan() + 0.05
}

/// The targets through the on-board chain, 0.5 m/s, spin none, the robust
/// preset itself, from standstill: the line y = 0.3 within 5 cm after 15 s
/// (measured 3.8 cm); the corner 4 m ahead within 0.5 m at its peak
/// (0.383 m) and 0.1 m over the last 10 s of 40 (8.8 cm); the circle of
/// radius 2 within 0.10 m RMS and 0.3 m peak after 15 s (2.3 / 6.6 cm);
/// the tilt ≤ 0.25 rad after 6 s (docs/GUIDANCE.md).
#[test]
fn the_must_show_paths_through_the_onboard_chain() {
    let (e, tilt) = worst_after(&onboard("guidance-line"), 15.0);
    assert!(e <= 0.05 && tilt <= 0.25, "line: {e} m, tilt {tilt}");
    let (peak, late, tilt, heading) = corner(&onboard("guidance-corner"));
    assert!(
        peak <= 0.5 && late <= 0.1 && tilt <= 0.25 && heading <= heading_bound(late),
        "corner: peak {peak} m, last 10 s {late} m, tilt {tilt}, heading off {heading}"
    );
    let (rms, peak) = rms_peak_after(&onboard("guidance-circle"), 15.0);
    assert!(rms <= 0.10 && peak <= 0.3, "circle: rms {rms}, peak {peak}");
}

/// The same runs with exact states (no target: the targets are the
/// on-board chain's). The circle meets its targets (4.2 / 10.3 cm after
/// 15 s) and every tilt stays ≤ 0.25 rad after 6 s. The line and the
/// corner do not: the preset's lean loop settles in 7.5 s with exact
/// states (docs/GUIDANCE.md), and the line is 6.4 cm off after 15 s, the
/// corner peaks at 0.506 m and is 14.3 cm off over the last 10 s. What is
/// held for them is that the error decays: the worst over the last 10 s is
/// below the worst after 15 s (line) or the peak (corner), the line within
/// the circle's 0.3 m of the path after 15 s, and the corner's final
/// heading where the line of sight points at that error.
#[test]
fn the_paths_with_exact_states() {
    let s = exact("guidance-line");
    let (after15, tilt) = worst_after(&s, 15.0);
    let (late, _) = worst_after(&s, 30.0);
    assert!(
        after15 <= 0.3 && late < after15 && tilt <= 0.25,
        "line: {after15} m after 15 s, {late} m last 10 s, tilt {tilt}"
    );
    let (peak, late, tilt, heading) = corner(&exact("guidance-corner"));
    assert!(
        late < peak && tilt <= 0.25 && heading <= heading_bound(late),
        "corner: peak {peak} m, last 10 s {late} m, tilt {tilt}, heading off {heading}"
    );
    let (rms, peak) = rms_peak_after(&exact("guidance-circle"), 15.0);
    assert!(rms <= 0.10 && peak <= 0.3, "circle: rms {rms}, peak {peak}");
}

/// Bad `[guidance]`: one line naming the key and the limit.
#[test]
fn bad_guidance_input_names_the_key() {
    let base = "duration = 1.0\n[plant]\nkind = \"3d\"\n[initial]\nx1 = 0.0\n[guidance]\n";
    for (body, key, says) in [
        (
            "speed = 0.5\npath = [[0.0, 0.0]]\n",
            "guidance.path",
            "at least 2 points",
        ),
        (
            "speed = 0.5\npath = [[0.0, 0.0], [1.0, 0.0], [1.0, 0.0]]\n",
            "guidance.path",
            "point 2 repeats point 1",
        ),
        (
            "speed = 0.5\npath = [[0.0, 0.0], [nan, 0.0]]\n",
            "guidance.path",
            "point 1 must be finite",
        ),
        (
            "speed = 0.5\ncircle = { centre = [0.0, 2.0], radius = 0.0 }\n",
            "guidance.circle.radius",
            "must be positive",
        ),
        (
            "speed = 0.5\ncircle = { centre = [0.0, 2.0], radius = -1.0 }\n",
            "guidance.circle.radius",
            "must be positive",
        ),
        (
            "speed = 5.0\npath = [[0.0, 0.0], [1.0, 0.0]]\n",
            "guidance.speed",
            "top speed",
        ),
        (
            "speed = nan\npath = [[0.0, 0.0], [1.0, 0.0]]\n",
            "guidance.speed",
            "finite",
        ),
        (
            "path = [[0.0, 0.0], [1.0, 0.0]]\n",
            "guidance.speed",
            "required",
        ),
        ("speed = 0.5\n", "guidance", "needs `path"),
        (
            "speed = 0.5\npath = [[0.0, 0.0], [1.0, 0.0]]\nlean_limit = 1.0\n",
            "guidance.lean_limit",
            "pi/4",
        ),
    ] {
        let text = format!("{base}{body}");
        let e = Scenario::from_toml_str(&text).expect_err(&text).to_string();
        assert!(e.contains(key) && e.contains(says), "{body}: {e}");
        assert_eq!(e.lines().count(), 1, "{e}");
    }
    // The top speed names its limit: R·ω0·V/V_rated = 0.175·15.708·11.1/12 = 2.543 m/s.
    let e = Scenario::from_toml_str(&format!(
        "{base}speed = 5.0\npath = [[0.0, 0.0], [1.0, 0.0]]\n"
    ))
    .unwrap_err()
    .to_string();
    assert!(e.contains("2.543 m/s"), "{e}");
    // [reference] and [guidance] together, guidance on the decoupled plant.
    let both = format!(
        "{base}speed = 0.5\npath = [[0.0, 0.0], [1.0, 0.0]]\n[reference]\nvelocity = 1.0\n"
    );
    assert!(Scenario::from_toml_str(&both)
        .unwrap_err()
        .to_string()
        .contains("reference"));
    let flat = "[guidance]\nspeed = 0.5\npath = [[0.0, 0.0], [1.0, 0.0]]\n";
    assert!(Scenario::from_toml_str(flat)
        .unwrap_err()
        .to_string()
        .contains("3d"));
    // A good one reads back from its own to_toml.
    let good = Scenario::from_toml_str(&format!(
        "{base}speed = 0.5\ncircle = {{ centre = [0.0, 2.0], radius = 2.0 }}\n"
    ))
    .unwrap();
    assert_eq!(Scenario::from_toml_str(&good.to_toml()).unwrap(), good);
}
