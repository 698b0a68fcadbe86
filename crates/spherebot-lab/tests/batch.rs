//! The batch engine (SIMD lanes) against the scalar engine on a small
//! sweep: the same metrics within 1e-7 relative for the robust preset
//! (boundary layers), the same failures, whatever the order lanes refill.

use serde_json::Value as Json;
use spherebot_lab::sweep::Sweep;
use spherebot_sim::batch::{run_batch, unsupported};
use spherebot_sim::runner::run_scenario;
use spherebot_sim::scenario::Scenario;
use spherebot_sim::sink::NoRows;

/// scenarios/robustness.toml with the robust preset, cut to `duration` s.
fn robustness(duration: f64) -> Sweep {
    let text = include_str!("../../../scenarios/robustness.toml")
        .replace("duration = 20.0", &format!("duration = {duration}"))
        .replace("gains = \"corrected\"", "gains = \"robust\"");
    Sweep::from_toml_str(&text).unwrap()
}

fn scenarios(sweep: &Sweep, runs: u64) -> Vec<Scenario> {
    (0..runs)
        .map(|i| sweep.scenario_checked(&sweep.sample(7, i)).unwrap())
        .collect()
}

/// Every number of the metrics, by JSON key (nested keys dotted).
fn numbers(prefix: &str, v: &Json, out: &mut Vec<(String, f64)>) {
    match v {
        Json::Number(n) => out.push((prefix.to_string(), n.as_f64().unwrap())),
        Json::Object(m) => {
            for (k, v) in m {
                numbers(&format!("{prefix}{k}."), v, out);
            }
        }
        _ => {}
    }
}

/// The largest relative difference of the metrics of two runs, with its key;
/// panics when the two have different keys or one is null where the other is not.
fn spread(
    a: &spherebot_sim::metrics::Metrics,
    b: &spherebot_sim::metrics::Metrics,
) -> (f64, String) {
    let (ja, jb) = (
        serde_json::to_value(a).unwrap(),
        serde_json::to_value(b).unwrap(),
    );
    let (mut na, mut nb) = (Vec::new(), Vec::new());
    numbers("", &ja, &mut na);
    numbers("", &jb, &mut nb);
    assert_eq!(
        na.iter().map(|p| &p.0).collect::<Vec<_>>(),
        nb.iter().map(|p| &p.0).collect::<Vec<_>>(),
        "the same metrics are present"
    );
    let mut worst = (0.0, String::new());
    for ((k, x), (_, y)) in na.iter().zip(&nb) {
        let rel = (x - y).abs() / x.abs().max(y.abs()).max(1e-12);
        if rel > worst.0 {
            worst = (rel, k.clone());
        }
    }
    worst
}

#[test]
fn batch_metrics_equal_the_scalar_ones_for_the_robust_preset() {
    let sweep = robustness(2.0);
    // 20 runs: two full batches of eight and a part-filled one.
    let list = scenarios(&sweep, 20);
    assert!(list.iter().all(|s| unsupported(s).is_none()));
    let refs: Vec<&Scenario> = list.iter().collect();
    let batch = run_batch(&refs);
    assert_eq!(batch.len(), list.len());
    for (s, b) in list.iter().zip(&batch) {
        let scalar = run_scenario::<f64>(s, &mut NoRows).unwrap();
        let b = b.as_ref().unwrap();
        assert_eq!(b.log.diverged, scalar.log.diverged);
        assert_eq!(b.log.faults, scalar.log.faults);
        assert_eq!(b.log.asin_clamps, scalar.log.asin_clamps);
        let (rel, key) = spread(&b.metrics, &scalar.metrics);
        eprintln!("largest relative difference {rel:.1e} ({key})");
        assert!(rel < 1e-7, "{key}: relative difference {rel:e}");
    }
}

/// Runs of different lengths and one that diverges: each lane refills when
/// its run ends, and every run's result is its own.
#[test]
fn lanes_refill_with_runs_of_other_lengths_and_divergences() {
    let sweep = robustness(0.3);
    let mut list = scenarios(&sweep, 7);
    list[1].duration = 0.05;
    list[4].duration = 0.6;
    // Flung with no controller: the pendulum swings past π/2.
    list[2].initial[3] = 30.0;
    list[2].controller.kind = spherebot_sim::scenario::ControllerKind::None;
    let refs: Vec<&Scenario> = list.iter().collect();
    let batch = run_batch(&refs);
    for (s, b) in list.iter().zip(&batch) {
        let scalar = run_scenario::<f64>(s, &mut NoRows).unwrap();
        let b = b.as_ref().unwrap();
        assert_eq!(b.log.diverged.is_some(), scalar.log.diverged.is_some());
        if let (Some(x), Some(y)) = (&b.log.diverged, &scalar.log.diverged) {
            assert!((x.t - y.t).abs() < 1.5 * s.step, "{} vs {}", x.t, y.t);
        }
        let (rel, key) = spread(&b.metrics, &scalar.metrics);
        assert!(rel < 1e-6, "{key}: relative difference {rel:e}");
    }
    assert!(batch[2].as_ref().unwrap().log.diverged.is_some());
}

/// Section 5's task with every part the lanes read per step moving: torque
/// pulses (read per lane, and the obstacle metrics), the actuator's torque
/// and slew limits, a computation delay of 2 ms (the torque due between
/// samples), a ramped velocity setpoint and a ramped Ξy (segments per
/// lane), on ±20 % robots with the robust preset: the same metrics as the
/// scalar engine within 1e-7 relative.
#[test]
fn batch_follows_pulses_limits_delays_and_ramps() {
    let text = include_str!("../../../scenarios/paper-section-5.toml")
        .replace("duration = 28.0", "duration = 1.6")
        .replace("start = 20.0", "start = 0.5")
        .replace("start = 20.3", "start = 0.8")
        .replace("velocity = 0.5           # θ̇d", "velocity = [[0.0, 0.3], [0.4, 0.3], [0.9, 0.6]] # θ̇d")
        .replace(
            "rolling_friction = [[0.0, 0.5]]",
            "rolling_friction = [[0.0, 0.5], [0.2, 0.5], [0.6, 1.0]]",
        )
        .replace("gains = \"corrected\"", "gains = \"robust\"\ncomputation_delay = 0.002")
        + "\n[sweep]\n\"robot.pendulum_mass\" = { uniform = [6.4, 9.6] }\n\"robot.shell_radius\" = { uniform = [0.14, 0.21] }\n";
    let sweep = Sweep::from_toml_str(&text).unwrap();
    let list = scenarios(&sweep, 11);
    assert!(list.iter().all(|s| unsupported(s).is_none()));
    assert!(list
        .iter()
        .all(|s| !s.pulses.is_empty() && s.controller.computation_delay > 0.0));
    let refs: Vec<&Scenario> = list.iter().collect();
    let batch = run_batch(&refs);
    for (s, b) in list.iter().zip(&batch) {
        let scalar = run_scenario::<f64>(s, &mut NoRows).unwrap();
        let b = b.as_ref().unwrap();
        assert_eq!(b.log.diverged, scalar.log.diverged);
        assert_eq!(b.log.faults, scalar.log.faults);
        assert!(scalar.metrics.obstacle_x1_peak.is_some());
        let (rel, key) = spread(&b.metrics, &scalar.metrics);
        assert!(rel < 1e-7, "{key}: relative difference {rel:e}");
    }
}

/// The 3D plant in lanes: robustness.toml on `[plant] kind = "3d"` with
/// the robust preset, ±20 % robots, each lane its own floor (a free
/// spin, a held one, torsional Coulomb friction; Ξy opposing the rolling
/// or along the shaft) and its own observation (world frame, the box's
/// sensors, the heading frame), a decoupled run among them (its own
/// lanes): the same failures and every metric, the path's too, within
/// 1e-7 relative of the scalar engine's.
#[test]
fn batch_steps_the_3d_plant_as_the_scalar_engine() {
    use spherebot_sim::plant3d::{RollingResistance, Spin};
    use spherebot_sim::plant_spec::{Observe, PlantKind};
    let text = include_str!("../../../scenarios/robustness.toml")
        .replace("duration = 20.0", "duration = 1.0")
        .replace("gains = \"corrected\"", "gains = \"robust\"")
        + "\n[plant]\nkind = \"3d\"\n";
    let sweep = Sweep::from_toml_str(&text).unwrap();
    let mut list = scenarios(&sweep, 11);
    for (i, s) in list.iter_mut().enumerate() {
        s.plant.observe = Observe::ALL[i % 3];
        s.plant.contact.spin = match i % 4 {
            1 => Spin::None,
            2 => Spin::Coulomb {
                torque: Spin::DEFAULT_FRICTION,
                rate: 0.05,
            },
            _ => Spin::Free,
        };
        if i % 5 == 3 {
            s.plant.contact.rolling_resistance = RollingResistance::AlongShaft;
        }
        // Rolled sideways and leaning forward: every coupling of the 3D plant.
        s.initial[6] = 0.05;
    }
    list[7].plant.kind = PlantKind::Decoupled;
    assert!(list.iter().all(|s| unsupported(s).is_none()));
    let refs: Vec<&Scenario> = list.iter().collect();
    let batch = run_batch(&refs);
    for (i, (s, b)) in list.iter().zip(&batch).enumerate() {
        let scalar = run_scenario::<f64>(s, &mut NoRows).unwrap();
        let b = b.as_ref().unwrap();
        assert_eq!(b.log.diverged, scalar.log.diverged, "run {i}");
        assert_eq!(b.log.faults, scalar.log.faults, "run {i}");
        assert_eq!(
            b.metrics.path.is_some(),
            s.plant.kind == PlantKind::ThreeD,
            "run {i}: a path on the 3D plant only"
        );
        let (rel, key) = spread(&b.metrics, &scalar.metrics);
        eprintln!("run {i}: largest relative difference {rel:.1e} ({key})");
        assert!(rel < 1e-7, "run {i}, {key}: relative difference {rel:e}");
    }
}
