//! The scenario file as typed serde documents: one struct per table, every
//! key an `Option` (a key left out takes its default in `resolve`), unknown
//! keys refused (`deny_unknown_fields`). The same structs, filled in, are
//! written back by `Scenario::to_toml`.
//!
//! A leaf is a [`Leaf`]: its value, checked on its own as it is read (type,
//! shape, finiteness, with the message of [`FromToml`]), and its span in the
//! file, for the checks that need other keys or defaults.

use crate::disturbance::Schedule;
use serde::de::{self, Deserializer, IgnoredAny, MapAccess, SeqAccess, Visitor};
use serde::{Deserialize, Serialize, Serializer};
use std::collections::BTreeMap;
use std::marker::PhantomData;
use std::ops::Range;
use toml::{Spanned, Value};

/// A value and where it was written (`None` for a value made in code).
#[derive(Clone, Debug, PartialEq)]
pub(super) struct Leaf<T> {
    pub value: T,
    pub span: Option<Range<usize>>,
}

impl<T> From<T> for Leaf<T> {
    fn from(value: T) -> Self {
        Self { value, span: None }
    }
}

/// A leaf type read from one TOML value: `Err` is the problem, e.g. `must
/// be a number (got the string "long")`; serde adds the key and the span.
pub(super) trait FromToml: Sized {
    fn from_toml(value: Value) -> Result<Self, String>;
}

impl<'de, T: FromToml> Deserialize<'de> for Leaf<T> {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        let spanned = Spanned::<Value>::deserialize(d)?;
        let span = Some(spanned.span());
        let value = T::from_toml(spanned.into_inner()).map_err(de::Error::custom)?;
        Ok(Self { value, span })
    }
}

impl<T: Serialize> Serialize for Leaf<T> {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        self.value.serialize(s)
    }
}

/// A short description of a TOML value for messages.
pub(super) fn describe(v: &Value) -> String {
    match v {
        Value::String(s) => format!("the string {s:?}"),
        Value::Integer(i) => i.to_string(),
        Value::Float(x) => crate::error::shortest(*x),
        Value::Boolean(b) => b.to_string(),
        Value::Datetime(d) => format!("the date-time {d}"),
        Value::Array(_) => "an array".to_string(),
        Value::Table(_) => "a table".to_string(),
    }
}

fn number(v: &Value) -> Option<f64> {
    match v {
        Value::Float(x) => Some(*x),
        Value::Integer(i) => Some(*i as f64),
        _ => None,
    }
}

/// A number (an integer is taken as a float); finiteness and range are
/// checked where the key is known.
impl FromToml for f64 {
    fn from_toml(v: Value) -> Result<Self, String> {
        number(&v).ok_or_else(|| format!("must be a number (got {})", describe(&v)))
    }
}

impl FromToml for String {
    fn from_toml(v: Value) -> Result<Self, String> {
        match v {
            Value::String(s) => Ok(s),
            other => Err(format!("must be a string (got {})", describe(&other))),
        }
    }
}

impl FromToml for bool {
    fn from_toml(v: Value) -> Result<Self, String> {
        match v {
            Value::Boolean(b) => Ok(b),
            other => Err(format!("must be a boolean (got {})", describe(&other))),
        }
    }
}

/// A whole number ≥ 0 (seeds, delays).
impl FromToml for u64 {
    fn from_toml(v: Value) -> Result<Self, String> {
        match v {
            Value::Integer(i) if i >= 0 => Ok(i as u64),
            other => Err(format!(
                "must be a whole number ≥ 0 (got {})",
                describe(&other)
            )),
        }
    }
}

/// The unit of a schedule, for its messages.
pub(super) trait Unit {
    const SYMBOL: &'static str;
}

/// N·m.
#[derive(Clone, Debug, PartialEq)]
pub(super) struct NewtonMetres;
impl Unit for NewtonMetres {
    const SYMBOL: &'static str = "N·m";
}

/// rad.
#[derive(Clone, Debug, PartialEq)]
pub(super) struct Radians;
impl Unit for Radians {
    const SYMBOL: &'static str = "rad";
}

/// rad/s.
#[derive(Clone, Debug, PartialEq)]
pub(super) struct RadiansPerSecond;
impl Unit for RadiansPerSecond {
    const SYMBOL: &'static str = "rad/s";
}

/// `[[t, value], ...]` breakpoints in the unit `U`, written as breakpoints.
#[derive(Clone, Debug, PartialEq)]
pub(super) struct Breakpoints<U>(pub Schedule, PhantomData<U>);

impl<U> From<&Schedule> for Breakpoints<U> {
    fn from(s: &Schedule) -> Self {
        Self(s.clone(), PhantomData)
    }
}

impl<U: Unit> FromToml for Breakpoints<U> {
    fn from_toml(v: Value) -> Result<Self, String> {
        let Value::Array(items) = v else {
            return Err(format!(
                "must be an array of [t, {}] breakpoints, e.g. [[0.0, 0.5], [6.0, 1.5]] (got {})",
                U::SYMBOL,
                describe(&v)
            ));
        };
        let mut points = Vec::with_capacity(items.len());
        for (i, item) in items.iter().enumerate() {
            let pair = match item {
                Value::Array(p) if p.len() == 2 => p,
                other => {
                    return Err(format!(
                        "breakpoint {i} must be [t, value] (got {})",
                        describe(other)
                    ))
                }
            };
            let num = |x: &Value| {
                number(x).ok_or_else(|| {
                    format!("breakpoint {i} must hold two numbers (got {})", describe(x))
                })
            };
            points.push((num(&pair[0])?, num(&pair[1])?));
        }
        let schedule = Schedule::new(points).map_err(|e| e.to_string())?;
        Ok(Self(schedule, PhantomData))
    }
}

impl<U> Serialize for Breakpoints<U> {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        self.0.points().serialize(s)
    }
}

/// A number (a constant) or breakpoints in the unit `U`.
#[derive(Clone, Debug, PartialEq)]
pub(super) struct NumberOrBreakpoints<U>(pub Breakpoints<U>);

impl<U: Unit> FromToml for NumberOrBreakpoints<U> {
    fn from_toml(v: Value) -> Result<Self, String> {
        match v {
            Value::Float(x) if !x.is_finite() => Err(format!("must be finite (got {x})")),
            Value::Float(_) | Value::Integer(_) => {
                let x = number(&v).unwrap_or_default();
                Ok(Self((&Schedule::constant(x)).into()))
            }
            Value::Array(_) => Breakpoints::from_toml(v).map(Self),
            other => Err(format!(
                "must be a number or an array of [t, {}] breakpoints, e.g. [[0.0, 0.5], [8.0, 1.0]] (got {})",
                U::SYMBOL,
                describe(&other)
            )),
        }
    }
}

impl<U> Serialize for NumberOrBreakpoints<U> {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        self.0.serialize(s)
    }
}

/// Exactly `N` finite numbers.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(super) struct Numbers<const N: usize>(pub [f64; N]);

impl<const N: usize> Serialize for Numbers<N> {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        self.0.as_slice().serialize(s)
    }
}

impl<const N: usize> FromToml for Numbers<N> {
    fn from_toml(v: Value) -> Result<Self, String> {
        let bad = |got: String| format!("must be an array of {N} finite numbers (got {got})");
        let Value::Array(items) = &v else {
            return Err(bad(describe(&v)));
        };
        if items.len() != N {
            return Err(bad(format!("{} values", items.len())));
        }
        let mut out = [0.0; N];
        for (o, item) in out.iter_mut().zip(items) {
            *o = number(item)
                .filter(|x| x.is_finite())
                .ok_or_else(|| bad(describe(item)))?;
        }
        Ok(Self(out))
    }
}

/// `[balance, velocity]`: one finite positive number per channel (τx, τy).
/// An infinite limit (none) is written as the largest finite number, which
/// limits nothing.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(super) struct PerChannel(pub [f64; 2]);

impl FromToml for PerChannel {
    fn from_toml(v: Value) -> Result<Self, String> {
        let shape = |got: &Value| {
            format!(
                "must be [balance, velocity], two positive numbers in N·m or N·m/s (got {})",
                describe(got)
            )
        };
        let items = match &v {
            Value::Array(items) if items.len() == 2 => items,
            other => return Err(shape(other)),
        };
        let mut out = [0.0; 2];
        for (o, item) in out.iter_mut().zip(items) {
            *o = number(item).ok_or_else(|| shape(item))?;
            if !(o.is_finite() && *o > 0.0) {
                return Err(format!("must hold finite positive numbers (got {o})"));
            }
        }
        Ok(Self(out))
    }
}

impl Serialize for PerChannel {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        self.0
            .map(|v| if v.is_finite() { v } else { f64::MAX })
            .serialize(s)
    }
}

/// `[x, y, z]`, finite (an offset or a bias).
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub(super) struct Triple(pub [f64; 3]);

impl FromToml for Triple {
    fn from_toml(v: Value) -> Result<Self, String> {
        triple(v, "must be [x, y, z]").map(Self)
    }
}

/// Principal moments: a number (the same about every axis) or `[x, y, z]`,
/// finite and ≥ 0; written as three.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub(super) struct Moments(pub [f64; 3]);

impl FromToml for Moments {
    fn from_toml(v: Value) -> Result<Self, String> {
        let out = match number(&v) {
            Some(x) => [x; 3],
            None => triple(v, "must be a number or [x, y, z]")?,
        };
        if let Some(x) = out.iter().find(|x| !x.is_finite()) {
            return Err(format!("must be finite (got {x})"));
        }
        match out.iter().find(|x| **x < 0.0) {
            Some(x) => Err(format!("must not be negative (got {x})")),
            None => Ok(Self(out)),
        }
    }
}

fn triple(v: Value, shape: &str) -> Result<[f64; 3], String> {
    let items = match &v {
        Value::Array(items) if items.len() == 3 => items,
        other => return Err(format!("{shape} (got {})", describe(other))),
    };
    let mut out = [0.0; 3];
    for (o, item) in out.iter_mut().zip(items) {
        *o = number(item).ok_or_else(|| format!("{shape} (got {})", describe(item)))?;
    }
    match out.iter().find(|x| !x.is_finite()) {
        Some(x) => Err(format!("must be finite (got {x})")),
        None => Ok(out),
    }
}

/// A gain override: a number, or for the flags `false` / `true`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(super) enum GainValue {
    Number(f64),
    Flag(bool),
}

impl FromToml for GainValue {
    fn from_toml(v: Value) -> Result<Self, String> {
        match v {
            Value::Boolean(b) => Ok(Self::Flag(b)),
            other => f64::from_toml(other).map(Self::Number),
        }
    }
}

impl Serialize for GainValue {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        match *self {
            Self::Number(x) => s.serialize_f64(x),
            Self::Flag(b) => s.serialize_f64(f64::from(u8::from(b))),
        }
    }
}

// ---------------------------------------------------------------------------
// Tables. Sections go through `table` so that a section written as a value
// (`robot = 3`) is "must be a table" rather than serde's positional struct.
// ---------------------------------------------------------------------------

/// The whole file.
#[derive(Debug, Default, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub(super) struct ScenarioDoc {
    pub name: Option<Leaf<String>>,
    pub duration: Option<Leaf<f64>>,
    pub step: Option<Leaf<f64>>,
    pub control_period: Option<Leaf<f64>>,
    pub output_period: Option<Leaf<f64>>,
    #[serde(default, deserialize_with = "table")]
    pub robot: Option<RobotDoc>,
    #[serde(default, deserialize_with = "table")]
    pub initial: Option<InitialDoc>,
    #[serde(default, deserialize_with = "table")]
    pub reference: Option<ReferenceDoc>,
    #[serde(default, deserialize_with = "table")]
    pub disturbance: Option<DisturbanceDoc>,
    #[serde(default, deserialize_with = "table")]
    pub sensor: Option<SensorDoc>,
    #[serde(default, deserialize_with = "table")]
    pub actuator: Option<ActuatorDoc>,
    #[serde(default, deserialize_with = "table")]
    pub controller: Option<ControllerDoc>,
    #[serde(default, deserialize_with = "table")]
    pub hardware: Option<HardwareDoc>,
    #[serde(default, deserialize_with = "table")]
    pub estimation: Option<EstimationDoc>,
    #[serde(default, deserialize_with = "table")]
    pub plant: Option<PlantDoc>,
    #[serde(default, deserialize_with = "table")]
    pub startup: Option<StartupDoc>,
    pub guidance: Option<GuidanceDoc>,
    /// A sweep file's distributions: not part of one run, never written.
    #[serde(default, skip_serializing)]
    pub sweep: Option<IgnoredAny>,
}

/// `[robot]`.
#[derive(Debug, Default, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub(super) struct RobotDoc {
    pub shell_mass: Option<Leaf<f64>>,
    pub pendulum_mass: Option<Leaf<f64>>,
    pub shell_radius: Option<Leaf<f64>>,
    pub pendulum_length: Option<Leaf<f64>>,
    pub gravity: Option<Leaf<f64>>,
    #[serde(default, deserialize_with = "table")]
    pub inertia: Option<InertiaDoc>,
}

/// `[robot.inertia]`.
#[derive(Debug, Default, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub(super) struct InertiaDoc {
    pub shell_inertia: Option<Leaf<Moments>>,
    pub shell_centre_of_mass: Option<Leaf<Triple>>,
    pub yoke_mass: Option<Leaf<f64>>,
    pub yoke_inertia: Option<Leaf<Moments>>,
    pub yoke_centre_of_mass: Option<Leaf<Triple>>,
    pub pendulum_inertia: Option<Leaf<Moments>>,
    pub servo_pivot: Option<Leaf<Triple>>,
}

/// `[initial]`: x1..x8 at t = 0.
#[derive(Debug, Default, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub(super) struct InitialDoc {
    pub x1: Option<Leaf<f64>>,
    pub x2: Option<Leaf<f64>>,
    pub x3: Option<Leaf<f64>>,
    pub x4: Option<Leaf<f64>>,
    pub x5: Option<Leaf<f64>>,
    pub x6: Option<Leaf<f64>>,
    pub x7: Option<Leaf<f64>>,
    pub x8: Option<Leaf<f64>>,
    /// `true`: the switch-on pose (crate::rest) instead of x1..x8; never written.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub rest: Option<Leaf<bool>>,
}

impl InitialDoc {
    /// x1..x8 in order.
    pub fn keys(&self) -> [&Option<Leaf<f64>>; 8] {
        [
            &self.x1, &self.x2, &self.x3, &self.x4, &self.x5, &self.x6, &self.x7, &self.x8,
        ]
    }
}

/// `[reference]`.
#[derive(Debug, Default, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub(super) struct ReferenceDoc {
    pub velocity: Option<Leaf<NumberOrBreakpoints<RadiansPerSecond>>>,
    pub lean: Option<Leaf<NumberOrBreakpoints<Radians>>>,
}

/// `[guidance]`: path following (replaces `[reference]`).
#[derive(Debug, Default, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub(super) struct GuidanceDoc {
    /// m/s along the path.
    pub speed: Option<Leaf<f64>>,
    /// `[[x, y], ...]`, m.
    pub path: Option<Leaf<Points>>,
    #[serde(default, deserialize_with = "table")]
    pub circle: Option<CircleDoc>,
    /// rad/s.
    pub bandwidth: Option<Leaf<f64>>,
    /// rad.
    pub lean_limit: Option<Leaf<f64>>,
    /// m/s².
    pub acceleration: Option<Leaf<f64>>,
    /// The cross-track integral on.
    pub integral: Option<Leaf<bool>>,
}

/// `[guidance.circle]` (or `circle = { ... }`).
#[derive(Debug, Default, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub(super) struct CircleDoc {
    pub centre: Option<Leaf<Pair>>,
    pub radius: Option<Leaf<f64>>,
    pub clockwise: Option<Leaf<bool>>,
}

/// `[x, y]` numbers (finiteness checked with the path, by point).
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub(super) struct Pair(pub [f64; 2]);

impl FromToml for Pair {
    fn from_toml(v: Value) -> Result<Self, String> {
        pair(&v).map(Self)
    }
}

fn pair(v: &Value) -> Result<[f64; 2], String> {
    let shape = "must be [x, y]";
    let items = match v {
        Value::Array(items) if items.len() == 2 => items,
        other => return Err(format!("{shape} (got {})", describe(other))),
    };
    let mut out = [0.0; 2];
    for (o, item) in out.iter_mut().zip(items) {
        *o = number(item).ok_or_else(|| format!("{shape} (got {})", describe(item)))?;
    }
    Ok(out)
}

/// `[[x, y], ...]`.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub(super) struct Points(pub Vec<[f64; 2]>);

impl FromToml for Points {
    fn from_toml(v: Value) -> Result<Self, String> {
        match &v {
            Value::Array(items) => items
                .iter()
                .enumerate()
                .map(|(i, item)| pair(item).map_err(|e| format!("point {i} {e}")))
                .collect::<Result<Vec<_>, _>>()
                .map(Self),
            other => Err(format!(
                "must be a list of points [[x, y], ...] (got {})",
                describe(other)
            )),
        }
    }
}

/// `[disturbance]`.
#[derive(Debug, Default, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub(super) struct DisturbanceDoc {
    pub eccentric_torque: Option<Leaf<Breakpoints<NewtonMetres>>>,
    pub rolling_friction: Option<Leaf<Breakpoints<NewtonMetres>>>,
    /// On the decoupled plant: Ξy opposes the rolling (regularised Coulomb).
    pub rolling_friction_opposes: Option<Leaf<bool>>,
    pub pulse: Option<Vec<PulseDoc>>,
}

/// `[[disturbance.pulse]]`.
#[derive(Debug, Default, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub(super) struct PulseDoc {
    pub channel: Option<Leaf<String>>,
    pub start: Option<Leaf<f64>>,
    pub duration: Option<Leaf<f64>>,
    pub torque: Option<Leaf<f64>>,
}

/// `[sensor]`.
#[derive(Debug, Default, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub(super) struct SensorDoc {
    pub seed: Option<Leaf<u64>>,
    pub angle_noise: Option<Leaf<f64>>,
    pub rate_noise: Option<Leaf<f64>>,
    pub angle_bias: Option<Leaf<f64>>,
    pub rate_bias: Option<Leaf<f64>>,
    pub angle_resolution: Option<Leaf<f64>>,
    pub rate_resolution: Option<Leaf<f64>>,
    pub dropout_probability: Option<Leaf<f64>>,
    pub dropout: Option<Leaf<String>>,
    pub delay: Option<Leaf<u64>>,
}

/// `[actuator]`.
#[derive(Debug, Default, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub(super) struct ActuatorDoc {
    pub torque_limit: Option<Leaf<PerChannel>>,
    pub rate_limit: Option<Leaf<PerChannel>>,
}

/// `[controller]`.
#[derive(Debug, Default, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub(super) struct ControllerDoc {
    pub kind: Option<Leaf<String>>,
    pub gains: Option<Leaf<String>>,
    pub computation_delay: Option<Leaf<f64>>,
    /// `true`: the controller computes from the state predicted over the delay.
    pub delay_compensation: Option<Leaf<bool>>,
    pub torque_x: Option<Leaf<Breakpoints<NewtonMetres>>>,
    pub torque_y: Option<Leaf<Breakpoints<NewtonMetres>>>,
    /// `[controller.overrides]`: gain name = value (applied in name order).
    #[serde(default, deserialize_with = "gain_table")]
    pub overrides: Option<BTreeMap<String, Leaf<GainValue>>>,
    #[serde(default, deserialize_with = "table")]
    pub model: Option<ModelDoc>,
    #[serde(default, deserialize_with = "table")]
    pub lqi: Option<LqiDoc>,
}

/// `[controller.model]`: the keys of `[robot]` without its inertia.
#[derive(Debug, Default, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub(super) struct ModelDoc {
    pub shell_mass: Option<Leaf<f64>>,
    pub pendulum_mass: Option<Leaf<f64>>,
    pub shell_radius: Option<Leaf<f64>>,
    pub pendulum_length: Option<Leaf<f64>>,
    pub gravity: Option<Leaf<f64>>,
}

/// `[controller.lqi]`.
#[derive(Debug, Default, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub(super) struct LqiDoc {
    pub state_weights: Option<Leaf<Numbers<5>>>,
    pub torque_weight: Option<Leaf<f64>>,
    pub design_disturbance: Option<Leaf<Numbers<2>>>,
}

/// `[plant]`.
#[derive(Debug, Default, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub(super) struct PlantDoc {
    pub kind: Option<Leaf<String>>,
    pub observe: Option<Leaf<String>>,
    pub spin: Option<Leaf<String>>,
    /// N·m, with `spin = "coulomb"`.
    pub spin_friction: Option<Leaf<f64>>,
    pub rolling_resistance: Option<Leaf<String>>,
    pub rolling_resistance_rate: Option<Leaf<f64>>,
    pub motor_friction: Option<Leaf<f64>>,
    pub servo_friction: Option<Leaf<f64>>,
}

/// `[hardware]`: overrides of the default parts (spherebot_core::hardware).
#[derive(Debug, Default, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub(super) struct HardwareDoc {
    /// The motor's supply, V.
    pub battery_voltage: Option<Leaf<f64>>,
    /// Horn turns per pendulum turn.
    pub cable_ratio: Option<Leaf<f64>>,
    #[serde(default, deserialize_with = "table")]
    pub motor: Option<MotorDoc>,
    #[serde(default, deserialize_with = "table")]
    pub servo: Option<ServoDoc>,
}

/// `[hardware.motor]`: the gear motor's datasheet figures.
#[derive(Debug, Default, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub(super) struct MotorDoc {
    /// V.
    pub rated_voltage: Option<Leaf<f64>>,
    /// A.
    pub stall_current: Option<Leaf<f64>>,
    /// A.
    pub no_load_current: Option<Leaf<f64>>,
    /// Output rad/s.
    pub no_load_speed: Option<Leaf<f64>>,
    /// Output N·m.
    pub stall_torque: Option<Leaf<f64>>,
    /// N.
    pub gear_ratio: Option<Leaf<f64>>,
    /// Counts per output revolution.
    pub counts_per_revolution: Option<Leaf<f64>>,
}

/// `[hardware.servo]`: the servo's figures.
#[derive(Debug, Default, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub(super) struct ServoDoc {
    /// N·m.
    pub stall_torque: Option<Leaf<f64>>,
    /// rad/s.
    pub no_load_speed: Option<Leaf<f64>>,
    /// rad.
    pub proportional_band: Option<Leaf<f64>>,
    /// rad.
    pub deadband: Option<Leaf<f64>>,
    /// rad.
    pub range: Option<Leaf<f64>>,
    /// s, in [0.001, 0.05] (spherebot_core::hardware::LIMITS): the servo
    /// reads one position per PWM frame.
    pub frame_period: Option<Leaf<f64>>,
}

/// `[startup]`: the switch-on sequence (spherebot_core::startup).
#[derive(Debug, Default, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub(super) struct StartupDoc {
    /// rad/s.
    pub lean_rate: Option<Leaf<f64>>,
    /// rad/s².
    pub acceleration: Option<Leaf<f64>>,
}

/// `[estimation]`.
#[derive(Debug, Default, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub(super) struct EstimationDoc {
    /// `true`: the controller sees the estimate (default false).
    pub enabled: Option<Leaf<bool>>,
    /// s.
    pub attitude_time_constant: Option<Leaf<f64>>,
    /// s.
    pub rate_time_constant: Option<Leaf<f64>>,
    /// s.
    pub servo_time_constant: Option<Leaf<f64>>,
    /// The IMU noise's seed.
    pub seed: Option<Leaf<u64>>,
    /// rad/s.
    pub gyro_noise: Option<Leaf<f64>>,
    /// m/s².
    pub accel_noise: Option<Leaf<f64>>,
    /// rad/s, box axes.
    pub gyro_bias: Option<Leaf<Triple>>,
    /// m/s², box axes.
    pub accel_bias: Option<Leaf<Triple>>,
}

/// The keys of the table at the dotted `path` (array indices left out), for
/// the unknown-key message: serde's own lists them only in its text.
pub(super) fn keys_of_table(path: &str) -> Option<&'static [&'static str]> {
    Some(match path {
        "" => keys::<ScenarioDoc>(),
        "robot" => keys::<RobotDoc>(),
        "robot.inertia" => keys::<InertiaDoc>(),
        "initial" => keys::<InitialDoc>(),
        "reference" => keys::<ReferenceDoc>(),
        "disturbance" => keys::<DisturbanceDoc>(),
        "disturbance.pulse" => keys::<PulseDoc>(),
        "sensor" => keys::<SensorDoc>(),
        "actuator" => keys::<ActuatorDoc>(),
        "controller" => keys::<ControllerDoc>(),
        "controller.model" => keys::<ModelDoc>(),
        "controller.lqi" => keys::<LqiDoc>(),
        "plant" => keys::<PlantDoc>(),
        "hardware" => keys::<HardwareDoc>(),
        "hardware.motor" => keys::<MotorDoc>(),
        "hardware.servo" => keys::<ServoDoc>(),
        "estimation" => keys::<EstimationDoc>(),
        "startup" => keys::<StartupDoc>(),
        "guidance" => keys::<GuidanceDoc>(),
        "guidance.circle" => keys::<CircleDoc>(),
        _ => return None,
    })
}

/// The field names a derived struct asks its deserializer for.
fn keys<'de, T: Deserialize<'de>>() -> &'static [&'static str] {
    struct Probe<'a>(&'a mut &'static [&'static str]);
    #[derive(Debug)]
    struct Stop;
    impl std::fmt::Display for Stop {
        fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
            f.write_str("probe")
        }
    }
    impl std::error::Error for Stop {}
    impl de::Error for Stop {
        fn custom<M: std::fmt::Display>(_: M) -> Self {
            Stop
        }
    }
    impl<'de> Deserializer<'de> for Probe<'_> {
        type Error = Stop;
        fn deserialize_any<V: Visitor<'de>>(self, _: V) -> Result<V::Value, Stop> {
            Err(Stop)
        }
        fn deserialize_struct<V: Visitor<'de>>(
            self,
            _: &'static str,
            fields: &'static [&'static str],
            _: V,
        ) -> Result<V::Value, Stop> {
            *self.0 = fields;
            Err(Stop)
        }
        serde::forward_to_deserialize_any! {
            bool i8 i16 i32 i64 i128 u8 u16 u32 u64 u128 f32 f64 char str string
            bytes byte_buf option unit unit_struct newtype_struct seq tuple
            tuple_struct map enum identifier ignored_any
        }
    }
    let mut fields: &'static [&'static str] = &[];
    let _ = T::deserialize(Probe(&mut fields));
    fields
}

/// A section: a table, else "must be a table (got …)".
fn table<'de, D: Deserializer<'de>, T: Deserialize<'de>>(d: D) -> Result<Option<T>, D::Error> {
    d.deserialize_any(TableOnly("must be a table", PhantomData))
        .map(Some)
}

/// `[controller.overrides]`.
fn gain_table<'de, D: Deserializer<'de>>(
    d: D,
) -> Result<Option<BTreeMap<String, Leaf<GainValue>>>, D::Error> {
    d.deserialize_any(TableOnly("must be a table of gain = value", PhantomData))
        .map(Some)
}

/// Deserializes `T` from a table; any other value is an error `shape (got …)`.
struct TableOnly<T>(&'static str, PhantomData<T>);

impl<T> TableOnly<T> {
    fn refuse<E: de::Error>(&self, got: impl std::fmt::Display) -> Result<T, E> {
        Err(E::custom(format!("{} (got {got})", self.0)))
    }
}

impl<'de, T: Deserialize<'de>> Visitor<'de> for TableOnly<T> {
    type Value = T;
    fn expecting(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str("a table")
    }
    fn visit_map<A: MapAccess<'de>>(self, map: A) -> Result<T, A::Error> {
        T::deserialize(de::value::MapAccessDeserializer::new(map))
    }
    fn visit_seq<A: SeqAccess<'de>>(self, _: A) -> Result<T, A::Error> {
        self.refuse("an array")
    }
    fn visit_bool<E: de::Error>(self, v: bool) -> Result<T, E> {
        self.refuse(v)
    }
    fn visit_i64<E: de::Error>(self, v: i64) -> Result<T, E> {
        self.refuse(v)
    }
    fn visit_u64<E: de::Error>(self, v: u64) -> Result<T, E> {
        self.refuse(v)
    }
    fn visit_f64<E: de::Error>(self, v: f64) -> Result<T, E> {
        self.refuse(v)
    }
    fn visit_str<E: de::Error>(self, v: &str) -> Result<T, E> {
        self.refuse(format!("the string {v:?}"))
    }
}

#[cfg(test)]
mod tests {
    use super::keys_of_table;
    use crate::scenario::Scenario;
    use toml::Value;

    /// Every table and key that `Scenario::to_toml` writes for a scenario
    /// with every table is one `keys_of_table` knows: the unknown-key
    /// message cannot miss a table or list a key that is not there.
    #[test]
    fn the_key_lists_are_the_written_tables() {
        let full = Scenario::from_toml_str(
            "[actuator]\ntorque_limit = [1, 1]\n\
             [[disturbance.pulse]]\nchannel = \"balance\"\nstart = 1\nduration = 1\ntorque = 1\n\
             [controller.overrides]\nk2 = 1\n[controller.model]\nshell_mass = 3\n\
             [robot.inertia]\nyoke_mass = 0.1\n[hardware]\n[estimation]\nenabled = true\n",
        )
        .unwrap();
        let doc: toml::Table = toml::from_str(&full.to_toml()).unwrap();
        fn walk(path: &str, table: &toml::Table, seen: &mut usize) {
            if path == "controller.overrides" {
                return;
            }
            let keys = keys_of_table(path).unwrap_or_else(|| panic!("no keys for [{path}]"));
            *seen += 1;
            for (k, v) in table {
                assert!(keys.contains(&k.as_str()), "[{path}] lists no {k}");
                let sub = if path.is_empty() {
                    k.clone()
                } else {
                    format!("{path}.{k}")
                };
                match v {
                    Value::Table(t) => walk(&sub, t, seen),
                    Value::Array(a) => {
                        for t in a.iter().filter_map(Value::as_table) {
                            walk(&sub, t, seen);
                        }
                    }
                    _ => {}
                }
            }
        }
        let mut seen = 0;
        walk("", &doc, &mut seen);
        // Every table of the format but [controller.overrides].
        assert_eq!(seen, 17);
    }
}
