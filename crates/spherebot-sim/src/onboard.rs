//! The robot's on-board chain in a run: `[hardware]` (the drive motor and the
//! balance servo between the controller's torques and the plant) and
//! `[estimation]` (the controller sees the core's state estimate from the
//! simulated IMU, encoder and servo instead of the states).
//!
//! With `[hardware]`, at every control sample the core's inverses turn
//! (τx, τy) into a servo position and a duty cycle
//! (spherebot_core::servo_drive, spherebot_core::motor_drive), and at every
//! integration step the forward models ([`crate::servo`], [`crate::dc_motor`])
//! turn them into the torques the plant gets, from the true state (the
//! servo takes a new position once per PWM frame, 20 ms). With
//! `[estimation]`, the estimator is calibrated at the initial pose before
//! t = 0 (the robot held still, then released), and its encoder origin is
//! x5(0). Without `[hardware]` there is no servo command to model: the
//! estimator is given the servo's true angle (an ideal actuator).
//!
//! The report: the estimator's error per state (p95, max over the control
//! samples) and the torque mapping's error (the torque delivered on average
//! over each period minus the one commanded).
//!
//! The chain reads the plant through [`BoxSignals`]: the box's specific
//! force and body rates (what the MPU6050 turns into words) and the joints
//! (the motor's α for the encoder and the motor's back-EMF, the servo's β
//! for its error and speed). On the decoupled model they are synthesised
//! from x1..x8 ([`BoxSignals::of_decoupled`], crate::imu); on the 3D plant
//! they are the box's own motion and the joint coordinates
//! ([`BoxSignals::of_plant3d`]), so the estimator sees the shaft's tilt,
//! the coning and the heading's rate, and the actuators drive the 3D joints.

use crate::dc_motor::DcMotor;
use crate::imu::{ideal_box, joints, Imu, ImuModel};
use crate::plant3d::{Encoders, Plant3d, State3d};
use crate::servo::Servo;
use serde::Serialize;
use spherebot_core::attitude::AttitudeConfig;
use spherebot_core::hardware::HardwareParams;
use spherebot_core::heading::{DeadReckoning, DeadReckoningConfig, Pose as DeadReckonedPose};
use spherebot_core::motor_drive::MotorDrive;
use spherebot_core::servo_drive::ServoDrive;
use spherebot_core::state_estimate::{
    EncoderConfig, EstimatorConfig, ServoModelConfig, StateEstimator,
};
use spherebot_core::{ParamError, Real, RobotParams, State};

/// What the on-board chain reads of the plant at one instant.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BoxSignals {
    /// Specific force at the IMU in the box's axes, noise-free, m/s².
    pub specific_force: [f64; 3],
    /// The box's angular velocity in its axes, noise-free, rad/s.
    pub gyro: [f64; 3],
    /// The joints: α, α̇ of the motor (yoke against shell), β, β̇ of the servo.
    pub joints: Encoders,
}

impl BoxSignals {
    /// The joints of the decoupled model at x: α = γ_b + θ (x5), β from
    /// the kinematics (14) (crate::imu::joints).
    pub fn decoupled_joints(x: &State<f64>) -> Encoders {
        let [pitch, pitch_rate, beta, beta_rate] = joints(x);
        Encoders {
            motor: pitch + x[4],
            motor_rate: pitch_rate + x[5],
            servo: beta,
            servo_rate: beta_rate,
        }
    }

    /// On the decoupled model of `robot` at x with derivative `xdot`: the
    /// box as crate::imu synthesises it (λ = x1).
    pub fn of_decoupled(robot: &RobotParams<f64>, x: &State<f64>, xdot: &State<f64>) -> Self {
        let (specific_force, gyro) = ideal_box(x, xdot, robot.gravity, robot.shell_radius);
        Self {
            specific_force,
            gyro,
            joints: Self::decoupled_joints(x),
        }
    }

    /// On the decoupled model held still at the pose of x (the calibration
    /// before release): the rates and ẋ zeroed.
    pub fn still_decoupled(robot: &RobotParams<f64>, x: &State<f64>) -> Self {
        let mut still = *x;
        for i in [1, 3, 5, 7] {
            still[i] = 0.0;
        }
        Self::of_decoupled(robot, &still, &[0.0; 8])
    }

    /// On the 3D plant: the box IMU at C (`Plant3d::imu`, which needs the
    /// torques and the disturbance for the accelerations) and the encoders.
    pub fn of_plant3d(
        plant: &Plant3d,
        s: &State3d,
        torque: [f64; 2],
        disturbance: [f64; 2],
    ) -> Self {
        let r = plant.imu(s, [0.0; 3], torque, disturbance);
        Self {
            specific_force: r.specific_force,
            gyro: r.gyro,
            joints: plant.encoders(s),
        }
    }

    /// On the 3D plant held still at the pose of `s` (the calibration before
    /// release): gravity in the box's axes, no rates.
    pub fn still_plant3d(plant: &Plant3d, s: &State3d) -> Self {
        let still = State3d {
            omega: [0.0; 3],
            motor_rate: 0.0,
            servo_rate: 0.0,
            ..*s
        };
        let fr = plant.frames(&still);
        Self {
            specific_force: crate::plant3d::geometry::mat_t_vec(
                &fr.yoke,
                [0.0, 0.0, plant.bodies.gravity],
            ),
            gyro: [0.0; 3],
            joints: plant.encoders(&still),
        }
    }
}

/// `[estimation]` when enabled.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct EstimationSpec {
    /// τ of the attitude filter, s.
    pub attitude_time_constant: f64,
    /// τ of the encoder rate's low-pass, s.
    pub rate_time_constant: f64,
    /// τ of the servo model, s: a lag on β where the servo's inverse
    /// predicts its loop puts the pendulum. 0.03 by default (the corrected
    /// preset, sign-switching, diverges at 0 on hardware-section-5); the
    /// robust preset's chain files set 0 (docs/HARDWARE.md: the whole chain
    /// within the bounds 2 % at 0.03, 78 % at 0).
    pub servo_time_constant: f64,
    /// The simulated MPU6050.
    pub imu: ImuModel,
}

impl Default for EstimationSpec {
    fn default() -> Self {
        Self {
            attitude_time_constant: 0.5,
            rate_time_constant: 0.03,
            servo_time_constant: 0.03,
            imu: ImuModel::default(),
        }
    }
}

/// `[hardware]` and `[estimation]` of a scenario; both off by default.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct OnboardSpec {
    /// `[hardware]`: the actuator models (`Some` with an empty table: the defaults).
    pub hardware: Option<HardwareParams<f64>>,
    /// `[estimation] enabled = true`.
    pub estimation: Option<EstimationSpec>,
}

impl OnboardSpec {
    /// Neither is on: the run is the paper's.
    pub fn is_off(&self) -> bool {
        self.hardware.is_none() && self.estimation.is_none()
    }
}

/// p95 and max of |error| per quantity.
#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub struct ErrorStats {
    /// 95th percentile of |error|.
    pub p95: Vec<f64>,
    /// max |error|.
    pub max: Vec<f64>,
    /// Samples counted.
    pub samples: usize,
}

impl ErrorStats {
    /// p95 and max of |e| for each series of `errors` (the SITL's report,
    /// built from the firmware's telemetry, uses the same statistics).
    pub fn of(errors: &[Vec<f64>]) -> ErrorStats {
        stats(errors)
    }
}

fn stats(errors: &[Vec<f64>]) -> ErrorStats {
    let mut p95 = Vec::new();
    let mut max = Vec::new();
    for e in errors {
        let mut v: Vec<f64> = e.iter().map(|x| x.abs()).collect();
        v.sort_by(f64::total_cmp);
        let at = |q: f64| {
            if v.is_empty() {
                0.0
            } else {
                v[((q * (v.len() - 1) as f64).round() as usize).min(v.len() - 1)]
            }
        };
        p95.push(at(0.95));
        max.push(at(1.0));
    }
    ErrorStats {
        p95,
        max,
        samples: errors.first().map_or(0, Vec::len),
    }
}

impl OnboardReport {
    /// One line for a terminal: the p95 errors and the saturation counts.
    pub fn summary(&self) -> String {
        let mut parts = Vec::new();
        if let Some(e) = &self.estimation_error {
            let list: Vec<String> = e.p95.iter().map(|v| format!("{v:.1e}")).collect();
            parts.push(format!("estimator error p95 x1..x8: {}", list.join(" ")));
        }
        if let Some(t) = &self.torque_error {
            if let [x, y] = t.p95[..] {
                parts.push(format!("torque error p95: τx {x:.2e} τy {y:.2e} N·m"));
            }
            parts.push(format!(
                "saturated samples: servo {}, motor {}",
                self.servo_saturated, self.motor_saturated
            ));
        }
        format!("on-board: {}", parts.join("; "))
    }
}

/// What the on-board chain measured over a run (`onboard` in metrics.json).
#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub struct OnboardReport {
    /// |x̂i − xi| for x1..x8 at the control samples (null without `[estimation]`).
    pub estimation_error: Option<ErrorStats>,
    /// |τ delivered (period mean) − τ commanded| for (τx, τy) (null without `[hardware]`).
    pub torque_error: Option<ErrorStats>,
    /// Control samples at which the servo position was clamped or out of reach.
    pub servo_saturated: u64,
    /// Control samples at which the duty was clamped to ±1.
    pub motor_saturated: u64,
}

struct Actuators<F> {
    motor_drive: MotorDrive<F>,
    servo_drive: ServoDrive<F>,
    motor: DcMotor,
    servo: Servo,
}

/// The chain in a run (controller float type `F`).
pub struct Onboard<F> {
    imu: Option<(Imu, StateEstimator<F>)>,
    /// The heading from the box gyro and the position by odometry, with
    /// the estimator (spherebot_core::heading).
    dead_reckoning: Option<DeadReckoning<F>>,
    actuators: Option<Actuators<F>>,
    counts_per_radian: f64,
    duty: f64,
    horn: f64,
    /// The horn angle the servo acts on: `horn` as of the last frame start.
    latched_horn: f64,
    steps_per_frame: u64,
    steps_per_control: u64,
    step_count: u64,
    /// β predicted by the last servo command one period after it and at
    /// its frame's end, and the step it was computed at.
    servo_prediction: (f64, f64, u64),
    command: [f64; 2],
    delivered: [f64; 2],
    steps: u32,
    estimation_errors: Vec<Vec<f64>>,
    torque_errors: Vec<Vec<f64>>,
    report: OnboardReport,
}

impl<F: Real> Onboard<F> {
    /// The chain of `spec` for a robot `robot` (the plant's), the
    /// controller's model `model`, sample period `period`, integration step
    /// `step` and initial state `initial` (x1..x8); `still` is what the
    /// chain reads with the robot held still at the initial pose
    /// ([`BoxSignals::still_decoupled`], [`BoxSignals::still_plant3d`]).
    pub fn new(
        spec: &OnboardSpec,
        robot: &RobotParams<f64>,
        model: &RobotParams<f64>,
        (period, step): (f64, f64),
        initial: &State<f64>,
        still: &BoxSignals,
    ) -> Result<Self, ParamError> {
        let hardware = spec.hardware.unwrap_or_default();
        hardware.validate()?;
        let beta = still.joints.servo;
        let actuators = match spec.hardware {
            None => None,
            Some(hw) => Some(Actuators {
                motor_drive: MotorDrive::new(&hw.cast())?,
                servo_drive: ServoDrive::new(&hw.cast(), &model.cast(), F::of(period))?,
                motor: DcMotor::new(&hw),
                servo: Servo::new(&hw),
            }),
        };
        let counts_per_radian = hardware.motor.counts_per_revolution / std::f64::consts::TAU;
        let imu = match spec.estimation {
            None => None,
            Some(e) => {
                let servo_rate = if actuators.is_some() {
                    hardware.servo.no_load_speed / hardware.cable_ratio
                } else {
                    1e6 // the true angle, passed through
                };
                let config = EstimatorConfig {
                    attitude: AttitudeConfig {
                        time_constant: F::of(e.attitude_time_constant),
                        gravity: F::of(robot.gravity),
                        // The controller's R: the estimator knows the model, not the robot.
                        shell_radius: F::of(model.shell_radius),
                        ..AttitudeConfig::new(F::of(period))
                    },
                    encoder: EncoderConfig {
                        counts_per_revolution: F::of(hardware.motor.counts_per_revolution),
                        direction: F::one(),
                        rate_time_constant: F::of(e.rate_time_constant),
                    },
                    servo: ServoModelConfig {
                        time_constant: F::of(if actuators.is_some() {
                            e.servo_time_constant
                        } else {
                            0.0
                        }),
                        max_rate: F::of(servo_rate),
                    },
                    initial_shell_angle: F::of(initial[4]),
                    initial_servo_angle: F::of(beta),
                };
                let mut estimator = StateEstimator::new(config)?;
                let mut imu = Imu::new(e.imu, robot.gravity, robot.shell_radius);
                // The still period before release, at the initial pose.
                let count = (still.joints.motor * counts_per_radian).round() as i32;
                for _ in 0..=config.attitude.calibration_samples {
                    let raw = imu.read_ideal(still.specific_force, still.gyro);
                    let reading = imu.scale().cast_reading::<F>(&raw);
                    estimator.update(&reading, count, F::of(beta));
                }
                Some((imu, estimator))
            }
        };
        // Until the first command the servo holds the start's pose: its horn
        // leads β by the deflection its loop needs for the pendulum's
        // gravity moment d·sin ζ (0 at the rest pose: the servo at neutral).
        let hold = spherebot_core::CoupledTerms::at(robot, initial).balance.d * initial[2].sin();
        let horn = hardware.cable_ratio * beta + holding_error(&hardware, hold);
        let dead_reckoning = match &imu {
            Some((_, estimator)) => Some(DeadReckoning::new(
                DeadReckoningConfig::new(F::of(period), F::of(robot.shell_radius)),
                estimator.attitude_filter().bias(),
            )?),
            None => None,
        };
        Ok(Self {
            imu,
            dead_reckoning,
            actuators,
            counts_per_radian,
            duty: 0.0,
            horn,
            latched_horn: horn,
            steps_per_frame: (hardware.servo.frame_period / step).round().max(1.0) as u64,
            steps_per_control: (period / step).round().max(1.0) as u64,
            step_count: 0,
            servo_prediction: (beta, beta, 0),
            command: [0.0; 2],
            delivered: [0.0; 2],
            steps: 0,
            estimation_errors: vec![Vec::new(); if spec.estimation.is_some() { 8 } else { 0 }],
            torque_errors: vec![Vec::new(); if spec.hardware.is_some() { 2 } else { 0 }],
            report: OnboardReport::default(),
        })
    }

    /// At a control sample: what the controller is given, from the true
    /// state `x` (for the error statistics) and what the chain reads of the
    /// plant, `signals`; `fallback` (the `[sensor]` measurement) when
    /// estimation is off.
    pub fn measure(
        &mut self,
        x: &State<f64>,
        signals: &BoxSignals,
        fallback: State<f64>,
    ) -> State<f64> {
        // Close the torque statistics of the period that ended.
        if self.actuators.is_some() && self.steps > 0 {
            for ch in 0..2 {
                let mean = self.delivered[ch] / f64::from(self.steps);
                self.torque_errors[ch].push(mean - self.command[ch]);
            }
        }
        self.delivered = [0.0; 2];
        self.steps = 0;
        let Some((imu, estimator)) = &mut self.imu else {
            return fallback;
        };
        let count = (signals.joints.motor * self.counts_per_radian).round() as i32;
        let servo = if self.actuators.is_some() {
            let (next, end, at) = self.servo_prediction;
            if self.step_count - at <= self.steps_per_control {
                next
            } else {
                end
            }
        } else {
            signals.joints.servo
        };
        let raw = imu.read_ideal(signals.specific_force, signals.gyro);
        let reading = imu.scale().cast_reading::<F>(&raw);
        let e = estimator.update(&reading, count, F::of(servo));
        if let Some(d) = &mut self.dead_reckoning {
            d.update(reading.gyro, &e.attitude, e.x[5]);
        }
        let estimate = e.x.map(F::to_f64_lossy);
        for (i, errors) in self.estimation_errors.iter_mut().enumerate() {
            errors.push(estimate[i] - x[i]);
        }
        estimate
    }

    /// After the controller: its torques (τx, τy) become the actuators'
    /// commands, computed from what it measured and its Ξ̂ (0 when it has none).
    pub fn command(&mut self, measured: &State<f64>, torque: [f64; 2], estimate: [f64; 2]) {
        self.command = torque;
        let Some(a) = &self.actuators else { return };
        let m = measured.map(F::of);
        // One inverse per frame: only for the command the servo latches
        // (the next frame starts before the next command is due).
        let to_frame = self.step_count.next_multiple_of(self.steps_per_frame) - self.step_count;
        if to_frame < self.steps_per_control {
            let s = a
                .servo_drive
                .command(&m, F::of(torque[0]), F::of(estimate[0]));
            self.horn = s.angle.to_f64_lossy();
            self.servo_prediction = (
                s.pendulum_angle.to_f64_lossy(),
                s.frame_end_angle.to_f64_lossy(),
                self.step_count,
            );
            self.report.servo_saturated += u64::from(s.saturated || s.bad_input);
        }
        // α̇ = γ̇_b + θ̇ ≈ x8 + x6 (exact at zero lean).
        let d = a.motor_drive.duty(F::of(torque[1]), m[5] + m[7]);
        self.duty = d.duty.to_f64_lossy();
        self.report.motor_saturated += u64::from(d.saturated || d.bad_input);
    }

    /// At every integration step: the torques the plant gets with its
    /// joints at `joints` (the command itself without `[hardware]`).
    pub fn torque(&mut self, joints: &Encoders, command: [f64; 2]) -> [f64; 2] {
        let Some(a) = &self.actuators else {
            return command;
        };
        // The servo takes a new position at the start of each PWM frame
        // (frames start with the run, at a control sample).
        if self.step_count.is_multiple_of(self.steps_per_frame) {
            self.latched_horn = self.horn;
        }
        self.step_count += 1;
        let tau = [
            a.servo
                .pendulum_torque(self.latched_horn, joints.servo, joints.servo_rate),
            a.motor.torque(self.duty, joints.motor_rate),
        ];
        self.delivered[0] += tau[0];
        self.delivered[1] += tau[1];
        self.steps += 1;
        tau
    }

    /// The dead-reckoned pose: (x, y) m from the start, the heading
    /// (unwrapped) rad, the forward speed m/s; `None` without `[estimation]`.
    pub fn pose(&self) -> Option<DeadReckonedPose<f64>> {
        self.dead_reckoning.as_ref().map(|d| {
            let p = d.pose();
            DeadReckonedPose {
                position: p.position.map(F::to_f64_lossy),
                heading: p.heading.to_f64_lossy(),
                speed: p.speed.to_f64_lossy(),
            }
        })
    }

    /// The statistics of the run so far.
    pub fn report(&self) -> OnboardReport {
        OnboardReport {
            estimation_error: self.imu.as_ref().map(|_| stats(&self.estimation_errors)),
            torque_error: self.actuators.as_ref().map(|_| stats(&self.torque_errors)),
            ..self.report.clone()
        }
    }
}

/// The horn's lead over ratio·β with which the servo's loop pushes the
/// pendulum with `torque` (τx) at rest: deadband + band·|τx|/(ratio·τ_stall),
/// with τx's sign (crate::servo); 0 for no torque.
pub fn holding_error(hardware: &HardwareParams<f64>, torque: f64) -> f64 {
    let s = &hardware.servo;
    let drive = (torque / (hardware.cable_ratio * s.stall_torque)).clamp(-1.0, 1.0);
    if drive == 0.0 || !drive.is_finite() {
        return 0.0;
    }
    (s.deadband + s.proportional_band * drive.abs()).copysign(drive)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The servo acts on a new command only at a frame start: a command
    /// given mid-frame changes nothing until the next frame (20 ms = 200
    /// steps of 1e-4 s), then takes effect.
    #[test]
    fn the_servo_reads_its_command_once_per_frame() {
        let spec = OnboardSpec {
            hardware: Some(HardwareParams::default()),
            estimation: None,
        };
        let p = RobotParams::<f64>::section4();
        let x = [0.0, 0.0, 0.3, 0.0, 0.0, 0.0, 0.0, 0.0];
        let mut o = Onboard::<f64>::new(
            &spec,
            &p,
            &p,
            (0.01, 1e-4),
            &x,
            &BoxSignals::still_decoupled(&p, &x),
        )
        .unwrap();
        let j = BoxSignals::decoupled_joints(&x);
        let held = o.torque(&j, [0.0; 2])[0]; // step 0: frame start, initial command
        for _ in 1..100 {
            o.torque(&j, [0.0; 2]);
        }
        // At 10 ms the next command (due at 20 ms, with the frame) supersedes
        // this one: the inverse is not run.
        o.command(&x, [1.0, 0.0], [0.0; 2]);
        assert_eq!(o.horn, o.latched_horn);
        for _ in 100..150 {
            assert_eq!(o.torque(&j, [0.0; 2])[0], held);
        }
        o.command(&x, [1.0, 0.0], [0.0; 2]); // at 15 ms: the last before the frame
        for _ in 150..200 {
            assert_eq!(o.torque(&j, [0.0; 2])[0], held);
        }
        let fresh = o.torque(&j, [0.0; 2])[0]; // 20 ms: the new frame
        assert!((fresh - held).abs() > 0.1, "{held} {fresh}");
    }

    /// The core's servo inverse, then the servo model pushing the nonlinear
    /// coupled plant (RK4, 1e-5 s) over one frame: the mean τx is the one
    /// asked for up to the inverse's freezing of (6) over the frame and
    /// its β = x1 + x3 (exact at γ = 0): within 1 % of Ξx = 3.69 N·m at
    /// 20 ms and 10 ms frames, ten times better than the static hold.
    #[test]
    fn the_servo_inverse_delivers_the_frame_mean_torque() {
        let p = RobotParams::<f64>::section4();
        let plant = spherebot_core::Plant::new(p);
        let miss = |x0: State<f64>, tau: f64, xi: f64, frame: f64, naive: bool| {
            let mut hw = HardwareParams::<f64>::default();
            hw.servo.stall_torque = 3.43;
            hw.servo.no_load_speed = 8.06;
            hw.servo.frame_period = frame;
            let drive = ServoDrive::new(&hw, &p, 0.01).unwrap();
            let servo = Servo::new(&hw);
            let mut c = drive.command(&x0, tau, xi);
            assert!(!c.bad_input && !c.saturated);
            if naive {
                // The static hold: the lead for τx with the pendulum still.
                let beta = BoxSignals::decoupled_joints(&x0).servo;
                c.angle = hw.cable_ratio * beta + holding_error(&hw, tau);
            }
            let torque = |x: &State<f64>| {
                let j = BoxSignals::decoupled_joints(x);
                servo.pendulum_torque(c.angle, j.servo, j.servo_rate)
            };
            let f = |x: &State<f64>| plant.derivative(x, [torque(x), 0.0], [xi, 0.5]);
            let h = 1e-5;
            let mut x = x0;
            let mut sum = 0.0;
            let n = (frame / h).round() as usize;
            for _ in 0..n {
                // Simpson's rule over the step for the mean torque.
                let k1 = f(&x);
                let x2: State<f64> = core::array::from_fn(|i| x[i] + 0.5 * h * k1[i]);
                let k2 = f(&x2);
                let k3 = f(&core::array::from_fn(|i| x[i] + 0.5 * h * k2[i]));
                let x4: State<f64> = core::array::from_fn(|i| x[i] + h * k3[i]);
                let k4 = f(&x4);
                let next = core::array::from_fn(|i| {
                    x[i] + h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i])
                });
                sum += h / 6.0 * (torque(&x) + 4.0 * torque(&x2) + torque(&next));
                x = next;
            }
            sum / frame - tau
        };
        // The operating point (nearly still: the static hold is nearly right
        // there too), then three moving states.
        let cases = [
            ([0.0, 0.0, 0.525, 0.0, 0.0, 0.5, 0.078, 0.0], 3.6, 3.69),
            ([0.01, 0.05, 0.3, 0.4, 1.0, 0.5, 0.0, 0.0], 2.0, 3.69),
            ([-0.3, 0.2, 0.6, -0.5, 0.0, 0.3, 0.05, 0.1], 4.0, 3.69),
            ([0.0, -0.1, -0.2, -0.3, 0.0, 0.0, 0.1, 0.2], -1.0, 0.0),
        ];
        let misses: Vec<[f64; 2]> = cases
            .iter()
            .map(|&(x, tau, xi)| [0.02, 0.01].map(|f| miss(x, tau, xi, f, false)))
            .collect();
        let naive: Vec<f64> = cases
            .iter()
            .map(|&(x, tau, xi)| miss(x, tau, xi, 0.02, true))
            .collect();
        for (k, (m, n)) in misses.iter().zip(&naive).enumerate() {
            assert!(m[0].abs().max(m[1].abs()) < 0.01 * 3.69, "case {k}: {m:?}");
            // Moving, without the frame's motion and the speed term the miss
            // is ten times larger.
            assert!(k == 0 || n.abs() > 10.0 * m[0].abs(), "case {k}: {n} {m:?}");
        }
    }
}
