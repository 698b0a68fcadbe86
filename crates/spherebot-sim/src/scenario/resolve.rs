//! From the typed document to a [`Scenario`]: every key left out takes the
//! value of [`Scenario::section4`], key by key in every table; ranges and the
//! checks that involve several keys, each error naming the key and the line.

use super::document::{
    ControllerDoc, EstimationDoc, GainValue, GuidanceDoc, HardwareDoc, InertiaDoc, Leaf, ModelDoc,
    MotorDoc, PlantDoc, PulseDoc, RobotDoc, ScenarioDoc, SensorDoc, ServoDoc,
};
use super::error::{line_of, ScenarioError};
use super::{whole_multiple, ControllerKind, ControllerSpec, Scenario, MAX_DELAY};
use crate::actuator::ActuatorModel;
use crate::disturbance::{Channel, Pulse};
use crate::error::shortest;
use crate::guidance::{GuidanceSpec, PathShape};
use crate::onboard::{EstimationSpec, OnboardSpec};
use crate::plant3d::{RollingResistance, Spin};
use crate::plant_spec::{InertiaSpec, Observe, PlantKind, PlantSpec};
use crate::sensor::{Dropout, SensorModel};
use spherebot_core::gains::{GainError, GAIN_NAMES};
use spherebot_core::guidance::PathError;
use spherebot_core::hardware::{HardwareParams, Limits};
use spherebot_core::params::Problem;
use spherebot_core::{GainSet, Preset, RobotParams};
use std::ops::Range;

type Span = Option<Range<usize>>;

/// The span of a key, if it was written.
fn span<T>(leaf: &Option<Leaf<T>>) -> Span {
    leaf.as_ref().and_then(|l| l.span.clone())
}

/// Resolves `doc`, read from `text` (for the lines of spans).
pub(super) fn scenario(text: &str, doc: ScenarioDoc) -> Result<Scenario, ScenarioError> {
    Resolver { text }.scenario(doc)
}

struct Resolver<'a> {
    text: &'a str,
}

impl Resolver<'_> {
    fn error<T>(&self, key: &str, span: Span, msg: impl AsRef<str>) -> Result<T, ScenarioError> {
        Err(ScenarioError::new(
            Some(key.to_string()),
            span.map(|s| line_of(self.text, s.start)),
            msg,
        ))
    }

    fn finite(&self, key: &str, leaf: &Leaf<f64>) -> Result<f64, ScenarioError> {
        let x = leaf.value;
        if x.is_finite() {
            Ok(x)
        } else {
            self.error(
                key,
                leaf.span.clone(),
                format!("must be finite (got {})", shortest(x)),
            )
        }
    }

    /// A finite number > 0 (`default` when absent).
    fn positive(
        &self,
        key: &str,
        leaf: &Option<Leaf<f64>>,
        default: f64,
    ) -> Result<f64, ScenarioError> {
        self.bounded(key, leaf, default, |x| x > 0.0, "must be positive")
    }

    /// A finite number ≥ 0 (`default` when absent).
    fn non_negative(
        &self,
        key: &str,
        leaf: &Option<Leaf<f64>>,
        default: f64,
    ) -> Result<f64, ScenarioError> {
        self.bounded(key, leaf, default, |x| x >= 0.0, "must not be negative")
    }

    /// A finite number for which `ok` holds, else `problem (got x)`.
    fn bounded(
        &self,
        key: &str,
        leaf: &Option<Leaf<f64>>,
        default: f64,
        ok: fn(f64) -> bool,
        problem: &str,
    ) -> Result<f64, ScenarioError> {
        let Some(l) = leaf else { return Ok(default) };
        let x = self.finite(key, l)?;
        if ok(x) {
            Ok(x)
        } else {
            self.error(
                key,
                l.span.clone(),
                format!("{problem} (got {})", shortest(x)),
            )
        }
    }

    /// One of `all` by name (`None` when absent).
    fn choose<T: Copy>(
        &self,
        key: &str,
        leaf: &Option<Leaf<String>>,
        what: &str,
        all: &[(T, &str)],
    ) -> Result<Option<T>, ScenarioError> {
        let Some(l) = leaf else { return Ok(None) };
        match all.iter().find(|(_, n)| *n == l.value) {
            Some((t, _)) => Ok(Some(*t)),
            None => {
                let valid: Vec<&str> = all.iter().map(|(_, n)| *n).collect();
                self.error(
                    key,
                    l.span.clone(),
                    format!("unknown {what} {:?} (valid: {})", l.value, valid.join(", ")),
                )
            }
        }
    }

    fn scenario(&self, doc: ScenarioDoc) -> Result<Scenario, ScenarioError> {
        let mut s = Scenario::section4();
        if let Some(l) = &doc.name {
            let name = &l.value;
            let ok_chars = name
                .chars()
                .all(|c| c.is_ascii_alphanumeric() || matches!(c, '-' | '_' | '.'));
            if name.is_empty() || name.starts_with('.') || !ok_chars {
                return self.error(
                    "name",
                    l.span.clone(),
                    format!("must be non-empty, use only letters, digits, '-', '_', '.', and not start with '.' (it names the output directory; got {name:?})"),
                );
            }
            s.name = name.clone();
        }
        s.duration = self.positive("duration", &doc.duration, s.duration)?;
        s.step = self.positive("step", &doc.step, s.step)?;
        s.control_period =
            self.positive("control_period", &doc.control_period, s.control_period)?;
        s.output_period = self.positive("output_period", &doc.output_period, s.output_period)?;
        self.periods(&s, &doc)?;

        if let Some(robot) = &doc.robot {
            self.robot(robot, &mut s.robot)?;
            if let Some(inertia) = &robot.inertia {
                s.plant.inertia = self.inertia(inertia)?;
            }
        }
        let rest = match doc.initial.as_ref().and_then(|i| i.rest.as_ref()) {
            Some(l) if l.value => {
                let given: Vec<String> = doc
                    .initial
                    .iter()
                    .flat_map(|i| i.keys())
                    .enumerate()
                    .filter(|(_, leaf)| leaf.is_some())
                    .map(|(i, _)| format!("initial.x{}", i + 1))
                    .collect();
                if !given.is_empty() {
                    return self.error(
                        "initial.rest",
                        l.span.clone(),
                        format!(
                            "rest = true finds x1..x8 itself: leave out {}",
                            given.join(", ")
                        ),
                    );
                }
                true
            }
            _ => false,
        };
        if let Some(initial) = &doc.initial {
            for (i, leaf) in initial.keys().into_iter().enumerate() {
                let Some(l) = leaf else { continue };
                let key = format!("initial.x{}", i + 1);
                s.initial[i] = self.finite(&key, l)?;
                // x3 = ζ, x7 = γ: the projection (14) needs |ζ|, |γ| < π/2.
                if (i == 2 || i == 6) && s.initial[i].abs() >= std::f64::consts::FRAC_PI_2 {
                    return self.error(
                        &key,
                        l.span.clone(),
                        format!("pendulum angle must be inside (-pi/2, pi/2), where the projection (14) holds (got {})", shortest(s.initial[i])),
                    );
                }
            }
        }
        if let Some(r) = &doc.reference {
            if let Some(l) = &r.velocity {
                s.reference_velocity = l.value.0 .0.clone();
            }
            if let Some(l) = &r.lean {
                s.reference_lean = l.value.0 .0.clone();
            }
        }
        // A robot at rest stays at rest: friction, not a torque (unless the file says otherwise).
        s.rolling_friction_opposes = rest;
        if let Some(d) = doc.disturbance {
            if let Some(l) = d.eccentric_torque {
                s.eccentric_torque = l.value.0;
            }
            if let Some(l) = d.rolling_friction {
                s.rolling_friction = l.value.0;
            }
            if let Some(l) = d.rolling_friction_opposes {
                s.rolling_friction_opposes = l.value;
            } else if rest {
                s.rolling_friction_opposes = true;
            }
            for (i, p) in d.pulse.iter().flatten().enumerate() {
                s.pulses.push(self.pulse(i, p)?);
            }
        }
        if let Some(sensor) = &doc.sensor {
            s.sensor = self.sensor(sensor)?;
        }
        if let Some(a) = &doc.actuator {
            let none = ActuatorModel::default();
            s.actuator = ActuatorModel {
                torque_limit: a
                    .torque_limit
                    .as_ref()
                    .map_or(none.torque_limit, |l| l.value.0),
                rate_limit: a.rate_limit.as_ref().map_or(none.rate_limit, |l| l.value.0),
            };
        }
        s.onboard = OnboardSpec {
            hardware: doc
                .hardware
                .as_ref()
                .map(|h| self.hardware(h))
                .transpose()?,
            estimation: match &doc.estimation {
                Some(e) => self.estimation(e)?,
                None => None,
            },
        };
        if let Some(c) = &doc.controller {
            s.controller = self.controller(c, &s)?;
        }
        if let Some(plant) = &doc.plant {
            self.plant(plant, &mut s.plant)?;
        }
        if let Some(u) = &doc.startup {
            let d = spherebot_core::startup::StartupConfig::<f64>::default();
            s.startup = Some(spherebot_core::startup::StartupConfig {
                lean_rate: self.positive("startup.lean_rate", &u.lean_rate, d.lean_rate)?,
                acceleration: self.positive(
                    "startup.acceleration",
                    &u.acceleration,
                    d.acceleration,
                )?,
            });
        }
        if s.plant.kind == PlantKind::ThreeD {
            let plant = s.plant.plant3d(&s.robot).or_else(|message| {
                let key = if message.contains("friction") || message.contains("rate") {
                    "plant"
                } else {
                    "robot.inertia"
                };
                self.error(key, None, message)
            })?;
            if rest {
                s.initial = self.rest(crate::rest::plant3d(
                    &plant,
                    &s.robot,
                    self.disturbance_at_start(&s),
                    s.onboard.hardware.as_ref(),
                ))?;
            }
            if let Err(message) = plant.initial_state(&s.initial) {
                return self.error("initial", None, format!("{message} (the 3D plant's start)"));
            }
        } else if rest {
            if !s.rolling_friction_opposes && self.disturbance_at_start(&s)[1] != 0.0 {
                return self.error(
                    "initial.rest",
                    None,
                    "disturbance.rolling_friction_opposes = false: a constant Ξy(0) pushes a robot at rest",
                );
            }
            s.initial = self.rest(crate::rest::decoupled(
                &s.robot,
                self.disturbance_at_start(&s),
                s.onboard.hardware.as_ref(),
            ))?;
        }
        if let Some(g) = &doc.guidance {
            if let Some(r) = &doc.reference {
                let written = span(&r.velocity).or(span(&r.lean));
                return self.error(
                    "reference",
                    written,
                    "cannot be given with [guidance], which sets the lean and speed setpoints",
                );
            }
            if s.plant.kind != PlantKind::ThreeD {
                return self.error(
                    "guidance",
                    span(&g.speed),
                    "needs [plant] kind = \"3d\" (the decoupled model has no heading)",
                );
            }
            s.guidance = Some(self.guidance(g, &s)?);
        }
        if let Some((key, message)) = s.lqi_design_problem() {
            // Blame the [controller.lqi] key the file writes, if any.
            let lqi = doc.controller.as_ref().and_then(|c| c.lqi.as_ref());
            let written = |k: &'static str| {
                lqi.and_then(|l| match k {
                    "controller.lqi.state_weights" => span(&l.state_weights),
                    "controller.lqi.torque_weight" => span(&l.torque_weight),
                    _ => span(&l.design_disturbance),
                })
                .map(|s| (k, s))
            };
            let (key, at) = match key {
                // The weights as a whole: the first of them the file writes.
                "controller.lqi" => written("controller.lqi.state_weights")
                    .or_else(|| written("controller.lqi.torque_weight"))
                    .map_or((key, None), |(k, s)| (k, Some(s))),
                _ => (key, written(key).map(|(_, s)| s)),
            };
            return self.error(key, at, message);
        }
        Ok(s)
    }

    /// Ξ(0): the schedules and the pulses active at t = 0.
    fn disturbance_at_start(&self, s: &Scenario) -> [f64; 2] {
        crate::disturbance::total(&s.eccentric_torque, &s.rolling_friction, &s.pulses, 0.0)
    }

    /// The rest pose, or the error naming its keys.
    fn rest(
        &self,
        pose: Result<([f64; 8], f64), crate::rest::NoRestPose>,
    ) -> Result<[f64; 8], ScenarioError> {
        match pose {
            Ok((x, _)) => Ok(x),
            Err(e) => self.error(
                &e.keys.join(", "),
                None,
                format!("no rest pose: {}", e.reason),
            ),
        }
    }

    /// `[guidance]`, with the robot and the on-board parts of `s` resolved.
    fn guidance(&self, doc: &GuidanceDoc, s: &Scenario) -> Result<GuidanceSpec, ScenarioError> {
        let Some(speed_leaf) = &doc.speed else {
            return self.error("guidance.speed", None, "is required (m/s along the path)");
        };
        let speed = self.positive("guidance.speed", &doc.speed, 0.0)?;
        // The drive's top speed: the gearbox's no-load speed at the battery
        // voltage, rolling the shell at R·ω.
        let hw = s.onboard.hardware.unwrap_or_default();
        let top = s.robot.shell_radius * hw.motor.no_load_speed * hw.battery_voltage
            / hw.motor.rated_voltage;
        if speed >= top {
            return self.error(
                "guidance.speed",
                speed_leaf.span.clone(),
                format!(
                    "must be below the motor's top speed R·ω0·V/V_rated = {top:.3} m/s (got {speed})"
                ),
            );
        }
        let path = match (&doc.path, &doc.circle) {
            (Some(_), Some(c)) => {
                return self.error(
                    "guidance.circle",
                    span(&c.radius).or(span(&c.centre)),
                    "cannot be given with `path`: one or the other",
                )
            }
            (None, None) => {
                return self.error(
                    "guidance",
                    span(&doc.speed),
                    "needs `path = [[x, y], ...]` or `circle = { centre = [x, y], radius = r }`",
                )
            }
            (Some(l), None) => {
                let shape = PathShape::Polyline(l.value.0.clone());
                if let Err(e) = shape.path().validate() {
                    let got = match e {
                        PathError::NotFinite { index } | PathError::RepeatedPoint { index } => {
                            format!(" (got {:?})", l.value.0[index])
                        }
                        _ => format!(" (got {} points)", l.value.0.len()),
                    };
                    return self.error(
                        "guidance.path",
                        l.span.clone(),
                        format!("{}{got}", e.to_string().trim_start_matches("`path` ")),
                    );
                }
                shape
            }
            (None, Some(c)) => {
                let Some(centre) = &c.centre else {
                    return self.error("guidance.circle.centre", None, "is required ([x, y], m)");
                };
                if centre.value.0.iter().any(|v| !v.is_finite()) {
                    return self.error(
                        "guidance.circle.centre",
                        centre.span.clone(),
                        format!("must be finite (got {:?})", centre.value.0),
                    );
                }
                let Some(_) = &c.radius else {
                    return self.error("guidance.circle.radius", None, "is required (m, > 0)");
                };
                let radius = self.positive("guidance.circle.radius", &c.radius, 0.0)?;
                PathShape::Circle {
                    centre: centre.value.0,
                    radius,
                    clockwise: c.clockwise.as_ref().is_some_and(|l| l.value),
                }
            }
        };
        let mut spec = GuidanceSpec::new(speed, path);
        spec.bandwidth = self.positive("guidance.bandwidth", &doc.bandwidth, spec.bandwidth)?;
        spec.lean_limit = self.positive("guidance.lean_limit", &doc.lean_limit, spec.lean_limit)?;
        spec.acceleration = self.positive(
            "guidance.acceleration",
            &doc.acceleration,
            spec.acceleration,
        )?;
        if let Some(l) = &doc.integral {
            spec.integral = l.value;
        }
        if let Err(e) = spec
            .config(s.robot.shell_radius, s.control_period)
            .validate()
        {
            let (key, leaf) = match e.field {
                "lean_limit" => ("guidance.lean_limit", &doc.lean_limit),
                _ => ("guidance.bandwidth", &doc.bandwidth),
            };
            let got = leaf
                .as_ref()
                .map_or(String::new(), |l| format!(" (got {})", l.value));
            let limit = if e.field == "lean_limit" {
                " (at most pi/4)"
            } else {
                ""
            };
            return self.error(key, span(leaf), format!("{}{limit}{got}", e.problem));
        }
        Ok(spec)
    }

    /// `step`, `control_period`, `output_period` and `duration` together;
    /// the error blames the key that is written (the other took its default).
    fn periods(&self, s: &Scenario, doc: &ScenarioDoc) -> Result<(), ScenarioError> {
        let (step, cp) = (span(&doc.step), span(&doc.control_period));
        if s.step > s.control_period {
            return self.error(
                "step",
                step.or(cp),
                format!(
                    "must not exceed control_period (got step = {} > control_period = {})",
                    shortest(s.step),
                    shortest(s.control_period)
                ),
            );
        }
        for (key, value, own) in [
            ("control_period", s.control_period, cp),
            ("output_period", s.output_period, span(&doc.output_period)),
        ] {
            if !whole_multiple(value, s.step) {
                return self.error(
                    key,
                    own.or(step.clone()),
                    format!(
                        "must be a whole multiple of step = {} (got {} = {} steps)",
                        shortest(s.step),
                        shortest(value),
                        (value / s.step * 1e6).round() / 1e6
                    ),
                );
            }
        }
        if s.step > s.duration {
            return self.error(
                "step",
                step.or(span(&doc.duration)),
                format!(
                    "must not exceed duration (got step = {} > duration = {})",
                    shortest(s.step),
                    shortest(s.duration)
                ),
            );
        }
        s.check_steps()
            .or_else(|message| self.error("duration", span(&doc.duration).or(step), message))
    }

    /// `[robot]` over `robot`.
    fn robot(&self, doc: &RobotDoc, robot: &mut RobotParams<f64>) -> Result<(), ScenarioError> {
        let leaves = [
            &doc.shell_mass,
            &doc.pendulum_mass,
            &doc.shell_radius,
            &doc.pendulum_length,
            &doc.gravity,
        ];
        self.body("robot", leaves, robot)
    }

    /// `[controller.model]` over the plant's robot.
    fn model(&self, doc: &ModelDoc, robot: &mut RobotParams<f64>) -> Result<(), ScenarioError> {
        let leaves = [
            &doc.shell_mass,
            &doc.pendulum_mass,
            &doc.shell_radius,
            &doc.pendulum_length,
            &doc.gravity,
        ];
        self.body("controller.model", leaves, robot)
    }

    /// The five keys of `[robot]` (in the order of `RobotParams`) under `table`.
    fn body(
        &self,
        table: &str,
        leaves: [&Option<Leaf<f64>>; 5],
        robot: &mut RobotParams<f64>,
    ) -> Result<(), ScenarioError> {
        let slots = [
            ("shell_mass", &mut robot.shell_mass),
            ("pendulum_mass", &mut robot.pendulum_mass),
            ("shell_radius", &mut robot.shell_radius),
            ("pendulum_length", &mut robot.pendulum_length),
            ("gravity", &mut robot.gravity),
        ];
        let mut spans = Vec::new();
        for ((field, slot), leaf) in slots.into_iter().zip(leaves) {
            if let Some(l) = leaf {
                *slot = l.value;
                spans.push((field, l.span.clone()));
            }
        }
        robot.validate().or_else(|e| {
            let value = match e.field {
                "shell_mass" => robot.shell_mass,
                "pendulum_mass" => robot.pendulum_mass,
                "shell_radius" => robot.shell_radius,
                "pendulum_length" => robot.pendulum_length,
                _ => robot.gravity,
            };
            let span = spans
                .iter()
                .find(|(f, _)| *f == e.field)
                .and_then(|(_, s)| s.clone());
            self.error(
                &format!("{table}.{}", e.field),
                span,
                format!("{} (got {})", e.problem, shortest(value)),
            )
        })
    }

    /// `[robot.inertia]` (shapes and signs checked as read).
    fn inertia(&self, doc: &InertiaDoc) -> Result<InertiaSpec, ScenarioError> {
        Ok(InertiaSpec {
            shell_inertia: doc.shell_inertia.as_ref().map(|l| l.value.0),
            shell_centre_of_mass: doc.shell_centre_of_mass.as_ref().map(|l| l.value.0),
            yoke_mass: match &doc.yoke_mass {
                Some(_) => {
                    Some(self.non_negative("robot.inertia.yoke_mass", &doc.yoke_mass, 0.0)?)
                }
                None => None,
            },
            yoke_inertia: doc.yoke_inertia.as_ref().map(|l| l.value.0),
            yoke_centre_of_mass: doc.yoke_centre_of_mass.as_ref().map(|l| l.value.0),
            pendulum_inertia: doc.pendulum_inertia.as_ref().map(|l| l.value.0),
            servo_pivot: doc.servo_pivot.as_ref().map(|l| l.value.0),
        })
    }

    /// `[plant]` over `spec`.
    fn plant(&self, doc: &PlantDoc, spec: &mut PlantSpec) -> Result<(), ScenarioError> {
        let kinds = PlantKind::ALL.map(|k| (k, k.name()));
        if let Some(k) = self.choose("plant.kind", &doc.kind, "value", &kinds)? {
            spec.kind = k;
        }
        let observe = Observe::ALL.map(|o| (o, o.name()));
        if let Some(o) = self.choose("plant.observe", &doc.observe, "value", &observe)? {
            spec.observe = o;
        }
        let coulomb = Spin::Coulomb {
            torque: Spin::DEFAULT_FRICTION,
            rate: 0.05,
        };
        let spins = [
            (Spin::Free, "free"),
            (Spin::None, "none"),
            (coulomb, "coulomb"),
        ];
        if let Some(sp) = self.choose("plant.spin", &doc.spin, "value", &spins)? {
            spec.contact.spin = sp;
        }
        if let Some(l) = &doc.spin_friction {
            let Spin::Coulomb { rate, .. } = spec.contact.spin else {
                return self.error(
                    "plant.spin_friction",
                    l.span.clone(),
                    "applies only with spin = \"coulomb\"",
                );
            };
            let torque = self.non_negative("plant.spin_friction", &doc.spin_friction, 0.0)?;
            spec.contact.spin = Spin::Coulomb { torque, rate };
        }
        let default_rate = match spec.contact.rolling_resistance {
            RollingResistance::Opposing { rate } => rate,
            RollingResistance::AlongShaft => 0.05,
        };
        let rate = self.positive(
            "plant.rolling_resistance_rate",
            &doc.rolling_resistance_rate,
            default_rate,
        )?;
        let forms = [(true, "opposing"), (false, "along-shaft")];
        let opposing = self
            .choose(
                "plant.rolling_resistance",
                &doc.rolling_resistance,
                "value",
                &forms,
            )?
            .unwrap_or(true);
        spec.contact.rolling_resistance = if opposing {
            RollingResistance::Opposing { rate }
        } else {
            RollingResistance::AlongShaft
        };
        spec.joint_friction = [
            self.non_negative(
                "plant.motor_friction",
                &doc.motor_friction,
                spec.joint_friction[0],
            )?,
            self.non_negative(
                "plant.servo_friction",
                &doc.servo_friction,
                spec.joint_friction[1],
            )?,
        ];
        Ok(())
    }

    fn pulse(&self, i: usize, p: &PulseDoc) -> Result<Pulse, ScenarioError> {
        let key = |k: &str| format!("disturbance.pulse[{i}].{k}");
        let channels = [
            (Channel::Balance, "balance"),
            (Channel::Velocity, "velocity"),
        ];
        let Some(channel) = self.choose(&key("channel"), &p.channel, "channel", &channels)? else {
            return self.error(&key("channel"), None, "is required (balance or velocity)");
        };
        let need = |k: &str, leaf: &Option<Leaf<f64>>| match leaf {
            Some(l) => self.finite(&key(k), l),
            None => self.error(&key(k), None, "is required"),
        };
        let start = need("start", &p.start)?;
        let duration = need("duration", &p.duration)?;
        let torque = need("torque", &p.torque)?;
        if start < 0.0 {
            return self.error(
                &key("start"),
                span(&p.start),
                format!("must not be negative (got {})", shortest(start)),
            );
        }
        if duration <= 0.0 {
            return self.error(
                &key("duration"),
                span(&p.duration),
                format!("must be positive (got {})", shortest(duration)),
            );
        }
        Ok(Pulse {
            channel,
            start,
            duration,
            torque,
        })
    }

    fn sensor(&self, doc: &SensorDoc) -> Result<SensorModel, ScenarioError> {
        let d = SensorModel::default();
        let k = |name: &str| format!("sensor.{name}");
        let dropout_probability =
            self.non_negative(&k("dropout_probability"), &doc.dropout_probability, 0.0)?;
        if dropout_probability > 1.0 {
            return self.error(
                &k("dropout_probability"),
                span(&doc.dropout_probability),
                format!(
                    "must be a probability in [0, 1] (got {})",
                    shortest(dropout_probability)
                ),
            );
        }
        let dropouts = [(Dropout::Hold, "hold"), (Dropout::Nan, "nan")];
        let dropout = self
            .choose(&k("dropout"), &doc.dropout, "dropout", &dropouts)?
            .unwrap_or(d.dropout);
        let bias = |name: &str, leaf: &Option<Leaf<f64>>| match leaf {
            Some(l) => self.finite(&k(name), l),
            None => Ok(0.0),
        };
        let delay = doc.delay.as_ref().map_or(0, |l| l.value);
        if delay > MAX_DELAY {
            return self.error(
                &k("delay"),
                span(&doc.delay),
                format!("must be at most {MAX_DELAY} samples (got {delay})"),
            );
        }
        Ok(SensorModel {
            seed: doc.seed.as_ref().map_or(d.seed, |l| l.value),
            angle_noise: self.non_negative(&k("angle_noise"), &doc.angle_noise, 0.0)?,
            rate_noise: self.non_negative(&k("rate_noise"), &doc.rate_noise, 0.0)?,
            angle_bias: bias("angle_bias", &doc.angle_bias)?,
            rate_bias: bias("rate_bias", &doc.rate_bias)?,
            angle_resolution: self.non_negative(
                &k("angle_resolution"),
                &doc.angle_resolution,
                0.0,
            )?,
            rate_resolution: self.non_negative(&k("rate_resolution"), &doc.rate_resolution, 0.0)?,
            dropout_probability,
            dropout,
            delay: delay as usize,
        })
    }

    /// `[hardware]`: the default parts with the table's keys on top, validated.
    fn hardware(&self, doc: &HardwareDoc) -> Result<HardwareParams<f64>, ScenarioError> {
        let mut h = HardwareParams::<f64>::default();
        let (m, s) = (&mut h.motor, &mut h.servo);
        let (no_motor, no_servo) = (MotorDoc::default(), ServoDoc::default());
        let motor = doc.motor.as_ref().unwrap_or(&no_motor);
        let servo = doc.servo.as_ref().unwrap_or(&no_servo);
        let keys = [
            (
                "hardware.battery_voltage",
                &doc.battery_voltage,
                &mut h.battery_voltage,
            ),
            ("hardware.cable_ratio", &doc.cable_ratio, &mut h.cable_ratio),
            (
                "hardware.motor.rated_voltage",
                &motor.rated_voltage,
                &mut m.rated_voltage,
            ),
            (
                "hardware.motor.stall_current",
                &motor.stall_current,
                &mut m.stall_current,
            ),
            (
                "hardware.motor.no_load_current",
                &motor.no_load_current,
                &mut m.no_load_current,
            ),
            (
                "hardware.motor.no_load_speed",
                &motor.no_load_speed,
                &mut m.no_load_speed,
            ),
            (
                "hardware.motor.stall_torque",
                &motor.stall_torque,
                &mut m.stall_torque,
            ),
            (
                "hardware.motor.gear_ratio",
                &motor.gear_ratio,
                &mut m.gear_ratio,
            ),
            (
                "hardware.motor.counts_per_revolution",
                &motor.counts_per_revolution,
                &mut m.counts_per_revolution,
            ),
            (
                "hardware.servo.stall_torque",
                &servo.stall_torque,
                &mut s.stall_torque,
            ),
            (
                "hardware.servo.no_load_speed",
                &servo.no_load_speed,
                &mut s.no_load_speed,
            ),
            (
                "hardware.servo.proportional_band",
                &servo.proportional_band,
                &mut s.proportional_band,
            ),
            ("hardware.servo.deadband", &servo.deadband, &mut s.deadband),
            ("hardware.servo.range", &servo.range, &mut s.range),
            (
                "hardware.servo.frame_period",
                &servo.frame_period,
                &mut s.frame_period,
            ),
        ];
        let mut written = Vec::new();
        for (key, leaf, slot) in keys {
            if let Some(l) = leaf {
                *slot = l.value;
                written.push((key, l.clone()));
            }
        }
        let blame = |keys: &[&'static str], message: String| {
            // The first of `keys` the file writes (the others took defaults).
            let (key, leaf) = keys
                .iter()
                .find_map(|k| {
                    written
                        .iter()
                        .find(|(w, _)| w == k)
                        .map(|(w, l)| (*w, Some(l)))
                })
                .unwrap_or((keys[0], None));
            let got = leaf.map_or(String::new(), |l| format!(" (got {})", shortest(l.value)));
            self.error(
                key,
                leaf.and_then(|l| l.span.clone()),
                format!("{message}{got}"),
            )
        };
        // Each figure inside its physical range (spherebot_core::hardware::LIMITS).
        for (key, leaf) in &written {
            let x = self.finite(key, leaf)?;
            if let Some(l) = Limits::of(key).filter(|l| !l.contains(x)) {
                return self.error(
                    key,
                    leaf.span.clone(),
                    format!("must be in {l}: {} (got {})", l.reason, shortest(x)),
                );
            }
        }
        if let Err(e) = h.validate() {
            let m = &h.motor;
            return match e.field {
                // The checks across keys, with the figures that disagree.
                "hardware.motor.no_load_current" if e.problem == Problem::OutOfRange => blame(
                    &["hardware.motor.no_load_current", "hardware.motor.stall_current"],
                    format!(
                        "the no-load current must be below the stall current (no_load_current = {} A, stall_current = {} A)",
                        shortest(m.no_load_current),
                        shortest(m.stall_current)
                    ),
                ),
                "hardware.motor.stall_torque" if e.problem == Problem::OutOfRange => {
                    let c = m.constants();
                    blame(
                        &[
                            "hardware.motor.stall_torque",
                            "hardware.motor.rated_voltage",
                            "hardware.motor.stall_current",
                            "hardware.motor.no_load_current",
                            "hardware.motor.no_load_speed",
                            "hardware.motor.gear_ratio",
                        ],
                        format!(
                            "is out of range, the motor figures disagree: a stall torque of {} N·m needs a gearbox efficiency of {} (it must be in (0, 1]); at most gear_ratio·Kt·stall_current = {} N·m with Kt = (rated_voltage − no_load_current·rated_voltage/stall_current)/(gear_ratio·no_load_speed)",
                            shortest(m.stall_torque),
                            shortest(c.efficiency),
                            shortest(c.gear_ratio * c.torque_constant * m.stall_current)
                        ),
                    )
                }
                "hardware.servo.deadband" if e.problem == Problem::OutOfRange => blame(
                    &["hardware.servo.deadband", "hardware.servo.range"],
                    format!(
                        "the dead band must be below the range (deadband = {} rad, range = {} rad): a servo deaf to every error it can be commanded to never moves",
                        shortest(h.servo.deadband),
                        shortest(h.servo.range)
                    ),
                ),
                field => {
                    let leaf = written.iter().find(|(k, _)| *k == field).map(|(_, l)| l);
                    let got = leaf.map_or(String::new(), |l| format!(" (got {})", shortest(l.value)));
                    self.error(
                        field,
                        leaf.and_then(|l| l.span.clone()),
                        format!("{}{got}", e.problem),
                    )
                }
            };
        }
        // Values the checks of the parts let through but no part has.
        if let Some((_, l)) = written
            .iter()
            .find(|(k, _)| *k == "hardware.motor.counts_per_revolution")
        {
            let n = l.value;
            if n.fract() != 0.0 || n < 1.0 {
                return self.error(
                    "hardware.motor.counts_per_revolution",
                    l.span.clone(),
                    format!(
                        "must be a whole number of encoder counts, at least 1 (got {})",
                        shortest(n)
                    ),
                );
            }
        }
        Ok(h)
    }

    /// `[estimation]`: `Some` when enabled.
    fn estimation(&self, doc: &EstimationDoc) -> Result<Option<EstimationSpec>, ScenarioError> {
        if !doc.enabled.as_ref().is_some_and(|l| l.value) {
            return Ok(None);
        }
        let mut e = EstimationSpec::default();
        let k = |name: &str| format!("estimation.{name}");
        e.attitude_time_constant = self.positive(
            &k("attitude_time_constant"),
            &doc.attitude_time_constant,
            e.attitude_time_constant,
        )?;
        for (name, leaf, slot) in [
            (
                "rate_time_constant",
                &doc.rate_time_constant,
                &mut e.rate_time_constant,
            ),
            (
                "servo_time_constant",
                &doc.servo_time_constant,
                &mut e.servo_time_constant,
            ),
            ("gyro_noise", &doc.gyro_noise, &mut e.imu.gyro_noise),
            ("accel_noise", &doc.accel_noise, &mut e.imu.accel_noise),
        ] {
            *slot = self.non_negative(&k(name), leaf, *slot)?;
        }
        if let Some(l) = &doc.gyro_bias {
            e.imu.gyro_bias = l.value.0;
        }
        if let Some(l) = &doc.accel_bias {
            e.imu.accel_bias = l.value.0;
        }
        if let Some(l) = &doc.seed {
            e.imu.seed = l.value;
        }
        Ok(Some(e))
    }

    /// `[controller]`, with the periods and robot of `s` resolved.
    fn controller(
        &self,
        doc: &ControllerDoc,
        s: &Scenario,
    ) -> Result<ControllerSpec, ScenarioError> {
        let mut spec = Scenario::section4().controller;
        let kinds = ControllerKind::ALL.map(|k| (k, k.name()));
        if let Some(k) = self.choose("controller.kind", &doc.kind, "controller", &kinds)? {
            spec.kind = k;
        }
        let presets = Preset::ALL.map(|p| (p, p.name()));
        if let Some(p) = self.choose("controller.gains", &doc.gains, "gain preset", &presets)? {
            spec.gains = p;
        }
        if let Some(overrides) = &doc.overrides {
            self.overrides(overrides, &mut spec)?;
        }
        if let Some(l) = &doc.torque_x {
            spec.open_loop[0] = l.value.0.clone();
        }
        if let Some(l) = &doc.torque_y {
            spec.open_loop[1] = l.value.0.clone();
        }
        if let Some(lqi) = &doc.lqi {
            if let Some(l) = &lqi.state_weights {
                if l.value.0.iter().any(|x| *x < 0.0) {
                    return self.error(
                        "controller.lqi.state_weights",
                        l.span.clone(),
                        "weights must be ≥ 0",
                    );
                }
                // ι only integrates e: unweighted, the integrator's mode is
                // unobservable in the cost and no gain closes it.
                if l.value.0[4] <= 0.0 {
                    return self.error(
                        "controller.lqi.state_weights",
                        l.span.clone(),
                        format!(
                            "the fifth weight, on the integral ι, must be positive (got [{}]): without it the LQI has no integral action and its Riccati equation no stabilising solution",
                            l.value.0.map(shortest).join(", ")
                        ),
                    );
                }
                for channel in &mut spec.lqi.weights {
                    channel.state = l.value.0;
                }
            }
            if let Some(l) = &lqi.torque_weight {
                let key = "controller.lqi.torque_weight";
                let r = self.finite(key, l)?;
                if r <= 0.0 {
                    return self.error(
                        key,
                        l.span.clone(),
                        format!("must be positive (got {})", shortest(r)),
                    );
                }
                for channel in &mut spec.lqi.weights {
                    channel.torque = r;
                }
            }
            if let Some(l) = &lqi.design_disturbance {
                spec.lqi.design_disturbance = l.value.0;
            }
        }
        if let Some(l) = &doc.computation_delay {
            let key = "controller.computation_delay";
            let d = self.finite(key, l)?;
            if d < 0.0 || d >= s.control_period || !(d == 0.0 || whole_multiple(d, s.step)) {
                return self.error(
                    key,
                    l.span.clone(),
                    format!(
                        "must be a whole multiple of step = {} in [0, control_period = {}) (got {})",
                        shortest(s.step),
                        shortest(s.control_period),
                        shortest(d)
                    ),
                );
            }
            spec.computation_delay = d;
        }
        if let Some(l) = &doc.delay_compensation {
            spec.delay_compensation = l.value;
        }
        if let Some(m) = &doc.model {
            let mut params = s.robot;
            self.model(m, &mut params)?;
            spec.model = Some(params);
        }
        Ok(spec)
    }

    /// `[controller.overrides]` on the preset, in name order.
    fn overrides(
        &self,
        overrides: &std::collections::BTreeMap<String, Leaf<GainValue>>,
        spec: &mut ControllerSpec,
    ) -> Result<(), ScenarioError> {
        let mut gains = GainSet::<f64>::preset(spec.gains);
        for (name, l) in overrides {
            let key = format!("controller.overrides.{name}");
            let fail = |msg: String| self.error(&key, l.span.clone(), msg);
            let Some(canonical) = GainSet::<f64>::canonical_name(name) else {
                return fail(format!(
                    "{name:?} is not a gain (gains: {})",
                    GAIN_NAMES.join(", ")
                ));
            };
            let flag = canonical == "anti_windup" || canonical == "two_component_ue";
            let value = match l.value {
                GainValue::Number(x) => x,
                // The flags may be written as booleans.
                GainValue::Flag(b) if flag => f64::from(u8::from(b)),
                GainValue::Flag(b) => return fail(format!("must be a number (got {b})")),
            };
            match gains.set(canonical, value) {
                Ok(()) => {}
                Err(GainError::BadValue(_)) if flag => {
                    return fail(format!("must be 0 or 1, or false or true (got {value})"));
                }
                Err(GainError::BadValue(e)) => {
                    return fail(format!("{} (got {})", e.problem, shortest(value)))
                }
                Err(GainError::UnknownName) => return fail(format!("{name:?} is not a gain")),
            }
            spec.overrides.push((canonical, value));
        }
        Ok(())
    }
}
