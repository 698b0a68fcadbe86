//! The batch engine: many runs of the decoupled plant (6) + (12) stepped
//! together, four at a time in SIMD lanes (`wide::f64x4`, structure of
//! arrays), for sweeps and tuning (docs/PERFORMANCE.md).
//!
//! What is in lanes is what costs at every step: the model of (14), (7) and
//! (13) at the state (the core's own [`CoupledTerms`], generic over
//! [`spherebot_core::Lane`]), the true references of (16) (its
//! `equilibrium_angle`, a masked select), RK4's four stages and the
//! divergence test (a mask per lane). What happens once per control sample
//! or is cheap stays per lane, in the scalar engine's own code: the sensor
//! model, the controller (`f64`, exactly as [`crate::run`] calls it; with a
//! 200 Hz loop and h = 10⁻⁴ s one step in 50), the computation delay, the
//! actuator, the schedules and the metrics' [`Accumulator`]. A lane whose run
//! ends (its duration reached, or diverged) is refilled with the next run.
//!
//! The lanes' `sin`, `cos` and `asin` are `wide`'s polynomials, not the C
//! library's: a run agrees with the scalar engine to rounding, not bit for
//! bit (measured in docs/PERFORMANCE.md). Everything else is the same IEEE
//! arithmetic in the same order.
//!
//! Not covered (see [`unsupported`]): the 3D plant, the on-board chain,
//! guidance, the start-up sequence, delay compensation and the opposing
//! rolling friction; such a scenario runs on the scalar engine.

use crate::actuator::Actuator;
use crate::disturbance::{Schedule, ScheduleCursor, TotalCursor};
use crate::error::RunError;
use crate::log::{bad_state, Divergence, Row, RunLog};
use crate::metrics::Accumulator;
use crate::plant_spec::PlantKind;
use crate::run::AnyController;
use crate::runner::{accumulator_for, RunResult};
use crate::scenario::Scenario;
use crate::sensor::Sensor;
use spherebot_core::controller::{Faults, Measurement, Setpoint};
use spherebot_core::model::MassProperties;
use spherebot_core::plant::CoupledTerms;
use spherebot_core::State;
use wide::f64x4;

/// Runs stepped together.
pub const LANES: usize = 4;

/// Four values, one per run.
type V = f64x4;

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
    if !matches!(s.plant.kind, PlantKind::Decoupled) {
        Some("the 3D plant")
    } else if !s.onboard.is_off() {
        Some("the on-board chain")
    } else if s.guidance.is_some() {
        Some("guidance")
    } else if s.startup.is_some() {
        Some("the start-up sequence")
    } else if s.controller.delay_compensation {
        Some("delay compensation")
    } else if s.rolling_friction_opposes {
        Some("the opposing rolling friction")
    } else {
        None
    }
}

/// The values of two schedules that each have one breakpoint (a constant:
/// [`crate::disturbance::Schedule::at`] gives its value at every t).
fn constant(a: &Schedule, b: &Schedule) -> Option<[f64; 2]> {
    match (a.points(), b.points()) {
        ([(_, x)], [(_, y)]) => Some([*x, *y]),
        _ => None,
    }
}

/// One run in a lane: everything of [`crate::run`]'s loop but the plant state.
struct LaneRun<'a> {
    /// Its place in the caller's list.
    slot: usize,
    h: f64,
    total_steps: u64,
    steps_per_control: u64,
    delay_steps: u64,
    controller: AnyController<f64>,
    xi: TotalCursor<'a>,
    /// Ξ when it is the same at every t (constant schedules, no pulse): the
    /// cursor is then not asked.
    xi_constant: Option<[f64; 2]>,
    lean: ScheduleCursor<'a>,
    velocity: ScheduleCursor<'a>,
    /// The setpoint when both its schedules are constant.
    setpoint_constant: Option<[f64; 2]>,
    sensor: Sensor,
    actuator: Actuator,
    acc: Accumulator,
    log: RunLog,
    /// The step: t = k·h.
    k: u64,
    pending: Option<(u64, [f64; 2])>,
    command: [f64; 2],
    estimate: [f64; 2],
    pendulum_reference: [f64; 2],
    faults: Faults,
    /// Ξ and the setpoint at the current step.
    disturbance: [f64; 2],
    setpoint: [f64; 2],
}

impl<'a> LaneRun<'a> {
    fn new(slot: usize, s: &'a Scenario) -> Result<Self, RunError> {
        let controller =
            AnyController::<f64>::from_scenario(s).map_err(|e| RunError::Config(e.to_string()))?;
        Ok(Self {
            slot,
            h: s.step,
            total_steps: (s.duration / s.step).round() as u64,
            steps_per_control: (s.control_period / s.step).round().max(1.0) as u64,
            delay_steps: (s.controller.computation_delay / s.step).round() as u64,
            controller,
            xi: TotalCursor::new(&s.eccentric_torque, &s.rolling_friction, &s.pulses),
            xi_constant: constant(&s.eccentric_torque, &s.rolling_friction)
                .filter(|_| s.pulses.is_empty()),
            lean: s.reference_lean.cursor(),
            velocity: s.reference_velocity.cursor(),
            setpoint_constant: constant(&s.reference_lean, &s.reference_velocity),
            sensor: Sensor::new(s.sensor.clone()),
            actuator: Actuator::new(s.actuator),
            acc: accumulator_for(s),
            log: RunLog {
                rows: Vec::new(),
                diverged: None,
                asin_clamps: 0,
                faults: 0,
                onboard: None,
            },
            k: 0,
            pending: None,
            command: [0.0; 2],
            estimate: [0.0; 2],
            pendulum_reference: [0.0; 2],
            faults: Faults::default(),
            disturbance: [0.0; 2],
            setpoint: [0.0; 2],
        })
    }

    fn t(&self) -> f64 {
        self.k as f64 * self.h
    }

    /// Ξ at `t`, as [`crate::disturbance::total`].
    #[inline]
    fn xi_at(&self, t: f64) -> [f64; 2] {
        match self.xi_constant {
            Some(xi) => xi,
            None => self.xi.at(t),
        }
    }

    /// The step's start: Ξ and the setpoint at t.
    fn begin(&mut self) {
        let t = self.t();
        self.disturbance = self.xi_at(t);
        self.setpoint = match self.setpoint_constant {
            Some(sp) => sp,
            None => [self.lean.at(t), self.velocity.at(t)],
        };
    }

    /// The controller's sample (when due), the delay and the actuator at the
    /// state `x`, then the step's row into the metrics: as [`crate::run`]'s
    /// loop without the parts [`unsupported`] names. Returns the torque held
    /// over the step.
    fn control(&mut self, x: &State<f64>, true_reference: [f64; 2]) -> [f64; 2] {
        let t = self.t();
        let k = self.k;
        let disturbance = self.disturbance;
        if k.is_multiple_of(self.steps_per_control) {
            let measured = self.sensor.measure(x);
            let sp = Setpoint {
                lean: self.setpoint[0],
                velocity: self.setpoint[1],
            };
            let m = Measurement { t, x: measured };
            match self.controller.update(&m, &sp, disturbance) {
                Some(out) => {
                    let d = out.diagnostics;
                    self.pending = Some((k + self.delay_steps, out.torque));
                    self.estimate = d.estimate.unwrap_or(disturbance);
                    self.pendulum_reference = d.pendulum_reference;
                    self.faults = d.faults;
                    self.log.asin_clamps +=
                        u64::from(d.faults.asin_clamp[0] || d.faults.asin_clamp[1]);
                    self.log.faults += u64::from(d.faults.held());
                }
                None => {
                    if let Some(c) = self.controller.scheduled_torque(t) {
                        self.command = c;
                    }
                    self.estimate = disturbance;
                    self.pendulum_reference = true_reference;
                }
            }
        }
        if let Some((due, next)) = self.pending {
            if k >= due {
                self.command = next;
                self.pending = None;
            }
        }
        let torque = self.actuator.apply(self.command, self.h);
        self.acc.push(&Row {
            t,
            x: *x,
            torque,
            disturbance,
            setpoint: self.setpoint,
            estimate: self.estimate,
            pendulum_reference: self.pendulum_reference,
            true_reference,
            faults: self.faults,
            pose: None,
            guidance: None,
        });
        torque
    }

    fn finish(self) -> (usize, RunResult) {
        let metrics = self.acc.finish(
            self.log.asin_clamps,
            self.log.faults,
            self.log.diverged.as_ref(),
        );
        (
            self.slot,
            RunResult {
                log: self.log,
                metrics,
            },
        )
    }
}

/// The lanes: the plant states and mass products in structure-of-arrays
/// form, and the run in each lane (`None`: idle, no run left).
struct Lanes<'a> {
    x: [V; 8],
    mass: MassProperties<V>,
    h: V,
    runs: [Option<LaneRun<'a>>; LANES],
}

/// Lane `i` of `v` set to `value`.
fn with_lane(v: V, i: usize, value: f64) -> V {
    let mut a = v.to_array();
    a[i] = value;
    V::from(a)
}

/// Lane `i` of each of `v`.
fn lane_of<const N: usize>(v: &[[f64; LANES]; N], i: usize) -> [f64; N] {
    core::array::from_fn(|j| v[j][i])
}

impl<'a> Lanes<'a> {
    /// Puts the run `run` of scenario `s` in lane `i` (or idles the lane).
    fn load(&mut self, i: usize, item: Option<(LaneRun<'a>, &'a Scenario)>) {
        // An idle lane keeps a harmless state: upright, at rest.
        let (x, m, h) = match &item {
            Some((run, s)) => (s.initial, MassProperties::of(&s.robot), run.h),
            None => (
                [0.0; 8],
                MassProperties::of(&Scenario::section4().robot),
                1e-4,
            ),
        };
        for (v, value) in self.x.iter_mut().zip(x) {
            *v = with_lane(*v, i, value);
        }
        self.mass = MassProperties {
            a: with_lane(self.mass.a, i, m.a),
            mp: with_lane(self.mass.mp, i, m.mp),
            mp_r: with_lane(self.mass.mp_r, i, m.mp_r),
            mp_g: with_lane(self.mass.mp_g, i, m.mp_g),
            length: with_lane(self.mass.length, i, m.length),
        };
        self.h = with_lane(self.h, i, h);
        self.runs[i] = item.map(|(run, _)| run);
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
    let mut next = 0usize;
    // The next run that can start, its failures to start recorded on the way.
    let mut take = |results: &mut Vec<Option<Result<RunResult, RunError>>>| {
        while next < scenarios.len() {
            let slot = next;
            next += 1;
            let s = scenarios[slot];
            debug_assert!(unsupported(s).is_none(), "{:?}", unsupported(s));
            match LaneRun::new(slot, s) {
                Ok(run) => return Some((run, s)),
                Err(e) => results[slot] = Some(Err(e)),
            }
        }
        None
    };
    let mut lanes = Lanes {
        x: [V::ZERO; 8],
        mass: MassProperties {
            a: V::ONE,
            mp: V::ONE,
            mp_r: V::ONE,
            mp_g: V::ONE,
            length: V::ONE,
        },
        h: V::ZERO,
        runs: [None, None, None, None],
    };
    for i in 0..LANES {
        let item = take(&mut results);
        lanes.load(i, item);
    }
    let half_pi = V::splat(core::f64::consts::FRAC_PI_2);
    while lanes.runs.iter().any(Option::is_some) {
        // The step's start: Ξ and the setpoint of each run at its own t.
        let mut xi = [[0.0; LANES]; 2];
        for (i, run) in lanes.runs.iter_mut().enumerate() {
            if let Some(run) = run {
                run.begin();
                xi[0][i] = run.disturbance[0];
                xi[1][i] = run.disturbance[1];
            }
        }
        let xi_v = xi.map(V::from);
        // The model at x: the true references of (16) and RK4's first stage.
        let terms = CoupledTerms::with(&lanes.mass, &lanes.x);
        let references = [
            terms.balance.equilibrium_angle(xi_v[0]).0.to_array(),
            terms.velocity.equilibrium_angle(xi_v[1]).0.to_array(),
        ];
        let states = lanes.x.map(V::to_array);
        let mut torque = [[0.0; LANES]; 2];
        let mut ended = [false; LANES];
        for (i, slot) in lanes.runs.iter_mut().enumerate() {
            if let Some(run) = slot {
                let tau = run.control(&lane_of(&states, i), lane_of(&references, i));
                torque[0][i] = tau[0];
                torque[1][i] = tau[1];
                ended[i] = run.k == run.total_steps;
            }
        }
        // RK4 with the torque held, Ξ at t + h/2 (stages 2, 3) and t + h.
        let mut xi_half = [[0.0; LANES]; 2];
        let mut xi_end = [[0.0; LANES]; 2];
        for (i, run) in lanes.runs.iter().enumerate() {
            if let Some(run) = run {
                let t = run.t();
                let a = run.xi_at(t + 0.5 * run.h);
                let b = run.xi_at(t + run.h);
                (xi_half[0][i], xi_half[1][i]) = (a[0], a[1]);
                (xi_end[0][i], xi_end[1][i]) = (b[0], b[1]);
            }
        }
        let tau = torque.map(V::from);
        let k1 = terms.derivative(&lanes.x, tau, xi_v);
        let x = rk4_lanes(
            &lanes.mass,
            &lanes.x,
            lanes.h,
            k1,
            tau,
            [xi_half.map(V::from), xi_end.map(V::from)],
        );
        lanes.x = x;
        // Divergence, per lane by mask; the cause in words only where one is bad.
        let mut bad = (x[2].abs().simd_ge(half_pi)) | (x[6].abs().simd_ge(half_pi));
        for v in &x {
            bad |= !v.is_finite();
        }
        let bad = bad.to_bitmask();
        let states = (bad != 0).then(|| x.map(V::to_array));
        for (i, &end) in ended.iter().enumerate() {
            if end {
                // Its last row is in: the step just taken is dropped, the
                // lane refilled (the next run starts at its own t = 0).
                if let Some((slot, r)) = lanes.runs[i].take().map(LaneRun::finish) {
                    results[slot] = Some(Ok(r));
                }
                let item = take(&mut results);
                lanes.load(i, item);
                continue;
            }
            let Some(run) = &mut lanes.runs[i] else {
                continue;
            };
            let t = run.t();
            run.k += 1;
            if bad & (1 << i) == 0 {
                continue;
            }
            let state = lane_of(states.as_ref().expect("set when a lane is bad"), i);
            if let Some(cause) = bad_state(&state) {
                run.log.diverged = Some(Divergence {
                    t: t + run.h,
                    cause,
                });
                if let Some((slot, r)) = lanes.runs[i].take().map(LaneRun::finish) {
                    results[slot] = Some(Ok(r));
                }
                let item = take(&mut results);
                lanes.load(i, item);
            }
        }
    }
    results
        .into_iter()
        .map(|r| r.expect("every run was started or refused"))
        .collect()
}

/// One RK4 step in lanes from k1, as [`crate::integrator::rk4_step_from`]
/// (the same operations in the same order): stages 2 and 3 with Ξ at
/// t + h/2 (`xi[0]`), stage 4 with Ξ at t + h (`xi[1]`).
#[inline]
fn rk4_lanes(
    mass: &MassProperties<V>,
    x: &[V; 8],
    h: V,
    k1: [V; 8],
    torque: [V; 2],
    xi: [[V; 2]; 2],
) -> [V; 8] {
    let f = |y: &[V; 8], d: [V; 2]| CoupledTerms::with(mass, y).derivative(y, torque, d);
    let stage = |k: &[V; 8], s: V| -> [V; 8] { core::array::from_fn(|i| x[i] + s * k[i]) };
    let half = V::splat(0.5) * h;
    let k2 = f(&stage(&k1, half), xi[0]);
    let k3 = f(&stage(&k2, half), xi[0]);
    let k4 = f(&stage(&k3, h), xi[1]);
    let two = V::splat(2.0);
    let sixth = h / V::splat(6.0);
    core::array::from_fn(|i| x[i] + sixth * (k1[i] + two * k2[i] + two * k3[i] + k4[i]))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::integrator::rk4_step_from;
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
            V::from([f(&mass[0]), f(&mass[1]), f(&mass[2]), f(&mass[3])])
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
        let out = rk4_lanes(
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
