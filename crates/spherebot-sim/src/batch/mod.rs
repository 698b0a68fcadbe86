//! The batch engine: many runs of the decoupled plant (6) + (12) or of the
//! 3D plant stepped together, eight at a time in SIMD lanes
//! (`wide::f64x8`, structure of arrays), for sweeps and tuning
//! (docs/PERFORMANCE.md).
//!
//! Everything done at every integration step is done in lanes: the model of
//! (14), (7) and (13) at the state (the core's own [`CoupledTerms`](spherebot_core::plant::CoupledTerms),
//! generic over [`spherebot_core::Lane`]), or the 3D plant's Kane's
//! equations ([`crate::plant3d::Kane`], generic likewise) with its x1..x8,
//! heading and tilt (`plant.rs`), the true references of (16)
//! (its `equilibrium_angle`, a masked select), RK4's four stages, the
//! schedules Ξ(t) and the setpoint (`lane_schedule.rs`: each lane holds its
//! segment), the actuator's limits, the metrics (`lane_metrics.rs`: the
//! scalar accumulator's operations, each `if` a mask) and the divergence
//! test. What happens once per control sample stays per lane, in the scalar
//! engine's own code: the sensor model, the controller (`f64`, exactly as
//! [`crate::run`] calls it; with a 200 Hz loop and h = 10⁻⁴ s one step in
//! 50) and the computation delay; a step on which no lane has such work
//! has no per-lane code at all. A lane whose run ends (its duration
//! reached, or diverged) is refilled with the next run.
//!
//! The lanes' `sin`, `cos`, `asin` and `atan2` are `wide`'s polynomials,
//! not the C library's: a run agrees with the scalar engine to rounding,
//! not bit for bit (measured in docs/PERFORMANCE.md). Everything else is
//! the same IEEE arithmetic in the same order (but a 3D run's path length,
//! whose steps are √(dx² + dy²) against the scalar `hypot`).
//!
//! Not covered (see [`unsupported`]): the on-board chain, guidance, the
//! start-up sequence, delay compensation and the decoupled plant's
//! opposing rolling friction; such a scenario runs on the scalar engine.

mod lane;
mod lane_metrics;
mod lane_schedule;
mod plant;

use crate::disturbance::TotalCursor;
use crate::error::RunError;
use crate::log::{bad_state, Divergence, RunLog};
use crate::plant3d::{Plant3d, State3d};
use crate::plant_spec::PlantKind;
use crate::run::AnyController;
use crate::runner::{accumulator_for, RunResult};
use crate::scenario::Scenario;
use crate::sensor::Sensor;
use lane::{lanes_of, with_lane, TRUE, V};
use lane_metrics::{LaneMetrics, LaneRow};
use lane_schedule::LaneSchedule;
use plant::{DecoupledLanes, LanePlant, PlantOf, ThreeDLanes};
use spherebot_core::controller::{Faults, Measurement, Setpoint};

pub use lane::LANES;

/// Which engine runs a sweep's scenarios.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Engine {
    /// Runs in SIMD lanes where the scenario allows it (else scalar).
    #[default]
    Batch,
    /// One run at a time ([`crate::runner::run_scenario`]).
    Scalar,
}

impl Engine {
    /// Parses `batch` or `scalar`.
    pub fn parse(text: &str) -> Result<Engine, String> {
        match text {
            "batch" => Ok(Engine::Batch),
            "scalar" => Ok(Engine::Scalar),
            _ => Err(format!("must be batch or scalar (got {text:?})")),
        }
    }
}

/// The feature of `s` the batch engine does not cover, in words
/// (`"the 3D plant"`), or `None` when it can run `s`.
pub fn unsupported(s: &Scenario) -> Option<&'static str> {
    if !s.onboard.is_off() {
        Some("the on-board chain")
    } else if s.guidance.is_some() {
        Some("guidance")
    } else if s.startup.is_some() {
        Some("the start-up sequence")
    } else if s.controller.delay_compensation {
        Some("delay compensation")
    } else if s.rolling_friction_opposes && s.plant.kind == PlantKind::Decoupled {
        Some("the opposing rolling friction")
    } else {
        None
    }
}

/// One run in a lane: what [`crate::run`]'s loop keeps per run beside the
/// lanes (the plant state, the schedules, the actuator and the metrics are
/// in [`Lanes`]).
struct LaneRun<'a> {
    /// Its place in the caller's list.
    slot: usize,
    scenario: &'a Scenario,
    steps_per_control: u64,
    delay_steps: u64,
    controller: AnyController<f64>,
    /// The 3D plant and its initial state (`[plant] kind = "3d"`).
    three_d: Option<(Plant3d, State3d)>,
    /// Ξ with its pulses, per lane (`None`: no pulses, Ξ is read in lanes).
    pulsed: Option<TotalCursor<'a>>,
    sensor: Sensor,
    has_estimate: bool,
    log: RunLog,
    /// The step of the next control sample.
    next_sample: u64,
    pending: Option<(u64, [f64; 2])>,
    faults: Faults,
}

impl<'a> LaneRun<'a> {
    fn new(slot: usize, s: &'a Scenario) -> Result<Self, RunError> {
        let controller =
            AnyController::<f64>::from_scenario(s).map_err(|e| RunError::Config(e.to_string()))?;
        // As crate::run::three_d_for: a configuration error in one line.
        let three_d = match s.plant.kind {
            PlantKind::Decoupled => None,
            PlantKind::ThreeD => Some(
                s.plant
                    .plant3d(&s.robot)
                    .and_then(|plant| Ok((plant, plant.initial_state(&s.initial)?)))
                    .map_err(|e| RunError::Config(format!("3D plant: {e}")))?,
            ),
        };
        Ok(Self {
            slot,
            scenario: s,
            three_d,
            steps_per_control: (s.control_period / s.step).round().max(1.0) as u64,
            delay_steps: (s.controller.computation_delay / s.step).round() as u64,
            controller,
            pulsed: (!s.pulses.is_empty())
                .then(|| TotalCursor::new(&s.eccentric_torque, &s.rolling_friction, &s.pulses)),
            sensor: Sensor::new(s.sensor.clone()),
            has_estimate: accumulator_for(s).has_estimate,
            log: RunLog {
                rows: Vec::new(),
                diverged: None,
                asin_clamps: 0,
                faults: 0,
                onboard: None,
            },
            next_sample: 0,
            pending: None,
            faults: Faults::default(),
        })
    }

    /// What its plant in the lanes needs of it.
    fn plant_of(&self) -> PlantOf<'_> {
        PlantOf {
            scenario: self.scenario,
            three_d: self.three_d.as_ref(),
        }
    }

    /// The next step on which this run has work of its own: a sample or
    /// a torque coming out of the computation delay.
    fn next_event(&self) -> u64 {
        match self.pending {
            Some((due, _)) => due.min(self.next_sample),
            None => self.next_sample,
        }
    }
}

/// The lanes: the plant, and everything of a step in structure-of-arrays
/// form, and the run in each lane (`None`: idle, no run left).
struct Lanes<'a, P> {
    plant: P,
    h: V,
    /// The step k of each lane's run, as a float (exact: k < 2⁵³).
    k: V,
    /// The last step of each run (NaN: idle).
    end: V,
    /// The next step with per-lane work ([`LaneRun::next_event`]; NaN: idle).
    event: V,
    /// The commanded torque (before the actuator), the controller's
    /// estimate and pendulum references held since its last sample.
    command: [V; 2],
    estimate: [V; 2],
    pendulum_reference: [V; 2],
    /// The actuator: lanes without limits (a mask), the limits and the
    /// torque applied; `limited` when some lane has limits.
    ideal: V,
    rate_limit: [V; 2],
    torque_limit: [V; 2],
    applied: [V; 2],
    limited: bool,
    /// Ξx, Ξy and the setpoint (lean, velocity) of each lane's run.
    xi: [LaneSchedule; 2],
    setpoint: [LaneSchedule; 2],
    /// The lanes whose Ξ has pulses (read per lane).
    pulsed: u32,
    metrics: LaneMetrics,
    runs: [Option<LaneRun<'a>>; LANES],
}

impl<'a, P: LanePlant> Lanes<'a, P> {
    /// Puts `run` in lane `i` (or idles the lane).
    fn load(&mut self, i: usize, run: Option<LaneRun<'a>>) {
        let set = |v: &mut V, value: f64| *v = with_lane(*v, i, value);
        match &run {
            Some(r) => {
                let s = r.scenario;
                set(&mut self.h, s.step);
                set(&mut self.end, (s.duration / s.step).round());
                set(&mut self.event, 0.0);
                let ideal = s.actuator == crate::actuator::ActuatorModel::default();
                set(&mut self.ideal, if ideal { TRUE } else { 0.0 });
                for c in 0..2 {
                    set(&mut self.rate_limit[c], s.actuator.rate_limit[c]);
                    set(&mut self.torque_limit[c], s.actuator.torque_limit[c]);
                }
                self.pulsed = (self.pulsed & !(1 << i)) | (u32::from(r.pulsed.is_some()) << i);
                self.metrics.reset(i, accumulator_for(s).event);
            }
            None => {
                set(&mut self.h, 1e-4);
                set(&mut self.end, f64::NAN);
                set(&mut self.event, f64::NAN);
                set(&mut self.ideal, TRUE);
                self.pulsed &= !(1 << i);
                self.metrics.reset(i, None);
            }
        }
        set(&mut self.k, 0.0);
        for c in 0..2 {
            set(&mut self.command[c], 0.0);
            set(&mut self.estimate[c], 0.0);
            set(&mut self.pendulum_reference[c], 0.0);
            set(&mut self.applied[c], 0.0);
            self.xi[c].forget(i);
            self.setpoint[c].forget(i);
        }
        self.limited = !self
            .ideal
            .to_array()
            .iter()
            .all(|m| m.to_bits() == u64::MAX);
        self.plant.load(i, run.as_ref().map(LaneRun::plant_of));
        self.runs[i] = run;
    }

    /// Ξ(t) of each lane's run, as [`crate::disturbance::total`].
    #[inline(always)]
    fn xi_at(&mut self, t: V) -> [V; 2] {
        let runs = &self.runs;
        let scenario = |i: usize| runs[i].as_ref().map(|r| r.scenario);
        let mut xi = [
            self.xi[0].at(t, |i| scenario(i).map(|s| &s.eccentric_torque)),
            self.xi[1].at(t, |i| scenario(i).map(|s| &s.rolling_friction)),
        ];
        if self.pulsed != 0 {
            let times = t.to_array();
            for i in lanes_of(self.pulsed) {
                if let Some(cursor) = runs[i].as_ref().and_then(|r| r.pulsed.as_ref()) {
                    let value = cursor.at(times[i]);
                    xi[0] = with_lane(xi[0], i, value[0]);
                    xi[1] = with_lane(xi[1], i, value[1]);
                }
            }
        }
        xi
    }

    /// The setpoint (lean, velocity) at t of each lane's run.
    #[inline(always)]
    fn setpoint_at(&mut self, t: V) -> [V; 2] {
        let runs = &self.runs;
        let scenario = |i: usize| runs[i].as_ref().map(|r| r.scenario);
        [
            self.setpoint[0].at(t, |i| scenario(i).map(|s| &s.reference_lean)),
            self.setpoint[1].at(t, |i| scenario(i).map(|s| &s.reference_velocity)),
        ]
    }

    /// Lane `i`'s per-run work at this step (its controller's sample when
    /// due, the computation delay), as [`crate::run`]'s loop without the
    /// parts [`unsupported`] names.
    fn control(&mut self, i: usize, row: &LaneRow) {
        let Some(run) = self.runs[i].as_mut() else {
            return;
        };
        let at = |v: V| v.to_array()[i];
        let k = at(self.k) as u64;
        let t = at(row.t);
        let disturbance = [at(row.disturbance[0]), at(row.disturbance[1])];
        if k == run.next_sample {
            let x = self.plant.observed(i, run.plant_of());
            let measured = run.sensor.measure(&x);
            let sp = Setpoint {
                lean: at(row.setpoint[0]),
                velocity: at(row.setpoint[1]),
            };
            let m = Measurement { t, x: measured };
            let (estimate, reference) = match run.controller.update(&m, &sp, disturbance) {
                Some(out) => {
                    let d = out.diagnostics;
                    run.pending = Some((k + run.delay_steps, out.torque));
                    run.faults = d.faults;
                    run.log.asin_clamps +=
                        u64::from(d.faults.asin_clamp[0] || d.faults.asin_clamp[1]);
                    run.log.faults += u64::from(d.faults.held());
                    (d.estimate.unwrap_or(disturbance), d.pendulum_reference)
                }
                None => {
                    if let Some(c) = run.controller.scheduled_torque(t) {
                        for (v, value) in self.command.iter_mut().zip(c) {
                            *v = with_lane(*v, i, value);
                        }
                    }
                    let true_reference = [at(row.true_reference[0]), at(row.true_reference[1])];
                    (disturbance, true_reference)
                }
            };
            for c in 0..2 {
                self.estimate[c] = with_lane(self.estimate[c], i, estimate[c]);
                self.pendulum_reference[c] = with_lane(self.pendulum_reference[c], i, reference[c]);
            }
            run.next_sample += run.steps_per_control;
        }
        if let Some((due, next)) = run.pending {
            if k >= due {
                for (v, value) in self.command.iter_mut().zip(next) {
                    *v = with_lane(*v, i, value);
                }
                run.pending = None;
            }
        }
        self.event = with_lane(self.event, i, run.next_event() as f64);
    }

    /// The actuator's torque of each lane over the step ([`crate::actuator::Actuator::apply`]).
    #[inline(always)]
    fn actuate(&mut self) -> [V; 2] {
        if !self.limited {
            return self.command;
        }
        core::array::from_fn(|c| {
            let command = self.command[c];
            let applied = self.applied[c];
            let max_step = self.rate_limit[c] * self.h;
            let delta = command - applied;
            let delta = delta.simd_lt(-max_step).select(-max_step, delta);
            let delta = delta.simd_gt(max_step).select(max_step, delta);
            let limit = self.torque_limit[c];
            let moved = applied + delta;
            let moved = moved.simd_lt(-limit).select(-limit, moved);
            let moved = moved.simd_gt(limit).select(limit, moved);
            self.applied[c] = moved;
            self.ideal.select(command, moved)
        })
    }

    /// Lane `i`'s run finished, its last row `last`: its result, and the
    /// lane refilled from `take`.
    fn finish(&mut self, i: usize, last: &LaneRow) -> Option<(usize, RunResult)> {
        let run = self.runs[i].take()?;
        let row = last.row(i, run.faults);
        let acc = self.metrics.accumulator(i, run.has_estimate, Some(row));
        let metrics = acc.finish(
            run.log.asin_clamps,
            run.log.faults,
            run.log.diverged.as_ref(),
        );
        Some((
            run.slot,
            RunResult {
                log: run.log,
                metrics,
            },
        ))
    }
}

/// Runs `scenarios` (each validated, as `Scenario::from_toml_str` does, and
/// with no [`unsupported`] feature) on the batch engine and returns their
/// results in order: a run that could not be started (its controller
/// refused the configuration) is an error, as from
/// [`crate::runner::run_scenario`].
pub fn run_batch(scenarios: &[&Scenario]) -> Vec<Result<RunResult, RunError>> {
    let mut results: Vec<Option<Result<RunResult, RunError>>> =
        (0..scenarios.len()).map(|_| None).collect();
    // Each plant in lanes of its own (a sweep may draw `plant.kind`).
    for kind in PlantKind::ALL {
        let slots: Vec<usize> = (0..scenarios.len())
            .filter(|&i| scenarios[i].plant.kind == kind)
            .collect();
        if slots.is_empty() {
            continue;
        }
        let group: Vec<&Scenario> = slots.iter().map(|&i| scenarios[i]).collect();
        let out = match kind {
            PlantKind::Decoupled => run_lanes::<DecoupledLanes>(&group),
            PlantKind::ThreeD => run_lanes::<ThreeDLanes>(&group),
        };
        for (slot, r) in slots.into_iter().zip(out) {
            results[slot] = Some(r);
        }
    }
    results
        .into_iter()
        .map(|r| r.expect("every run was given a plant"))
        .collect()
}

/// [`run_batch`] of runs on one plant.
fn run_lanes<P: LanePlant>(scenarios: &[&Scenario]) -> Vec<Result<RunResult, RunError>> {
    let mut results: Vec<Option<Result<RunResult, RunError>>> =
        (0..scenarios.len()).map(|_| None).collect();
    let mut next = 0usize;
    // The next run that can start, its failures to start recorded on the way.
    let mut take = |results: &mut Vec<Option<Result<RunResult, RunError>>>| {
        while next < scenarios.len() {
            let slot = next;
            next += 1;
            let s = scenarios[slot];
            debug_assert!(unsupported(s).is_none(), "{:?}", unsupported(s));
            match LaneRun::new(slot, s) {
                Ok(run) => return Some(run),
                Err(e) => results[slot] = Some(Err(e)),
            }
        }
        None
    };
    let mut lanes = Lanes {
        plant: P::new(),
        h: V::splat(1e-4),
        k: V::ZERO,
        end: V::splat(f64::NAN),
        event: V::splat(f64::NAN),
        command: [V::ZERO; 2],
        estimate: [V::ZERO; 2],
        pendulum_reference: [V::ZERO; 2],
        ideal: V::splat(TRUE),
        rate_limit: [V::splat(f64::INFINITY); 2],
        torque_limit: [V::splat(f64::INFINITY); 2],
        applied: [V::ZERO; 2],
        limited: false,
        xi: [LaneSchedule::NEW; 2],
        setpoint: [LaneSchedule::NEW; 2],
        pulsed: 0,
        metrics: LaneMetrics::NEW,
        runs: core::array::from_fn(|_| None),
    };
    for i in 0..LANES {
        let run = take(&mut results);
        lanes.load(i, run);
    }
    let half_pi = V::splat(core::f64::consts::FRAC_PI_2);
    while lanes.runs.iter().any(Option::is_some) {
        let h = lanes.h;
        let t = lanes.k * h;
        let disturbance = lanes.xi_at(t);
        let setpoint = lanes.setpoint_at(t);
        // The model at x: the true references of (16) (and, on the
        // decoupled plant, RK4's first stage).
        let true_reference = lanes.plant.true_reference(disturbance);
        let mut row = LaneRow {
            t,
            x: *lanes.plant.x(),
            torque: [V::ZERO; 2],
            disturbance,
            setpoint,
            estimate: lanes.estimate,
            pendulum_reference: lanes.pendulum_reference,
            true_reference,
            pose: lanes.plant.pose(),
        };
        // The lanes with work of their own at this step: samples, delays.
        let due = lanes.k.simd_eq(lanes.event).to_bitmask();
        if due != 0 {
            for i in lanes_of(due) {
                lanes.control(i, &row);
            }
            row.estimate = lanes.estimate;
            row.pendulum_reference = lanes.pendulum_reference;
        }
        let torque = lanes.actuate();
        row.torque = torque;
        lanes.metrics.push(&row);
        let ended = lanes.k.simd_eq(lanes.end).to_bitmask();
        // RK4 with the torque held, Ξ at t + h/2 (stages 2, 3) and t + h.
        let xi_half = lanes.xi_at(t + V::splat(0.5) * h);
        let xi_end = lanes.xi_at(t + h);
        lanes
            .plant
            .advance(h, torque, [disturbance, xi_half, xi_end]);
        let x = *lanes.plant.x();
        lanes.k += V::ONE;
        // Divergence, per lane by mask; the cause in words only where one is bad.
        let mut bad = (x[2].abs().simd_ge(half_pi)) | (x[6].abs().simd_ge(half_pi));
        for v in &x {
            bad |= !v.is_finite();
        }
        let bad = bad.to_bitmask() & !ended;
        if ended | bad == 0 {
            continue;
        }
        // An ended run's last row is in: the step just taken is dropped.
        for i in lanes_of(ended) {
            if let Some((slot, r)) = lanes.finish(i, &row) {
                results[slot] = Some(Ok(r));
            }
            let run = take(&mut results);
            lanes.load(i, run);
        }
        let states = x.map(V::to_array);
        let times = t.to_array();
        let steps = h.to_array();
        for i in lanes_of(bad) {
            let state: [f64; 8] = core::array::from_fn(|j| states[j][i]);
            let Some(cause) = bad_state(&state) else {
                continue;
            };
            let Some(run) = lanes.runs[i].as_mut() else {
                continue;
            };
            run.log.diverged = Some(Divergence {
                t: times[i] + steps[i],
                cause,
            });
            if let Some((slot, r)) = lanes.finish(i, &row) {
                results[slot] = Some(Ok(r));
            }
            let run = take(&mut results);
            lanes.load(i, run);
        }
    }
    results
        .into_iter()
        .map(|r| r.expect("every run was started or refused"))
        .collect()
}

#[cfg(test)]
mod tests {
    use super::plant::rk4_decoupled;
    use super::*;
    use crate::integrator::rk4_step_from;
    use spherebot_core::model::MassProperties;
    use spherebot_core::plant::CoupledTerms;
    use spherebot_core::Plant;

    /// One lane step is the scalar RK4 step up to the transcendentals: with
    /// four different robots and states, lane by lane within 1e-13.
    #[test]
    fn a_lane_step_is_the_scalar_step() {
        let base = Scenario::section4().robot;
        let mut mass = [MassProperties::of(&base); LANES];
        let mut states = [[0.0; 8]; LANES];
        let mut robots = [base; LANES];
        for i in 0..LANES {
            robots[i].shell_mass *= 1.0 + 0.1 * i as f64;
            robots[i].pendulum_length *= 1.0 - 0.05 * i as f64;
            mass[i] = MassProperties::of(&robots[i]);
            states[i] = [
                0.1,
                -0.2,
                0.3 - 0.1 * i as f64,
                0.4,
                1.0,
                0.5,
                -0.2,
                0.1 * i as f64,
            ];
        }
        let gather = |f: &dyn Fn(&MassProperties<f64>) -> f64| {
            V::from(core::array::from_fn::<f64, LANES, _>(|i| f(&mass[i])))
        };
        let mv = MassProperties {
            a: gather(&|m| m.a),
            mp: gather(&|m| m.mp),
            mp_r: gather(&|m| m.mp_r),
            mp_g: gather(&|m| m.mp_g),
            length: gather(&|m| m.length),
        };
        let x: [V; 8] = core::array::from_fn(|j| V::from(lane_of_rows(&states, j)));
        let (h, tau, xi) = (1e-3, [0.3, -0.2], [[0.05, 0.1], [0.06, 0.12]]);
        let k1 = CoupledTerms::with(&mv, &x).derivative(
            &x,
            tau.map(V::splat),
            [V::splat(0.04), V::splat(0.09)],
        );
        let out = rk4_decoupled(
            &mv,
            &x,
            V::splat(h),
            k1,
            tau.map(V::splat),
            xi.map(|d| d.map(V::splat)),
        );
        for i in 0..LANES {
            let plant = Plant::new(robots[i]);
            let k1 = plant.derivative(&states[i], tau, [0.04, 0.09]);
            let expect = rk4_step_from(0.0, &states[i], h, k1, |t, y| {
                plant.derivative(y, tau, if t < 0.75 * h { xi[0] } else { xi[1] })
            });
            for j in 0..8 {
                let got = out[j].to_array()[i];
                assert!(
                    (got - expect[j]).abs() <= 1e-13 * expect[j].abs().max(1.0),
                    "lane {i} x{}: {got} vs {}",
                    j + 1,
                    expect[j]
                );
            }
        }
    }

    fn lane_of_rows(states: &[[f64; 8]; LANES], j: usize) -> [f64; LANES] {
        core::array::from_fn(|i| states[i][j])
    }
}
