//! A firmware image in the controller's place: the run loop of
//! [`super::closed_loop`] with the plant, Ξ(t), the setpoints, the rows,
//! the metrics' inputs and the divergence of the host runner, and an
//! external sampled controller ([`Image`]: a firmware image on an
//! emulator, simavr or unicorn in embedded/) instead of
//! [`super::AnyController`].
//!
//! Lockstep. At every integration step k (t = k·step) the image runs on its
//! own clock to t + step; whenever it samples its sensors it reads the
//! plant's physical truth at x_k through a [`Probe`]: the IMU's specific
//! force and rates and the joints (α for the encoder, β for the servo) as
//! [`RunPlant::box_signals`] gives them (on the decoupled plant synthesised
//! by crate::imu, on the 3D plant the box's own motion), under the torques
//! of the step before. The outputs it holds at t + step ([`Drive`]) set the
//! torques over the step: through the servo and DC-motor models of
//! `[hardware]` (crate::servo, crate::dc_motor, on the plant's joints), or,
//! for a stand-in image that commands torques, through `[actuator]`. An
//! output written inside a step acts from the step's start: up to one step
//! (0.1 ms at 1e-4 s) early.
//!
//! Before t = 0 the image is switched on with the robot held still at its
//! initial pose ([`Image::switch_on`], as `simulate` calibrates its
//! estimator before t = 0) and runs until its loop closes; t = 0 is the
//! sensor sample of that period. Its sampling, its computation delay and
//! its start-up sequence are its own: the scenario's `[controller]`,
//! `[startup]` and `[estimation]` describe the image, and only the
//! scenario's `[hardware]`, `[actuator]`, `[sensor]` and `[estimation]`'s
//! IMU model are models the loop or the emulator applies.

use super::adapters::{plant_for, RunPlant};
use crate::actuator::Actuator;
use crate::dc_motor::DcMotor;
use crate::disturbance;
use crate::error::RunError;
use crate::log::{Divergence, Row, RunLog};
use crate::onboard::BoxSignals;
use crate::plant3d::Encoders;
use crate::scenario::Scenario;
use crate::servo::Servo;
use spherebot_core::controller::Faults;
use spherebot_core::State;
use spherebot_link::{faults, Telemetry};
use std::ops::ControlFlow;

/// The plant as an image's sensors see it at the current step.
pub trait Probe {
    /// Plant time of the current state, s (0 while the robot is held still
    /// before the loop closes).
    fn t(&self) -> f64;
    /// The IMU's specific force and rates in the box's axes and the
    /// joints, noise-free, at the current state (the robot held still
    /// before the loop closes).
    fn signals(&mut self) -> BoxSignals;
    /// The joints alone (α, α̇, β, β̇: the encoder's count, without the
    /// accelerations the IMU needs).
    fn joints(&self) -> Encoders;
    /// The states the `[sensor]` model is given (a stand-in image's
    /// sensor reads states, not the IMU).
    fn observed(&self) -> State<f64>;
    /// The states the image's estimate is judged against
    /// ([`RunPlant::estimated`]: on the 3D plant the heading frame's).
    fn estimated(&self) -> State<f64>;
    /// The torques (τx, τy) the plant got over the step that ended, N·m.
    fn torque(&self) -> [f64; 2];
}

/// What an image's outputs ask of the actuators over one step.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Drive {
    /// The servo's horn angle (rad from neutral; `None`: no pulses, the
    /// servo limp) as its PWM frame latched it, and the motor's duty
    /// (−1..1, signed by the direction pin), through the `[hardware]` models.
    Actuators {
        /// The horn angle the servo's loop drives to, rad.
        horn: Option<f64>,
        /// The motor's duty, −1..1.
        duty: f64,
    },
    /// Torques (τx, τy), N·m, through the scenario's `[actuator]` (a
    /// stand-in image).
    Torque([f64; 2]),
}

/// The controller's columns of a row, from the image's latest telemetry.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Columns {
    /// Ξ̂ = (Ξ̂x, Ξ̂y), N·m.
    pub estimate: [f64; 2],
    /// The pendulum references (x3d, x7d), rad.
    pub pendulum_reference: [f64; 2],
    /// The controller's fault flags.
    pub faults: Faults,
}

impl Columns {
    /// The columns a firmware's telemetry frame carries (docs/FIRMWARE.md):
    /// its Ξ̂ and references, the (16) clamp and the held output as faults.
    pub fn of_telemetry(frame: &Telemetry) -> Self {
        Self {
            estimate: frame.estimate.map(f64::from),
            pendulum_reference: frame.reference.map(f64::from),
            faults: Faults {
                asin_clamp: [frame.faults & faults::ASIN_CLAMP != 0; 2],
                non_finite_input: frame.faults & faults::CONTROLLER_HELD != 0,
                non_finite_output: false,
            },
        }
    }
}

/// An external sampled controller: a firmware image on an emulator.
pub trait Image {
    /// Runs the image from power-on with the robot held still (`probe`
    /// reads the still robot) until its loop closes; an error (one line)
    /// when it does not.
    fn switch_on(&mut self, probe: &mut dyn Probe) -> Result<(), String>;
    /// Runs the image's clock to plant time `t`, its sensors reading the
    /// plant through `probe`; the outputs it holds then. An error (one
    /// line) when the image cannot go on (a crash).
    fn run_to(&mut self, t: f64, probe: &mut dyn Probe) -> Result<Drive, String>;
    /// The controller's columns for the rows (`None` before the first
    /// telemetry frame).
    fn columns(&self) -> Option<Columns>;
}

/// The plant held still at its initial pose, before the loop closes.
struct Still {
    signals: BoxSignals,
    observed: State<f64>,
    estimated: State<f64>,
}

impl Probe for Still {
    fn t(&self) -> f64 {
        0.0
    }
    fn signals(&mut self) -> BoxSignals {
        self.signals
    }
    fn joints(&self) -> Encoders {
        self.signals.joints
    }
    fn observed(&self) -> State<f64> {
        self.observed
    }
    fn estimated(&self) -> State<f64> {
        self.estimated
    }
    fn torque(&self) -> [f64; 2] {
        [0.0; 2]
    }
}

/// The plant at step k under the previous step's torques.
struct Live<'a> {
    plant: &'a mut dyn RunPlant,
    t: f64,
    torque: [f64; 2],
    disturbance: [f64; 2],
}

impl Probe for Live<'_> {
    fn t(&self) -> f64 {
        self.t
    }
    fn signals(&mut self) -> BoxSignals {
        self.plant.box_signals(self.torque, self.disturbance)
    }
    fn joints(&self) -> Encoders {
        self.plant.joints()
    }
    fn observed(&self) -> State<f64> {
        self.plant.observed()
    }
    fn estimated(&self) -> State<f64> {
        self.plant.estimated()
    }
    fn torque(&self) -> [f64; 2] {
        self.torque
    }
}

/// Runs `scenario` on its plant (`[plant] kind`, decoupled or 3D) with
/// `image` in the controller's place, calling `observe` at every
/// integration step as [`super::simulate_until`] does. The log's
/// `asin_clamps` and `faults` count the control samples whose latest
/// telemetry had those flags. An image that does not close its loop or
/// crashes is [`RunError::Image`].
pub fn simulate_image<B>(
    scenario: &Scenario,
    image: &mut dyn Image,
    mut observe: impl FnMut(&Row) -> ControlFlow<B>,
) -> Result<(RunLog, Option<B>), RunError> {
    let s = scenario;
    let mut plant = plant_for(s)?;
    let mut log = RunLog {
        rows: Vec::new(),
        diverged: None,
        asin_clamps: 0,
        faults: 0,
        onboard: None,
    };
    let steps_per_control = (s.control_period / s.step).round().max(1.0) as u64;
    let total_steps = (s.duration / s.step).round() as u64;
    let xi_cursor =
        disturbance::TotalCursor::new(&s.eccentric_torque, &s.rolling_friction, &s.pulses);
    let xi = |t: f64| xi_cursor.at(t);
    let (lean, velocity) = (s.reference_lean.cursor(), s.reference_velocity.cursor());
    let models = s
        .onboard
        .hardware
        .map(|hw| (Servo::new(&hw), DcMotor::new(&hw)));
    let mut actuator = Actuator::new(s.actuator);
    let mut still = Still {
        signals: plant.still_signals(),
        observed: plant.observed(),
        estimated: plant.estimated(),
    };
    image.switch_on(&mut still).map_err(RunError::Image)?;
    let mut torque = [0.0; 2];
    for k in 0..=total_steps {
        let t = k as f64 * s.step;
        let scheduled = xi(t);
        let disturbance = plant.acting(scheduled);
        let true_reference = plant.true_reference(disturbance);
        let drive = {
            let mut probe = Live {
                plant: &mut *plant,
                t,
                torque,
                disturbance,
            };
            image
                .run_to(t + s.step, &mut probe)
                .map_err(RunError::Image)?
        };
        torque = match drive {
            Drive::Actuators { horn, duty } => {
                let (servo, motor) = models.as_ref().ok_or_else(|| {
                    RunError::Image(
                        "the image drives a servo and a motor: the scenario needs [hardware]"
                            .into(),
                    )
                })?;
                let j = plant.joints();
                [
                    horn.map_or(0.0, |h| servo.pendulum_torque(h, j.servo, j.servo_rate)),
                    motor.torque(duty, j.motor_rate),
                ]
            }
            Drive::Torque(command) => actuator.apply(command, s.step),
        };
        let columns = image.columns().unwrap_or_default();
        if k.is_multiple_of(steps_per_control) {
            let f = columns.faults;
            log.asin_clamps += u64::from(f.asin_clamp[0] || f.asin_clamp[1]);
            log.faults += u64::from(f.held());
        }
        if let ControlFlow::Break(b) = observe(&Row {
            t,
            x: plant.state(),
            torque,
            disturbance,
            setpoint: [lean.at(t), velocity.at(t)],
            estimate: columns.estimate,
            pendulum_reference: columns.pendulum_reference,
            true_reference,
            faults: columns.faults,
            pose: plant.pose(),
            guidance: None,
        }) {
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
    Ok((log, None))
}
