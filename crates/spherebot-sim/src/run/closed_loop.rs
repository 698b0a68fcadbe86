//! The loop: RK4 steps of the plant, the controller sampled every
//! `control_period` and held in between (after its computation delay),
//! the on-board chain and guidance in between, every step to an observer.

use super::adapters::{decoupled_for, three_d_for, RunPlant};
use super::dispatch::AnyController;
use crate::actuator::Actuator;
use crate::disturbance;
use crate::error::RunError;
use crate::log::{Divergence, GuidanceRow, Pose, Row, RunLog};
use crate::onboard::Onboard;
use crate::plant_spec::PlantKind;
use crate::scenario::Scenario;
use crate::sensor::Sensor;
use spherebot_core::controller::{Faults, Measurement, Setpoint};
use spherebot_core::guidance::{wrap_angle, Guidance, Path, PoseEstimate};
use spherebot_core::Real;
use std::ops::ControlFlow;

/// Runs a scenario with an `f64` controller and keeps every row (for short
/// runs: tests; commands use [`crate::runner`], which streams). The scenario
/// must have been validated, as `Scenario::from_toml_str` does.
pub fn simulate(scenario: &Scenario) -> Result<RunLog, RunError> {
    simulate_as::<f64>(scenario)
}

/// [`simulate`] with the controller computing in `F` (`f32` for the
/// embedded twin); the plant is always integrated in `f64`.
pub fn simulate_as<F: Real>(scenario: &Scenario) -> Result<RunLog, RunError> {
    let steps_per_output = (scenario.output_period / scenario.step).round().max(1.0) as u64;
    let mut rows = Vec::new();
    let mut k = 0u64;
    let mut log = simulate_observed::<F>(scenario, |row| {
        if k.is_multiple_of(steps_per_output) {
            rows.push(*row);
        }
        k += 1;
    })?;
    log.rows = rows;
    Ok(log)
}

/// Runs a scenario and calls `observe` at every integration step (t = 0,
/// step, 2·step, … through `duration`, or up to the divergence), with the
/// torque held over the step that follows. The returned log has no rows:
/// the observer decides what to keep. A controller that refuses the
/// scenario's configuration is an error, not a divergence.
pub fn simulate_observed<F: Real>(
    scenario: &Scenario,
    mut observe: impl FnMut(&Row),
) -> Result<RunLog, RunError> {
    simulate_until::<F, ()>(scenario, |row| {
        observe(row);
        ControlFlow::Continue(())
    })
    .map(|(log, _)| log)
}

/// [`simulate_observed`] with an observer that may stop the run (a sink that
/// failed): the run ends there, and the break value is returned beside the log.
pub fn simulate_until<F: Real, B>(
    scenario: &Scenario,
    observe: impl FnMut(&Row) -> ControlFlow<B>,
) -> Result<(RunLog, Option<B>), RunError> {
    match scenario.plant.kind {
        PlantKind::Decoupled => run_loop::<F, _, B>(scenario, decoupled_for(scenario), observe),
        PlantKind::ThreeD => run_loop::<F, _, B>(scenario, three_d_for(scenario)?, observe),
    }
}

fn run_loop<F: Real, P: RunPlant, B>(
    scenario: &Scenario,
    mut plant: P,
    mut observe: impl FnMut(&Row) -> ControlFlow<B>,
) -> Result<(RunLog, Option<B>), RunError> {
    let s = scenario;
    let mut log = RunLog {
        rows: Vec::new(),
        diverged: None,
        asin_clamps: 0,
        faults: 0,
        onboard: None,
    };
    let mut controller =
        AnyController::<F>::from_scenario(s).map_err(|e| RunError::Config(e.to_string()))?;
    let steps_per_control = (s.control_period / s.step).round().max(1.0) as u64;
    let delay_steps = (s.controller.computation_delay / s.step).round() as u64;
    // A sample's torque waiting out the computation delay: (due step, torque).
    let mut pending: Option<(u64, [f64; 2])> = None;
    let total_steps = (s.duration / s.step).round() as u64;
    // Schedules read by cursor: no search of the breakpoints at every RK4 stage.
    let xi_cursor =
        disturbance::TotalCursor::new(&s.eccentric_torque, &s.rolling_friction, &s.pulses);
    let xi = |t: f64| xi_cursor.at(t);
    let (lean, velocity) = (s.reference_lean.cursor(), s.reference_velocity.cursor());
    let reference = |t: f64| [lean.at(t), velocity.at(t)];
    let mut sensor = Sensor::new(s.sensor.clone());
    let mut actuator = Actuator::new(s.actuator);
    let mut last_measured = s.initial;
    let mut onboard = if s.onboard.is_off() {
        None
    } else {
        let model = s.controller.model.unwrap_or(s.robot);
        Some(
            Onboard::<F>::new(
                &s.onboard,
                &s.robot,
                &model,
                (s.control_period, s.step),
                &s.initial,
                &plant.still_signals(),
            )
            .map_err(|e| RunError::Config(format!("on-board configuration: {e}")))?,
        )
    };
    let model = s.controller.model.unwrap_or(s.robot);
    let mut startup = match &s.startup {
        Some(c) => Some(
            spherebot_core::startup::Startup::new(c.cast(), F::of(s.control_period))
                .map_err(|e| RunError::Config(e.to_string()))?,
        ),
        None => None,
    };
    let predictor = match s.controller.delay_compensation {
        true => Some(
            // The balance channel by its rates alone: its model
            // accelerations lose the 3D robot (docs/HARDWARE.md).
            spherebot_core::predictor::Predictor::<F>::new(
                &model.cast(),
                F::of(s.controller.computation_delay),
            )
            .map_err(|e| RunError::Config(e.to_string()))?
            .rates_only_on_balance(),
        ),
        false => None,
    };
    let mut command = [0.0; 2];
    let mut torque = [0.0; 2];
    let mut estimate = [0.0; 2];
    let mut pendulum_reference = [0.0; 2];
    let mut faults = Faults::default();
    let mut guided = Guided::<F>::new(s)?;
    for k in 0..=total_steps {
        let t = k as f64 * s.step;
        let scheduled = xi(t);
        let disturbance = plant.acting(scheduled);
        let sample = k.is_multiple_of(steps_per_control);
        let setpoint = match &mut guided {
            Some(g) => {
                if sample {
                    g.update(&plant, onboard.as_ref());
                }
                g.setpoint
            }
            None => reference(t),
        };
        let true_reference = plant.true_reference(disturbance);
        if sample {
            let measured = match &mut onboard {
                Some(o) => {
                    let signals = plant.box_signals(torque, disturbance);
                    o.measure(
                        &plant.estimated(),
                        &signals,
                        sensor.measure(&plant.observed()),
                    )
                }
                None => sensor.measure(&plant.observed()),
            };
            let mut x = measured.map(F::of);
            let commanded = Setpoint {
                lean: F::of(setpoint[0]),
                velocity: F::of(setpoint[1]),
            };
            let sp = match &mut startup {
                // Calibrated before t = 0, so the loop closes at the first sample.
                Some(u) => {
                    if k == 0 {
                        // Bumpless: the first output holds the switch-on pose.
                        let hold = spherebot_core::startup::holding_estimate(&model.cast(), &x);
                        controller = AnyController::<F>::from_scenario_with(s, hold)
                            .map_err(|e| RunError::Config(e.to_string()))?;
                        estimate = hold.map(F::to_f64_lossy);
                        if s.onboard.hardware.is_none() {
                            command = estimate; // an ideal servo holds the pose too
                        }
                    }
                    u.update(true, &x, &commanded).unwrap_or(commanded)
                }
                None => commanded,
            };
            let mut stamp = F::of(t);
            if let Some(p) = &predictor {
                // Over the delay the previous torque is still applied.
                let lumped = match &controller {
                    AnyController::Uesmc(c) => c
                        .lumped_estimator(spherebot_core::Channel::Balance)
                        .zip(c.lumped_estimator(spherebot_core::Channel::Velocity)),
                    _ => None,
                };
                x = match lumped {
                    Some((bx, vy)) => {
                        p.predict_lumped(&x, command.map(F::of), [bx.estimate(), vy.estimate()])
                    }
                    None => p.predict(&x, command.map(F::of), estimate.map(F::of)),
                };
                stamp = F::of(t + s.controller.computation_delay);
            }
            let m = Measurement { t: stamp, x };
            match controller.update(&m, &sp, disturbance.map(F::of)) {
                Some(out) => {
                    let d = out.diagnostics;
                    pending = Some((k + delay_steps, out.torque.map(F::to_f64_lossy)));
                    // Without an estimate (PID), the truth, as for the open loop.
                    estimate = d.estimate.map_or(disturbance, |e| e.map(F::to_f64_lossy));
                    pendulum_reference = d.pendulum_reference.map(F::to_f64_lossy);
                    faults = d.faults;
                    log.asin_clamps += u64::from(faults.asin_clamp[0] || faults.asin_clamp[1]);
                    log.faults += u64::from(faults.held());
                }
                None => {
                    if let Some(c) = controller.scheduled_torque(t) {
                        command = c;
                    }
                    estimate = disturbance;
                    pendulum_reference = true_reference;
                }
            }
            last_measured = match predictor {
                Some(_) => x.map(F::to_f64_lossy),
                None => measured,
            };
        }
        if let Some((due, next)) = pending {
            if k >= due {
                command = next;
                pending = None;
                // The actuators get the torque when it is due (after the
                // computation delay), with the measurement it came from.
                if let Some(o) = &mut onboard {
                    o.command(&last_measured, command, estimate);
                }
            }
        }
        torque = actuator.apply(command, s.step);
        if let Some(o) = &mut onboard {
            torque = o.torque(&plant.joints(), torque);
        }
        if let ControlFlow::Break(b) = observe(&Row {
            t,
            x: plant.state(),
            torque,
            disturbance,
            setpoint,
            estimate,
            pendulum_reference,
            true_reference,
            faults,
            pose: plant.pose(),
            guidance: guided.as_mut().and_then(|g| g.row(plant.pose())),
        }) {
            log.onboard = onboard.map(|o| o.report());
            return Ok((log, Some(b)));
        }
        if k == total_steps {
            break;
        }
        if let Some(cause) = plant.advance(t, s.step, torque, scheduled, &xi) {
            log.diverged = Some(Divergence {
                t: t + s.step,
                cause,
            });
            break;
        }
    }
    log.onboard = onboard.map(|o| o.report());
    Ok((log, None))
}

/// `[guidance]` in the loop: the law, its path in the controller's float
/// type, the setpoint it holds between samples, and the true pose's
/// projection (tracked along the path on its own).
struct Guided<F: Real> {
    law: Guidance<F>,
    points: Vec<[F; 2]>,
    shape: crate::guidance::PathShape,
    setpoint: [f64; 2],
    estimated: [f64; 3],
    truth_segment: usize,
    /// On a circle: the last bearing of the true position from the centre
    /// and the angle turned since the first row.
    circle_turn: Option<(f64, f64)>,
}

impl<F: Real> Guided<F> {
    fn new(s: &Scenario) -> Result<Option<Self>, RunError> {
        let Some(g) = &s.guidance else {
            return Ok(None);
        };
        let c = g.config(s.robot.shell_radius, s.control_period);
        let config = spherebot_core::guidance::GuidanceConfig {
            speed: F::of(c.speed),
            shell_radius: F::of(c.shell_radius),
            lookahead: F::of(c.lookahead),
            heading_gain: F::of(c.heading_gain),
            integral_gain: F::of(c.integral_gain),
            lean_limit: F::of(c.lean_limit),
            acceleration: F::of(c.acceleration),
            min_speed: F::of(c.min_speed),
            integral_band: F::of(c.integral_band),
            period: F::of(c.period),
        };
        let law = Guidance::new(config).map_err(|e| RunError::Config(format!("guidance: {e}")))?;
        let points = match &g.path {
            crate::guidance::PathShape::Polyline(p) => {
                p.iter().map(|q| [F::of(q[0]), F::of(q[1])]).collect()
            }
            crate::guidance::PathShape::Circle { .. } => Vec::new(),
        };
        Ok(Some(Self {
            law,
            points,
            shape: g.path.clone(),
            setpoint: [0.0; 2],
            estimated: [0.0; 3],
            truth_segment: 0,
            circle_turn: None,
        }))
    }

    /// One update of the law with the pose the robot knows: dead reckoning
    /// through the on-board chain, else the exact pose (unwrapped heading,
    /// the centre's speed along it).
    fn update<P: RunPlant>(&mut self, plant: &P, onboard: Option<&Onboard<F>>) {
        let pose = match onboard.and_then(Onboard::pose) {
            Some(p) => PoseEstimate {
                position: p.position,
                heading: p.heading,
                speed: p.speed,
            },
            None => {
                let truth = plant.pose().unwrap_or(Pose {
                    position: [0.0; 2],
                    heading: 0.0,
                    tilt: 0.0,
                });
                PoseEstimate {
                    position: truth.position,
                    heading: truth.heading,
                    speed: plant.forward_speed(),
                }
            }
        };
        self.estimated = [pose.position[0], pose.position[1], pose.heading];
        let path = match &self.shape {
            crate::guidance::PathShape::Polyline(_) => Path::Polyline(&self.points),
            crate::guidance::PathShape::Circle {
                centre,
                radius,
                clockwise,
            } => Path::Circle {
                centre: centre.map(F::of),
                radius: F::of(*radius),
                clockwise: *clockwise,
            },
        };
        let out = self.law.update(
            &path,
            &PoseEstimate {
                position: pose.position.map(F::of),
                heading: F::of(pose.heading),
                speed: F::of(pose.speed),
            },
        );
        self.setpoint = [out.lean.to_f64_lossy(), out.velocity.to_f64_lossy()];
    }

    /// The row's guidance columns at the true pose.
    fn row(&mut self, pose: Option<Pose>) -> Option<GuidanceRow> {
        let pose = pose?;
        let point = self.shape.path().locate(pose.position, self.truth_segment);
        self.truth_segment = point.segment;
        let progress = match &self.shape {
            crate::guidance::PathShape::Circle {
                centre,
                radius,
                clockwise,
            } => {
                // The arc from the first row's bearing, unwrapped.
                let bearing = (pose.position[1] - centre[1]).atan2(pose.position[0] - centre[0]);
                let (last, turned) = self.circle_turn.unwrap_or((bearing, 0.0));
                let turned = turned + wrap_angle(bearing - last);
                self.circle_turn = Some((bearing, turned));
                let sense = if *clockwise { -1.0 } else { 1.0 };
                sense * turned * radius
            }
            crate::guidance::PathShape::Polyline(_) => point.progress,
        };
        Some(GuidanceRow {
            estimated: self.estimated,
            cross_track: point.cross_track,
            progress,
            heading_error: wrap_angle(pose.heading - point.tangent),
        })
    }
}
