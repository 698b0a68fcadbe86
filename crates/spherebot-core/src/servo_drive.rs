//! τx → servo position. The servo holds a position, not a torque, and reads
//! a new one only once per PWM frame F (20 ms): the command is the position
//! with which the servo's own loop delivers τx as its mean over the frame
//! that starts now, given the pendulum's motion under that loop.
//!
//! The servo's loop ([`crate::hardware::HobbyServo`], cable ratio r) pushes
//! the pendulum, inside its proportional band, with
//!
//! ```text
//! τx = k (c' − β) − d β̇,   k = r² τ_stall/band,   d = r² τ_stall/ω₀,
//! horn command c = r c' + sign·deadband
//! ```
//!
//! (the dead band shifts the command, the speed term ω/ω₀ is the damping d).
//! Over one frame the controller's model (6) is frozen at the current state:
//! β = x1 + x3 (the kinematics (14) at γ = 0), so β̈ = a + b τx with
//! a = f1 + f2 + (h1 + h2) Ξ̂x and b = β1 + β2. With e = β − β(0) that is a
//! damped oscillator with constant forcing,
//!
//! ```text
//! ë + 2σ ė + ω² e = g,   ω² = b k,  2σ = b d,  g = a + ω² (c' − β(0))
//! ė(t) = E(t) [v₀ C(t) + (g − σ v₀) S(t)]
//! e(t) = g/ω² (1 − E(t)(C(t) + σ S(t))) + v₀ E(t) S(t)
//! E = e^(−σt),  C = cos ω_d t,  S = sin(ω_d t)/ω_d,  ω_d² = ω² − σ²
//! ```
//!
//! (cosh, sinh when ω_d² < 0). Since β̈ = a + b τx, the mean torque over the
//! frame is (ė(F) − v₀ − a F)/(b F) whatever the loop does inside it, so the
//! mean is τx exactly when ė(F) = v₀ + F (a + b τx): one linear equation for
//! g, hence c'. The pendulum's angle relative to the box, β(0), is the
//! kinematics' (`crate::kinematics::joint_angles`, exact at any γ).
//!
//! Cost per frame (one inverse per 20 ms): one `joint_angles` (three
//! sincos, two atan2, one sqrt), one exp, one sincos, one sqrt, five
//! divides and ~60 multiply–adds, plus the model's terms (two sincos, one
//! sqrt, three divides) unless the caller passes the controller's own
//! ([`ServoDrive::command_with`]). The previous inverse (one period's Taylor
//! step of ζ mapped through two `joint_angles`, every period) cost about
//! 60 k AVR cycles per call; this one drops a `joint_angles` (~12 k cycles on
//! the Nano by docs/EMBEDDED.md's per-operation costs), adds an exp and a
//! sincos (~5.5 k), and runs at 50 Hz instead of 100 Hz.
//!
//! The estimator is told where the pendulum is predicted to be one control
//! period T after the command (`pendulum_angle`) and at the frame's end
//! (`frame_end_angle`), by the same closed form: a stiff position servo is
//! where its loop puts it, up to its torque limit and the model's error.

use crate::hardware::{HardwareParams, HobbyServo};
use crate::kinematics::joint_angles;
use crate::model::{ExplicitTerms, MassProperties};
use crate::params::{require_positive, ParamError, RobotParams};
use crate::plant::{CoupledTerms, State};
use crate::real::Real;

/// A servo position and what limited it.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct ServoCommand<F> {
    /// The horn's angle to command, rad (within the range).
    pub angle: F,
    /// β predicted one control period after the command, rad (what the
    /// estimator's servo model is given at the next sample).
    pub pendulum_angle: F,
    /// β predicted at the end of the frame, rad (at the sample that starts
    /// the next frame, when the loop runs faster than the frames).
    pub frame_end_angle: F,
    /// The command was beyond the range (clamped), or the servo's loop
    /// leaves its proportional band or exceeds its torque–speed line over
    /// the frame: the mean torque falls short of τx.
    pub saturated: bool,
    /// A non-finite state, torque or estimate: the servo is centred.
    pub bad_input: bool,
}

/// The servo's inverse.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ServoDrive<F> {
    servo: HobbyServo<F>,
    ratio: F,
    mass: MassProperties<F>,
    period: F,
    /// k = r² τ_stall/band, N·m/rad at the pendulum.
    stiffness: F,
    /// d = r² τ_stall/ω₀, N·m·s/rad at the pendulum.
    damping: F,
}

/// E(t), C(t), S(t) of the module's closed form for ω_d² = `q`, σ = `sigma`.
fn response<F: Real>(sigma: F, q: F, t: F) -> (F, F, F) {
    let e = (-sigma * t).exponential();
    let x2 = q * t * t;
    let (c, s) = if x2.abs() < F::of(1e-6) {
        (F::one() - F::of(0.5) * x2, t * (F::one() - x2 / F::of(6.0)))
    } else if q > F::zero() {
        let w = q.square_root();
        let (sn, cs) = (w * t).sincos();
        (cs, sn / w)
    } else {
        let w = (-q).square_root();
        let (up, down) = ((w * t).exponential(), (-w * t).exponential());
        (F::of(0.5) * (up + down), F::of(0.5) * (up - down) / w)
    };
    (e, c, s)
}

impl<F: Real> ServoDrive<F> {
    /// The inverse for these parts, with the controller's model of the robot
    /// and its sample period T.
    pub fn new(
        hardware: &HardwareParams<F>,
        model: &RobotParams<F>,
        period: F,
    ) -> Result<Self, ParamError> {
        hardware.validate()?;
        model.validate()?;
        require_positive("control_period", period)?;
        Ok(Self::from_checked(hardware, model, period))
    }

    /// The inverse for parts, model and period that passed their
    /// validation elsewhere (a firmware's constants, checked on the host);
    /// unchecked bad values give meaningless commands, never a panic.
    pub fn from_checked(hardware: &HardwareParams<F>, model: &RobotParams<F>, period: F) -> Self {
        let s = &hardware.servo;
        let r2 = hardware.cable_ratio * hardware.cable_ratio;
        Self {
            servo: hardware.servo,
            ratio: hardware.cable_ratio,
            mass: MassProperties::of(model),
            period,
            stiffness: r2 * s.stall_torque / s.proportional_band,
            damping: r2 * s.stall_torque / s.no_load_speed,
        }
    }

    /// The servo it commands.
    pub fn servo(&self) -> &HobbyServo<F> {
        &self.servo
    }

    /// The servo position for the frame that starts now, to deliver torque
    /// `torque` (τx) on average over it at the state `x` with the
    /// disturbance estimate `disturbance` (Ξ̂x; 0 when the controller has none).
    pub fn command(&self, x: &State<F>, torque: F, disturbance: F) -> ServoCommand<F> {
        if !x.iter().all(|v| v.finite()) {
            return ServoCommand {
                bad_input: true,
                ..ServoCommand::default()
            };
        }
        let terms = CoupledTerms::with(&self.mass, x);
        self.command_with(&terms.balance_terms, x, torque, disturbance)
    }

    /// [`ServoDrive::command`] with Σ_X's terms (7) at `x` already
    /// evaluated (the controller's, `CoupledTerms::balance_terms` of the
    /// same model): saves the model's evaluation.
    pub fn command_with(
        &self,
        terms: &ExplicitTerms<F>,
        x: &State<F>,
        torque: F,
        disturbance: F,
    ) -> ServoCommand<F> {
        let bad = ServoCommand {
            bad_input: true,
            ..ServoCommand::default()
        };
        let finite = x.iter().all(|v| v.finite()) & torque.finite() & disturbance.finite();
        let half_pi = F::FRAC_PI_2();
        if !finite || x[2].abs() >= half_pi || x[6].abs() >= half_pi {
            return bad;
        }
        let sv = &self.servo;
        let (_, beta) = joint_angles(x[0], x[2], x[6]);
        let v0 = x[1] + x[3];
        let a = terms.f1 + terms.f2 + (terms.h1 + terms.h2) * disturbance;
        let b = terms.beta1 + terms.beta2;
        let frame = sv.frame_period.max(self.period);
        let w2 = b * self.stiffness;
        let sigma = F::of(0.5) * b * self.damping;
        let q = w2 - sigma * sigma;
        let (e_f, c_f, s_f) = response(sigma, q, frame);
        let gain = e_f * s_f;
        // ė(F) no longer responds to the command (a servo too stiff for its frame,
        // or a model whose pendulum does not respond to τx): nothing to invert.
        let usable = b > F::zero() && gain > F::of(1e-3) * frame; // false for NaN
        if !usable {
            return bad;
        }
        let v_end = v0 + frame * (a + b * torque);
        let g = sigma * v0 + (v_end - e_f * c_f * v0) / gain;
        let lead = (g - a) / w2; // c' − β(0)
        let at = |e: F, c: F, s: F| g / w2 * (F::one() - e * (c + sigma * s)) + v0 * e * s;
        let (e_t, c_t, s_t) = response(sigma, q, self.period);
        let moved_t = at(e_t, c_t, s_t);
        let moved_f = at(e_f, c_f, s_f);
        // The loop's error r(c' − β) at the start, middle and end of the frame.
        let (start, end) = (self.ratio * lead, self.ratio * (lead - moved_f));
        let middle = F::of(0.5) * (start + end);
        let sign = if middle < F::zero() {
            -F::one()
        } else {
            F::one()
        };
        let wanted = self.ratio * (beta + lead) + sv.deadband * sign;
        let angle = wanted.max(-sv.range).min(sv.range);
        let (pendulum_angle, frame_end_angle) = (beta + moved_t, beta + moved_f);
        // Absurd finite input overflows somewhere: centred, as for bad input.
        if !(angle.finite() & pendulum_angle.finite() & frame_end_angle.finite()) {
            return bad;
        }
        let band = sv.proportional_band;
        let drive = torque / (self.ratio * sv.stall_torque);
        let saturated =
            angle != wanted || start.abs() > band || end.abs() > band || drive.abs() > F::one();
        ServoCommand {
            angle,
            pendulum_angle,
            frame_end_angle,
            saturated,
            bad_input: false,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The frozen frame model integrated by RK4 (1e-6 s) under the servo's
    /// own law (dead band, band, speed term) from the command: its mean
    /// torque over the frame is τx, and it ends where `frame_end_angle`
    /// says, to the integrator's error. Both an underdamped and an
    /// overdamped servo (a slow one: the speed term dominates).
    #[test]
    fn the_frame_mean_of_the_servo_law_is_the_torque() {
        let params = RobotParams::<f64>::section4();
        let cases = [
            ([0.0, 0.0, 0.525, 0.0, 0.0, 0.5, 0.078, 0.0], 3.0, 3.69),
            ([0.01, 0.05, 0.3, 0.4, 1.0, 0.5, 0.0, 0.0], 2.0, 3.69),
            ([0.0, -0.1, -0.2, -0.3, 0.0, 0.0, 0.1, 0.2], -1.0, 0.0),
        ];
        // ω₀ = 1.2 rad/s: σ > ω, the hyperbolic branch (and no fast case,
        // which would need more than full drive).
        for (no_load_speed, cases) in [(8.06, &cases[..]), (1.2, &[cases[0], cases[2]][..])] {
            let mut hw = HardwareParams::<f64>::default();
            hw.servo.stall_torque = 3.43;
            hw.servo.no_load_speed = no_load_speed;
            let drive = ServoDrive::new(&hw, &params, 0.01).unwrap();
            let sv = hw.servo;
            let r = hw.cable_ratio;
            let mass = MassProperties::of(&params);
            for &(x, tau, xi) in cases {
                let c = drive.command(&x, tau, xi);
                assert!(!c.bad_input);
                let t = CoupledTerms::with(&mass, &x).balance_terms;
                let (a, b) = (t.f1 + t.f2 + (t.h1 + t.h2) * xi, t.beta1 + t.beta2);
                let (k, d) = (drive.stiffness, drive.damping);
                // The branch the case is meant to take.
                assert_eq!(b * k > (0.5 * b * d).powi(2), no_load_speed > 2.0);
                let (_, beta0) = joint_angles(x[0], x[2], x[6]);
                let law = |beta: f64, rate: f64| {
                    let e = c.angle - r * beta;
                    let u = ((e.abs() - sv.deadband).max(0.0).copysign(e) / sv.proportional_band)
                        .clamp(-1.0, 1.0);
                    r * (sv.stall_torque * (u - r * rate / sv.no_load_speed))
                        .clamp(-sv.stall_torque, sv.stall_torque)
                };
                let f = |s: [f64; 3]| [s[1], a + b * law(s[0], s[1]), law(s[0], s[1])];
                let h = 1e-6;
                let mut s = [beta0, x[1] + x[3], 0.0];
                for _ in 0..(sv.frame_period / h).round() as usize {
                    let k1 = f(s);
                    let k2 = f(core::array::from_fn(|i| s[i] + 0.5 * h * k1[i]));
                    let k3 = f(core::array::from_fn(|i| s[i] + 0.5 * h * k2[i]));
                    let k4 = f(core::array::from_fn(|i| s[i] + h * k3[i]));
                    s = core::array::from_fn(|i| {
                        s[i] + h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i])
                    });
                }
                let mean = s[2] / sv.frame_period;
                assert!(
                    (mean - tau).abs() < 1e-9,
                    "{no_load_speed}: {mean} vs {tau}"
                );
                assert!((s[0] - c.frame_end_angle).abs() < 1e-9);
                assert!(!c.saturated, "{no_load_speed} {x:?}");
            }
        }
    }

    #[test]
    fn range_saturation_and_bad_input() {
        let params = RobotParams::<f64>::section4();
        let hw = HardwareParams::<f64>::default();
        let drive = ServoDrive::new(&hw, &params, 0.01).unwrap();
        // ζ = 1 rad needs β = 1 rad = 2 rad of horn: beyond ±π/2.
        let x = [0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 0.0];
        let c = drive.command(&x, 7.4 * 1.0f64.sin(), 0.0);
        assert!(c.saturated && c.angle == hw.servo.range);
        for bad in [f64::NAN, f64::INFINITY] {
            let mut y = x;
            y[3] = bad;
            assert!(drive.command(&y, 1.0, 0.0).bad_input);
            assert!(drive.command(&x, bad, 0.0).bad_input);
            assert!(drive.command(&x, 1.0, bad).bad_input);
        }
        let mut y = x;
        y[2] = 2.0;
        let c = drive.command(&y, 1.0, 0.0);
        assert!(c.bad_input && c.angle == 0.0);
        // f32 with absurd finite numbers stays finite.
        let d32 = ServoDrive::<f32>::new(&hw.cast(), &params.cast(), 0.01).unwrap();
        let c = d32.command(&[1e30, 1e30, 1.0, 1e30, 0.0, 0.0, 0.0, 0.0], 1e30, -1e30);
        assert!(c.angle.is_finite());
        // The controller's own terms give the same command.
        let x = [0.01, 0.05, 0.3, 0.4, 1.0, 0.5, 0.05, 0.0];
        let t = CoupledTerms::at(&params, &x).balance_terms;
        assert_eq!(
            drive.command(&x, 2.0, 3.69),
            drive.command_with(&t, &x, 2.0, 3.69)
        );
    }

    /// Holding the pendulum still against τx: the horn leads β by exactly
    /// the error the servo's loop needs for τx/ratio (its own model,
    /// inverted), and the pendulum is predicted not to move.
    #[test]
    fn the_command_leads_by_the_loops_deflection() {
        let params = RobotParams::<f64>::section4();
        let hw = HardwareParams::<f64>::default();
        let drive = ServoDrive::new(&hw, &params, 0.01).unwrap();
        let sv = hw.servo;
        // At the equilibrium of Ξx = τx the pendulum does not move.
        let sub = crate::model::Subsystem::new(&params, params.pendulum_length);
        let (zeta, _) = sub.equilibrium_angle(1.5);
        let x = [0.0, 0.0, zeta, 0.0, 0.0, 0.0, 0.0, 0.0];
        let c = drive.command(&x, 1.5, 1.5);
        assert!((c.pendulum_angle - zeta).abs() < 1e-12);
        assert!((c.frame_end_angle - zeta).abs() < 1e-12);
        let horn = 1.5 / hw.cable_ratio;
        let e = sv.deadband + sv.proportional_band * horn / sv.stall_torque;
        assert!((c.angle - (hw.cable_ratio * zeta + e)).abs() < 1e-12);
        assert!(!c.saturated);
        // Beyond the stall torque the servo cannot: saturated.
        assert!(
            drive
                .command(&x, 1.01 * hw.cable_ratio * sv.stall_torque, 1.5)
                .saturated
        );
    }

    /// The pulse width: 1500 µs at the centre, 500/2500 µs at the ends.
    #[test]
    fn pulse_widths() {
        let s = HobbyServo::<f64>::mg996r();
        assert_eq!(s.pulse(0.0), 1500.0);
        assert!((s.pulse(core::f64::consts::FRAC_PI_2) - 2500.0).abs() < 1e-9);
        assert!((s.pulse(-10.0) - 500.0).abs() < 1e-9);
        assert!(HardwareParams::<f64>::default().validate().is_ok());
        assert!(HardwareParams::<f64> {
            cable_ratio: 0.0,
            ..HardwareParams::default()
        }
        .validate()
        .is_err());
    }
}
