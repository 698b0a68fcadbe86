//! The one runner every command uses: the same numbers whatever the sink,
//! sweeps and single runs agree (the null-obstacle bug), configuration
//! errors are errors, a diverged run has no obstacle score, the decimating
//! sink.

use spherebot_core::Preset;
use spherebot_lab::sweep::{run_sweep, RunFailure, Sweep};
use spherebot_sim::disturbance::{Channel, Pulse};
use spherebot_sim::error::RunError;
use spherebot_sim::runner::{run_scenario, Failure};
use spherebot_sim::scenario::{ControllerKind, Scenario};
use spherebot_sim::sink::{CsvRows, KeptRows, NoRows, RowSink};
use std::sync::atomic::AtomicBool;

/// 3 s of UESMC (corrected) with a balance pulse at 1 s.
fn with_pulse() -> Scenario {
    let mut s = Scenario::section4();
    s.duration = 3.0;
    s.controller.gains = Preset::Corrected;
    s.pulses.push(Pulse {
        channel: Channel::Balance,
        start: 1.0,
        duration: 0.3,
        torque: 0.5,
    });
    s
}

/// Every sweep reported obstacle_x1_peak and obstacle_e6_min as null, even
/// for scenarios with pulses, because the sweep had its own run-and-measure
/// path that never set the obstacle window. Now a sweep's run of a scenario
/// reports exactly the numbers of a single run of it.
#[test]
fn sweeps_report_the_obstacle_metrics_of_a_single_run() {
    let text = r#"
duration = 3.0
[controller]
gains = "corrected"
[[disturbance.pulse]]
channel = "balance"
start = 1.0
duration = 0.3
torque = 0.5
[sweep]
"reference.velocity" = { choice = [0.5] }
"#;
    let sweep = Sweep::from_toml_str(text).unwrap();
    let result = run_sweep(&sweep, 2, 1, &AtomicBool::new(false), &|_| {});
    let single = run_scenario::<f64>(&with_pulse(), &mut NoRows)
        .unwrap()
        .metrics;
    let peak = single
        .obstacle_x1_peak
        .expect("a run with a pulse has a peak");
    assert!(peak.abs() > 1e-4, "{peak}");
    assert!(single.obstacle_e6_min.is_some());
    for r in &result.runs {
        assert!(r.success(), "{}", r.reason());
        assert_eq!(r.metrics.as_ref(), Some(&single));
    }
    let summary = result.summary_json();
    assert_eq!(summary["metrics"]["obstacle_x1_peak"]["count"], 2);
    assert_eq!(summary["metrics"]["obstacle_x1_peak"]["p50"], peak);
    assert_eq!(summary["metrics"]["obstacle_e6_min"]["count"], 2);
}

/// A run that diverges has no obstacle score (null), never the perfect 0 of
/// a peak that was never updated.
#[test]
fn a_diverged_run_has_no_obstacle_score() {
    let mut s = with_pulse();
    s.controller.kind = ControllerKind::None;
    s.initial = [0.0, 0.0, 1.2, 20.0, 0.0, 0.0, 0.0, 0.0];
    s.pulses[0].start = 0.0;
    let r = run_scenario::<f64>(&s, &mut NoRows).unwrap();
    assert!(
        matches!(r.failure(), Some(Failure::Diverged(_))),
        "{:?}",
        r.log
    );
    assert_eq!(r.metrics.obstacle_x1_peak, None);
    assert_eq!(r.metrics.obstacle_e6_min, None);
}

/// The controller refusing its configuration is an error naming the field,
/// not a run that "diverged at t = 0": here a gain beyond f32's range for
/// the f32 controller, and in a sweep a failed run of its own kind.
#[test]
fn a_configuration_error_is_an_error_not_a_divergence() {
    let mut s = Scenario::section4();
    s.duration = 0.01;
    s.controller.overrides.push(("k1", 1e300));
    let e = run_scenario::<f32>(&s, &mut NoRows).unwrap_err();
    assert!(matches!(&e, RunError::Config(m) if m.contains("k1")), "{e}");
    assert!(!e.to_string().contains("diverged"), "{e}");
    // The f64 controller takes the same gain.
    assert!(run_scenario::<f64>(&s, &mut NoRows).is_ok());
    let failure = RunFailure::Config(match e {
        RunError::Config(m) => m,
        other => panic!("{other}"),
    });
    assert_eq!(failure.kind(), "controller configuration");
}

/// The rows a sink gets do not change the run: the metrics are the same
/// with no rows, all rows, a thinned store and a CSV.
#[test]
fn the_sink_does_not_change_the_run() {
    let s = with_pulse();
    let none = run_scenario::<f64>(&s, &mut NoRows).unwrap();
    let mut all = KeptRows::all();
    let kept = run_scenario::<f64>(&s, &mut all).unwrap();
    let mut csv = CsvRows::new(Vec::new(), s.output_period, "memory").unwrap();
    let written = run_scenario::<f64>(&s, &mut csv).unwrap();
    assert_eq!(none, kept);
    assert_eq!(none, written);
    assert_eq!(all.rows().len(), 301);
    let text = String::from_utf8(csv.finish().unwrap()).unwrap();
    assert_eq!(text.lines().count(), 302);
    assert!(text.lines().nth(4).unwrap().starts_with("0.03,"));
}

/// A thinned store keeps between limit/2 and limit rows, evenly spaced
/// from the first, however long the run.
#[test]
fn kept_rows_thin_evenly_to_their_limit() {
    let s = with_pulse(); // 301 rows
    for limit in [2usize, 7, 64, 300, 301, 1000] {
        let mut kept = KeptRows::new(limit);
        run_scenario::<f64>(&s, &mut kept).unwrap();
        let rows = kept.rows();
        let n = rows.len();
        assert!(n <= limit && (n >= limit / 2 || n == 301), "{limit}: {n}");
        let stride = kept.stride() as f64 * s.output_period;
        for (i, r) in rows.iter().enumerate() {
            assert!(
                (r.t - i as f64 * stride).abs() < 1e-9,
                "{limit}: row {i} at {}",
                r.t
            );
        }
    }
}

/// A sink that fails stops the run with its error (a full disk is one line,
/// not a panic or a run that goes on writing nowhere).
#[test]
fn a_failing_sink_stops_the_run_with_its_error() {
    struct Full(u64);
    impl RowSink for Full {
        fn push(&mut self, index: u64, _: &spherebot_sim::log::Row) -> Result<(), RunError> {
            self.0 = index;
            if index == 10 {
                Err(RunError::Output(
                    "cannot write x.csv: No space left on device".into(),
                ))
            } else {
                Ok(())
            }
        }
    }
    let mut sink = Full(0);
    let e = run_scenario::<f64>(&with_pulse(), &mut sink).unwrap_err();
    assert_eq!(e.to_string(), "cannot write x.csv: No space left on device");
    assert_eq!(sink.0, 10);
}
