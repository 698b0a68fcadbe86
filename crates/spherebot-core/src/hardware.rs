//! The robot's parts as numbers: the drive motor, the servo, the cable, the
//! battery. A default set of common parts, each figure with its source
//! (datasheet) or marked as an assumption; docs/HARDWARE.md lists them.

use crate::params::{require_non_negative, require_positive, ParamError, Problem};
use crate::real::Real;

/// The physical range of one `[hardware]` figure, and the reason for it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Limits {
    /// The scenario key, e.g. `hardware.servo.range`.
    pub key: &'static str,
    /// The lowest value, allowed itself when `low_allowed`.
    pub low: f64,
    /// Whether `low` itself is in the range.
    pub low_allowed: bool,
    /// The highest value, always allowed.
    pub high: f64,
    /// The unit of `low` and `high` ("" for a ratio or a count).
    pub unit: &'static str,
    /// Where the range comes from (a part class, a standard, a number format).
    pub reason: &'static str,
}

impl Limits {
    /// Whether `value` lies in the range (NaN does not).
    pub fn contains(&self, value: f64) -> bool {
        let above = if self.low_allowed {
            value >= self.low
        } else {
            value > self.low
        };
        above && value <= self.high
    }

    /// The limits of `key`, if it is a `[hardware]` figure.
    pub fn of(key: &str) -> Option<&'static Limits> {
        LIMITS.iter().find(|l| l.key == key)
    }
}

/// `[1, 60] V`, `(0, π] rad`, `[0.001, π/2] rad`: the interval as docs/HARDWARE.md writes it.
impl core::fmt::Display for Limits {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        let bound = |f: &mut core::fmt::Formatter<'_>, x: f64| {
            if x == core::f64::consts::PI {
                f.write_str("π")
            } else if x == core::f64::consts::FRAC_PI_2 {
                f.write_str("π/2")
            } else {
                write!(f, "{x}")
            }
        };
        f.write_str(if self.low_allowed { "[" } else { "(" })?;
        bound(f, self.low)?;
        f.write_str(", ")?;
        bound(f, self.high)?;
        f.write_str("]")?;
        if !self.unit.is_empty() {
            write!(f, " {}", self.unit)?;
        }
        Ok(())
    }
}

/// Every `[hardware]` figure's physical range: values outside describe no
/// part of the class (a brushed DC gear motor, a hobby position servo, a
/// cable over two pulleys, a hobby battery). The defaults sit inside.
pub const LIMITS: [Limits; 15] = [
    Limits {
        key: "hardware.battery_voltage",
        low: 1.0,
        low_allowed: true,
        high: 60.0,
        unit: "V",
        reason: "from one cell (1.2 V NiMH) to 60 V d.c., the touch-safe limit of SELV (IEC 60950-1) and ES1 (IEC 62368-1)",
    },
    Limits {
        key: "hardware.cable_ratio",
        low: 0.05,
        low_allowed: true,
        high: 20.0,
        unit: "",
        reason: "pulley over horn radius, up to 20:1 either way (a 5 mm horn and a 100 mm pulley inside the shell)",
    },
    Limits {
        key: "hardware.motor.rated_voltage",
        low: 1.0,
        low_allowed: true,
        high: 60.0,
        unit: "V",
        reason: "the battery's range: a motor is rated for a supply it can be given",
    },
    Limits {
        key: "hardware.motor.stall_current",
        low: 0.01,
        low_allowed: true,
        high: 100.0,
        unit: "A",
        reason: "from a coreless micro motor's tens of mA to a 540-size brushed motor's ~70 A stall; no hobby H-bridge drives more (the BTS7960 is rated 43 A)",
    },
    Limits {
        key: "hardware.motor.no_load_current",
        low: 0.0,
        low_allowed: true,
        high: 100.0,
        unit: "A",
        reason: "the stall current's bound; it must also be below the stall current",
    },
    Limits {
        key: "hardware.motor.no_load_speed",
        low: 0.01,
        low_allowed: true,
        high: 5000.0,
        unit: "rad/s",
        reason: "at the gearbox's output: 0.1 rpm to 48 000 rpm, past both a 1 000:1 micro gearmotor and a brushed motor's free run without a gearbox",
    },
    Limits {
        key: "hardware.motor.stall_torque",
        low: 0.001,
        low_allowed: true,
        high: 100.0,
        unit: "N·m",
        reason: "at the gearbox's output: from a micro gearmotor's 0.01 kg·cm to 1 000 kg·cm, 14 times the 7.4 N·m pendulum moment of the paper's 11 kg robot",
    },
    Limits {
        key: "hardware.motor.gear_ratio",
        low: 1.0,
        low_allowed: true,
        high: 10000.0,
        unit: "",
        reason: "1 is direct drive (a speed-up gear drives no pendulum); 10 000:1 is ten times the slowest catalogue micro gearmotors (Pololu, 1 000:1)",
    },
    Limits {
        key: "hardware.motor.counts_per_revolution",
        low: 1.0,
        low_allowed: true,
        high: 16_777_216.0,
        unit: "",
        reason: "a whole number of counts, at most 2^24, the largest whole number the firmware's f32 holds exactly",
    },
    Limits {
        key: "hardware.servo.stall_torque",
        low: 0.01,
        low_allowed: true,
        high: 20.0,
        unit: "N·m",
        reason: "from a 2 g micro servo's 0.1 kgf·cm to 200 kgf·cm, past the largest hobby servos",
    },
    Limits {
        key: "hardware.servo.no_load_speed",
        low: 0.1,
        low_allowed: true,
        high: 100.0,
        unit: "rad/s",
        reason: "60° in 10 s to 60° in 0.01 s, past the slowest and the fastest (0.04 s/60°) position servos listed",
    },
    Limits {
        key: "hardware.servo.proportional_band",
        low: 0.001,
        low_allowed: true,
        high: core::f64::consts::FRAC_PI_2,
        unit: "rad",
        reason: "1 mrad is finer than the 1 µs pulse step resolves (1.6 mrad at 636.6 µs/rad); a loop first at full drive a quarter turn away holds no position",
    },
    Limits {
        key: "hardware.servo.deadband",
        low: 0.0,
        low_allowed: true,
        high: core::f64::consts::PI,
        unit: "rad",
        reason: "and below the range: a servo deaf to every error it can be commanded to never moves",
    },
    Limits {
        key: "hardware.servo.range",
        low: 0.0,
        low_allowed: false,
        high: core::f64::consts::PI,
        unit: "rad",
        reason: "|angle| of the horn: beyond ±π (a 360° servo) it is back where it started",
    },
    Limits {
        key: "hardware.servo.frame_period",
        low: 0.001,
        low_allowed: true,
        high: 0.05,
        unit: "s",
        reason: "the PWM frame: from 1 ms, faster than the fastest servos take (560 Hz), to 50 ms, 2.5 times the 20 ms (50 Hz) hobby servos are specified for",
    },
];

/// Checks that `value` is finite and inside the [`LIMITS`] of `key`.
fn require_within<F: Real>(key: &'static str, value: F) -> Result<(), ParamError> {
    // Compared in F, so that an f32 figure written as the bound is inside.
    let outside = |l: &Limits| {
        let above = if l.low_allowed {
            value >= F::of(l.low)
        } else {
            value > F::of(l.low)
        };
        !(above && value <= F::of(l.high))
    };
    let problem = if !value.is_finite() {
        Problem::NotFinite
    } else if Limits::of(key).is_some_and(outside) {
        Problem::OutOfRange
    } else {
        return Ok(());
    };
    Err(ParamError {
        field: key,
        problem,
    })
}

/// A brushed DC gear motor, from its datasheet figures at `rated_voltage`.
///
/// The model (docs/HARDWARE.md): winding resistance R = V/I_stall, back-EMF
/// constant Ke = (V − I₀R)/(N ω₀) and torque constant Kt = Ke (the SI
/// identity), Coulomb friction Kt·I₀ at the motor shaft, and the gearbox's
/// efficiency η = τ_stall/(N Kt I_stall), so that the model's stall torque
/// and no-load speed are the datasheet's. The winding's inductance is
/// neglected: L/R ≈ 0.5 ms for a motor of this size, well below a 10 ms
/// control period and far above a 7.8 kHz PWM period, so the current is
/// the average voltage's.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct GearMotor<F> {
    /// V at which the figures below hold, V.
    pub rated_voltage: F,
    /// Stall current at the rated voltage, A.
    pub stall_current: F,
    /// Free-run current at the rated voltage, A.
    pub no_load_current: F,
    /// No-load speed of the gearbox's output at the rated voltage, rad/s.
    pub no_load_speed: F,
    /// Stall torque at the gearbox's output at the rated voltage, N·m.
    pub stall_torque: F,
    /// Gear ratio N (motor turns per output turn).
    pub gear_ratio: F,
    /// Encoder counts per output revolution (all four quadrature edges).
    pub counts_per_revolution: F,
}

/// The constants of the motor model derived from [`GearMotor`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MotorConstants<F> {
    /// R, Ω.
    pub resistance: F,
    /// Ke = Kt, V·s/rad = N·m/A, at the motor shaft.
    pub torque_constant: F,
    /// Coulomb friction at the motor shaft, N·m.
    pub friction: F,
    /// η of the gearbox.
    pub efficiency: F,
    /// N.
    pub gear_ratio: F,
    /// Motor-shaft speed over which the friction goes from −f to +f, rad/s
    /// (1 % of the no-load speed: a smoothed Coulomb friction, an assumption).
    pub friction_band: F,
}

impl<F: Real> MotorConstants<F> {
    /// The friction torque at motor-shaft speed `speed`, N·m: f·clamp(ω/band, −1, 1).
    #[inline]
    pub fn friction_at(&self, speed: F) -> F {
        self.friction * (speed / self.friction_band).max(-F::one()).min(F::one())
    }
}

impl<F: Real> GearMotor<F> {
    /// A 12 V, 37 mm gear motor with a 70:1 gearbox and a 64-count Hall
    /// encoder, the class of the JGB37-520 and Pololu 37D: Pololu's table for
    /// its 37D 12 V motors (item 4754): 150 rpm no-load, 27 kg·cm
    /// extrapolated stall torque at 70:1; 5.5 A stall, 0.15 A free-run for the
    /// motor; 64 counts per motor revolution (4 480 per output revolution).
    pub fn gear_motor_37d_70() -> Self {
        Self {
            rated_voltage: F::of(12.0),
            stall_current: F::of(5.5),
            no_load_current: F::of(0.15),
            no_load_speed: F::of(150.0 * core::f64::consts::TAU / 60.0),
            stall_torque: F::of(27.0 * 0.0980665),
            gear_ratio: F::of(70.0),
            counts_per_revolution: F::of(64.0 * 70.0),
        }
    }

    /// R, Kt = Ke, friction and efficiency from the datasheet figures.
    pub fn constants(&self) -> MotorConstants<F> {
        let resistance = self.rated_voltage / self.stall_current;
        let torque_constant = (self.rated_voltage - self.no_load_current * resistance)
            / (self.gear_ratio * self.no_load_speed);
        MotorConstants {
            resistance,
            torque_constant,
            friction: torque_constant * self.no_load_current,
            efficiency: self.stall_torque
                / (self.gear_ratio * torque_constant * self.stall_current),
            gear_ratio: self.gear_ratio,
            friction_band: F::of(0.01) * self.gear_ratio * self.no_load_speed,
        }
    }

    /// Rejects non-finite, non-positive or inconsistent figures, and
    /// figures outside their [`LIMITS`].
    pub fn validate(&self) -> Result<(), ParamError> {
        require_positive("hardware.motor.rated_voltage", self.rated_voltage)?;
        require_positive("hardware.motor.stall_current", self.stall_current)?;
        require_non_negative("hardware.motor.no_load_current", self.no_load_current)?;
        require_positive("hardware.motor.no_load_speed", self.no_load_speed)?;
        require_positive("hardware.motor.stall_torque", self.stall_torque)?;
        require_positive("hardware.motor.gear_ratio", self.gear_ratio)?;
        require_positive(
            "hardware.motor.counts_per_revolution",
            self.counts_per_revolution,
        )?;
        for (key, value) in [
            ("hardware.motor.rated_voltage", self.rated_voltage),
            ("hardware.motor.stall_current", self.stall_current),
            ("hardware.motor.no_load_current", self.no_load_current),
            ("hardware.motor.no_load_speed", self.no_load_speed),
            ("hardware.motor.stall_torque", self.stall_torque),
            ("hardware.motor.gear_ratio", self.gear_ratio),
            (
                "hardware.motor.counts_per_revolution",
                self.counts_per_revolution,
            ),
        ] {
            require_within(key, value)?;
        }
        if self.no_load_current >= self.stall_current {
            return Err(ParamError {
                field: "hardware.motor.no_load_current",
                problem: Problem::OutOfRange,
            });
        }
        let e = self.constants().efficiency;
        if e > F::one() {
            // The stall torque exceeds what the current can make: the figures disagree.
            return Err(ParamError {
                field: "hardware.motor.stall_torque",
                problem: Problem::OutOfRange,
            });
        }
        Ok(())
    }
}

/// A position-controlled hobby servo, from its datasheet figures at its supply voltage.
///
/// The model (docs/HARDWARE.md): the servo's own loop drives its motor with
/// u = clamp((e ∓ deadband)/band, −1, 1) of the position error e, and the
/// motor gives τ = τ_stall·(u − ω/ω₀) (the torque–speed line at drive u):
/// full torque at stall, no torque at the no-load speed, the speed limit
/// and the torque limit in one line. The rotor's inertia is neglected.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct HobbyServo<F> {
    /// Stall torque at the supply voltage, N·m.
    pub stall_torque: F,
    /// No-load speed at the supply voltage, rad/s.
    pub no_load_speed: F,
    /// Position error at which the internal loop drives at full power, rad (an assumption).
    pub proportional_band: F,
    /// Position error the servo ignores, rad.
    pub deadband: F,
    /// |angle| the servo can be commanded to, rad.
    pub range: F,
    /// Pulse width at the centre (angle 0), µs.
    pub centre_pulse: F,
    /// Pulse width per radian, µs/rad (positive: longer pulse, larger angle).
    pub pulse_per_radian: F,
    /// The PWM frame, s: the servo reads a new position once per frame
    /// (20 ms, the 50 Hz of hobby servos and of the firmware's Timer1).
    pub frame_period: F,
}

impl<F: Real> HobbyServo<F> {
    /// A TowerPro MG996R at 6 V. Datasheet: 11 kgf·cm stall, 0.14 s/60°
    /// no-load, 5 µs dead band. Assumptions: the 500–2 500 µs pulse range
    /// moves it ±90° (so 11.1 µs per degree, and the dead band is 0.45°);
    /// full drive beyond a 3° error.
    pub fn mg996r() -> Self {
        let pulse_per_radian = 1000.0 / core::f64::consts::FRAC_PI_2;
        Self {
            stall_torque: F::of(11.0 * 0.0980665),
            no_load_speed: F::of(core::f64::consts::FRAC_PI_3 / 0.14),
            proportional_band: F::of(3f64.to_radians()),
            deadband: F::of(5.0 / pulse_per_radian),
            range: F::of(core::f64::consts::FRAC_PI_2),
            centre_pulse: F::of(1500.0),
            pulse_per_radian: F::of(pulse_per_radian),
            frame_period: F::of(0.02),
        }
    }

    /// The pulse width for `angle` (clamped to the range), µs.
    pub fn pulse(&self, angle: F) -> F {
        self.centre_pulse + self.pulse_per_radian * angle.max(-self.range).min(self.range)
    }

    /// Rejects non-finite or non-positive figures, figures outside their
    /// [`LIMITS`] and a dead band not below the range.
    pub fn validate(&self) -> Result<(), ParamError> {
        require_positive("hardware.servo.stall_torque", self.stall_torque)?;
        require_positive("hardware.servo.no_load_speed", self.no_load_speed)?;
        require_positive("hardware.servo.proportional_band", self.proportional_band)?;
        require_non_negative("hardware.servo.deadband", self.deadband)?;
        require_positive("hardware.servo.range", self.range)?;
        require_positive("hardware.servo.centre_pulse", self.centre_pulse)?;
        require_positive("hardware.servo.pulse_per_radian", self.pulse_per_radian)?;
        require_non_negative("hardware.servo.frame_period", self.frame_period)?;
        for (key, value) in [
            ("hardware.servo.stall_torque", self.stall_torque),
            ("hardware.servo.no_load_speed", self.no_load_speed),
            ("hardware.servo.proportional_band", self.proportional_band),
            ("hardware.servo.deadband", self.deadband),
            ("hardware.servo.range", self.range),
            ("hardware.servo.frame_period", self.frame_period),
        ] {
            require_within(key, value)?;
        }
        if self.deadband >= self.range {
            return Err(ParamError {
                field: "hardware.servo.deadband",
                problem: Problem::OutOfRange,
            });
        }
        Ok(())
    }
}

/// The robot's actuators and their supply.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct HardwareParams<F> {
    /// The drive motor (Σ_Y, τy).
    pub motor: GearMotor<F>,
    /// The balance servo (Σ_X, τx).
    pub servo: HobbyServo<F>,
    /// The motor's supply, V (a 3S LiPo's nominal 11.1 V: an assumption of the build).
    pub battery_voltage: F,
    /// Servo horn turns per pendulum turn: the pendulum pulley's radius over
    /// the horn's (2: an assumption of the build). τx = ratio·τ_servo, β = angle/ratio.
    pub cable_ratio: F,
}

impl<F: Real> Default for HardwareParams<F> {
    fn default() -> Self {
        Self {
            motor: GearMotor::gear_motor_37d_70(),
            servo: HobbyServo::mg996r(),
            battery_voltage: F::of(11.1),
            cable_ratio: F::of(2.0),
        }
    }
}

impl<F: Real> HardwareParams<F> {
    /// Checks every part, naming the bad field.
    pub fn validate(&self) -> Result<(), ParamError> {
        self.motor.validate()?;
        self.servo.validate()?;
        require_positive("hardware.battery_voltage", self.battery_voltage)?;
        require_positive("hardware.cable_ratio", self.cable_ratio)?;
        require_within("hardware.battery_voltage", self.battery_voltage)?;
        require_within("hardware.cable_ratio", self.cable_ratio)?;
        Ok(())
    }

    /// Converts to another float type.
    pub fn cast<G: Real>(&self) -> HardwareParams<G> {
        let c = |v: F| G::of(v.to_f64_lossy());
        let (m, s) = (&self.motor, &self.servo);
        HardwareParams {
            motor: GearMotor {
                rated_voltage: c(m.rated_voltage),
                stall_current: c(m.stall_current),
                no_load_current: c(m.no_load_current),
                no_load_speed: c(m.no_load_speed),
                stall_torque: c(m.stall_torque),
                gear_ratio: c(m.gear_ratio),
                counts_per_revolution: c(m.counts_per_revolution),
            },
            servo: HobbyServo {
                stall_torque: c(s.stall_torque),
                no_load_speed: c(s.no_load_speed),
                proportional_band: c(s.proportional_band),
                deadband: c(s.deadband),
                range: c(s.range),
                centre_pulse: c(s.centre_pulse),
                pulse_per_radian: c(s.pulse_per_radian),
                frame_period: c(s.frame_period),
            },
            battery_voltage: c(self.battery_voltage),
            cable_ratio: c(self.cable_ratio),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The default parts (and their f32 copy, the firmware's) are inside
    /// every range; every range is a real interval with a reason (the CLI's
    /// tests read its text in the messages and docs/HARDWARE.md).
    #[test]
    fn the_default_parts_are_inside_their_limits() {
        assert!(HardwareParams::<f64>::default().validate().is_ok());
        assert!(HardwareParams::<f32>::default().validate().is_ok());
        for l in &LIMITS {
            assert!(l.low < l.high && !l.reason.is_empty(), "{l:?}");
            assert!(Limits::of(l.key) == Some(l));
        }
    }

    /// Each figure outside its range is refused, naming it; a dead band as
    /// wide as the range too.
    #[test]
    fn nonsense_hardware_figures_are_out_of_range() {
        let out = |h: HardwareParams<f64>, field: &str| {
            let e = h.validate().unwrap_err();
            assert_eq!((e.field, e.problem), (field, Problem::OutOfRange));
        };
        let d = HardwareParams::<f64>::default;
        let mut h = d();
        h.servo.range = 10.0;
        out(h, "hardware.servo.range");
        let mut h = d();
        h.servo.deadband = h.servo.range;
        out(h, "hardware.servo.deadband");
        let mut h = d();
        h.battery_voltage = 1e9;
        out(h, "hardware.battery_voltage");
        let mut h = d();
        h.servo.frame_period = 0.0;
        out(h, "hardware.servo.frame_period");
        let mut h = d();
        h.motor.counts_per_revolution = 0.5;
        out(h, "hardware.motor.counts_per_revolution");
        let mut h = d();
        h.cable_ratio = 100.0;
        out(h, "hardware.cable_ratio");
    }
}
