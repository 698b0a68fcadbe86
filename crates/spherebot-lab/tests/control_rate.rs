//! The lowest-control-rate search on section 4 with the corrected gains.

use spherebot_core::Preset;
use spherebot_lab::control_rate::{lowest_control_rate, Bounds};
use spherebot_sim::scenario::{ControllerKind, Scenario};

#[test]
fn the_search_ends_on_a_passing_period_next_to_a_failing_one() {
    let mut s = Scenario::section4();
    s.controller.gains = Preset::Corrected;
    let search = lowest_control_rate(&s, Bounds::default(), 0.05).unwrap();
    let t = search
        .longest_period
        .expect("UESMC corrected passes at 10 kHz");
    let tried = |p: f64| search.trials.iter().find(|x| (x.period - p).abs() < 1e-12);
    assert!(tried(t).unwrap().violation.is_none());
    // The period one step longer was tried and failed (or t is the maximum).
    if (t - 0.05).abs() > 1e-12 {
        assert!(tried(t + s.step).unwrap().violation.is_some());
    }
    // Well below the 200 Hz a Nano runs (ERRATA's corrected gains are not fragile).
    assert!(
        search.lowest_rate().unwrap() < 200.0,
        "{:?}",
        search.lowest_rate()
    );
}

/// PID keeps ~1 rad of balance offset, so it fails the x1 bound at any rate.
#[test]
fn a_controller_that_never_passes_reports_none() {
    let mut s = Scenario::section4();
    s.controller.kind = ControllerKind::Pid;
    let search = lowest_control_rate(&s, Bounds::default(), 0.01).unwrap();
    assert_eq!(search.longest_period, None);
    assert!(search.trials[0]
        .violation
        .as_ref()
        .unwrap()
        .contains("x1_final"));
}
