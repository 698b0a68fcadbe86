//! The eight states of (6)/(12) from what the robot measures: the box's
//! attitude (IMU, [`crate::attitude`]), the motor's angle α (encoder) and the
//! servo's angle β (from its command through a servo model).
//!
//! ```text
//! x1 = λ          x2 = λ̇              (the shaft's tilt: see below)
//! x3 = ζ(λ, γ_b, β)   x4 = ζ̇             (crate::kinematics)
//! x5 = α − γ_b    x6 = α̇ + ω_y        (α = γ_b + θ; the shell's spin about its shaft)
//! x7 = γ(λ, γ_b, β)   x8 = γ̇
//! ```
//!
//! What cannot be observed, plainly:
//! - **x1** is, in the model, a rolling coordinate (the lateral displacement
//!   over R). The IMU measures the shaft's tilt λ; the two agree only while
//!   the robot does not turn (in 3D a rolling shell cones: the tilt rotates
//!   into heading at the roll rate, so x1 = λ only while that rate × time ≪ 1).
//!   The lateral position itself is seen by nothing on board.
//! - **x5** (the shell's rolling angle) is seen only through α − γ_b: the
//!   encoder is incremental, so its origin is set when the calibration ends
//!   (x5 := `initial_shell_angle`); any error of the box's pitch goes
//!   straight into x5, and a shell slipping on the floor is invisible.
//! - **x3, x4** come from the servo's *command* and a model of the servo
//!   (first-order lag with a rate limit): a servo at its torque limit, a
//!   stretched or slack cable, or a pendulum pushed by hand is not seen.
//! - x6 (encoder differences plus the gyro's ω_y, low-passed together)
//!   lags by about the filter's time constant; its quantisation is
//!   2π/(counts·T) per sample. It is the shell's spin about its shaft, the
//!   rate the velocity subsystem drives; in a turn it differs from the
//!   derivative of x5 = α − γ_b by ψ̇·sin λ ([`crate::attitude`]).
//! - The heading is not estimated here ([`crate::heading`]). The
//!   accelerometer is compensated for the shell centre's acceleration
//!   from the encoder and the gyro (rolling, turning; [`crate::attitude`]);
//!   what that misses (a slipping shell, an IMU off the shaft's axis, the
//!   model's R) still reads as tilt, filtered by τ.
//!
//! One period of a robot's loop: the sensors to the estimate, the estimate
//! to the controller, the torques to a servo pulse and a motor duty.
//!
//! ```
//! use spherebot_core::attitude::{AttitudeConfig, Mpu6050};
//! use spherebot_core::controller::{Controller, ControllerConfig, Measurement, Setpoint};
//! use spherebot_core::hardware::HardwareParams;
//! use spherebot_core::motor_drive::MotorDrive;
//! use spherebot_core::servo_drive::ServoDrive;
//! use spherebot_core::state_estimate::*;
//! use spherebot_core::{GainSet, RobotParams, Uesmc};
//!
//! let t = 0.01f32;
//! let hw = HardwareParams::<f32>::default();
//! let mut estimator = StateEstimator::new(EstimatorConfig {
//!     attitude: AttitudeConfig::new(t),
//!     encoder: EncoderConfig {
//!         counts_per_revolution: hw.motor.counts_per_revolution,
//!         direction: 1.0,
//!         rate_time_constant: 0.03,
//!     },
//!     servo: ServoModelConfig {
//!         time_constant: 0.03,
//!         max_rate: hw.servo.no_load_speed / hw.cable_ratio,
//!     },
//!     initial_shell_angle: 0.0,
//!     initial_servo_angle: 0.0,
//! })
//! .unwrap();
//! let imu = Mpu6050::default_ranges(9.81f32);
//! let config = ControllerConfig::section4(GainSet::<f32>::CORRECTED, t).validate().unwrap();
//! let mut controller = Uesmc::from_validated(config);
//! let servo = ServoDrive::new(&hw, &RobotParams::section4(), t).unwrap();
//! let motor = MotorDrive::new(&hw).unwrap();
//! let mut servo_target = 0.0; // β* commanded last period
//! for k in 0..150 {
//!     // A still, level robot: (0, 0, +1 g), no rotation, the encoder at 0.
//!     let raw = [0, 0, 16384, 0, 0, 0, 0];
//!     let e = estimator.update(&imu.reading(&raw), 0, servo_target);
//!     if !e.ready() {
//!         continue; // the first second calibrates the gyro: outputs off
//!     }
//!     let m = Measurement { t: k as f32 * t, x: e.x };
//!     let out = controller.update(&m, &Setpoint { lean: 0.0, velocity: 0.5 });
//!     let estimate = out.diagnostics.estimate.map_or(0.0, |xi| xi[0]);
//!     let s = servo.command(&e.x, out.torque[0], estimate);
//!     let d = motor.duty(out.torque[1], e.x[5] + e.x[7]);
//!     servo_target = s.pendulum_angle;
//!     let pulse_us = hw.servo.pulse(s.angle); // to the servo's timer
//!     assert!((500.0..=2500.0).contains(&pulse_us) && d.duty.abs() <= 1.0);
//! }
//! ```

use crate::attitude::{AttitudeConfig, AttitudeFilter, AttitudeStatus, ImuReading};
use crate::kinematics::{pendulum_angles, BoxAttitude};
use crate::params::{require_non_negative, require_positive, ParamError, Problem};
use crate::plant::State;
use crate::real::Real;

/// The motor's encoder.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct EncoderConfig<F> {
    /// Counts per revolution of the gearbox's output (all four quadrature edges).
    pub counts_per_revolution: F,
    /// +1 when counts increase with α (the box turning forward relative to the shell), −1 otherwise.
    pub direction: F,
    /// τ of the first-order low-pass on the count difference, s (0 = none).
    pub rate_time_constant: F,
}

/// The servo model the estimator runs on the command (the pendulum side of
/// the cable: β, not the horn's angle).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ServoModelConfig<F> {
    /// τ of the first-order lag, s (0 = the servo is where it was told).
    pub time_constant: F,
    /// |β̇| limit, rad/s (the servo's no-load speed over the cable ratio).
    pub max_rate: F,
}

/// Everything the estimator is built from.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct EstimatorConfig<F> {
    /// The attitude filter (its period is the estimator's).
    pub attitude: AttitudeConfig<F>,
    /// The motor's encoder.
    pub encoder: EncoderConfig<F>,
    /// The servo model.
    pub servo: ServoModelConfig<F>,
    /// x5 when the calibration ends (the encoder's origin), rad.
    pub initial_shell_angle: F,
    /// β at start (the servo centred = 0), rad.
    pub initial_servo_angle: F,
}

impl<F: Real> EstimatorConfig<F> {
    /// Rejects non-finite or out-of-range values, naming the field.
    pub fn validate(&self) -> Result<(), ParamError> {
        self.attitude.validate()?;
        require_positive(
            "hardware.encoder_counts_per_revolution",
            self.encoder.counts_per_revolution,
        )?;
        if self.encoder.direction.abs() != F::one() {
            return Err(ParamError {
                field: "hardware.encoder_direction",
                problem: Problem::OutOfRange,
            });
        }
        require_non_negative(
            "estimation.rate_time_constant",
            self.encoder.rate_time_constant,
        )?;
        require_non_negative("estimation.servo_time_constant", self.servo.time_constant)?;
        require_positive("estimation.servo_max_rate", self.servo.max_rate)?;
        for (field, v) in [
            ("initial.x5", self.initial_shell_angle),
            ("estimation.initial_servo_angle", self.initial_servo_angle),
        ] {
            if !v.finite() {
                return Err(ParamError {
                    field,
                    problem: Problem::NotFinite,
                });
            }
        }
        Ok(())
    }
}

/// One estimate.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Estimate<F> {
    /// x̂1..x̂8.
    pub x: State<F>,
    /// The box's attitude behind it.
    pub attitude: BoxAttitude<F>,
    /// The modelled servo angle β̂, rad.
    pub servo_angle: F,
    /// The motor's angle α (encoder, with its origin), rad.
    pub motor_angle: F,
    /// The attitude filter's report.
    pub status: AttitudeStatus,
}

impl<F> Estimate<F> {
    /// The estimate can be used: the calibration is over and the reading was good.
    pub fn ready(&self) -> bool {
        self.status.ready && !self.status.bad_reading
    }
}

/// The state estimator: attitude filter, encoder, servo model, kinematics.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StateEstimator<F> {
    config: EstimatorConfig<F>,
    filter: AttitudeFilter<F>,
    radians_per_count: F,
    rate_weight: F,
    servo_gain: F,
    last_count: Option<i32>,
    motor_offset: F,
    /// x̂6: the low-passed α̇ + ω_y.
    motor_rate: F,
    /// −ω_y at the last sample.
    last_pitch_rate: F,
    servo: F,
    servo_rate: F,
    estimate: Estimate<F>,
}

impl<F: Real> StateEstimator<F> {
    /// An estimator that calibrates the IMU first.
    pub fn new(config: EstimatorConfig<F>) -> Result<Self, ParamError> {
        config.validate()?;
        Ok(Self::from_checked(config))
    }

    /// An estimator from a configuration that passed
    /// [`EstimatorConfig::validate`] elsewhere: a firmware checks its
    /// constants on the host (embedded/sitl) and carries no validation code
    /// or messages (on AVR they would take RAM). An unchecked bad value
    /// gives meaningless numbers, never a panic.
    pub fn from_checked(config: EstimatorConfig<F>) -> Self {
        let t = config.attitude.period;
        let servo_gain = if config.servo.time_constant > F::zero() {
            F::one() - (-t / config.servo.time_constant).exponential()
        } else {
            F::one()
        };
        let filter = AttitudeFilter::from_checked(config.attitude);
        Self {
            radians_per_count: config.encoder.direction * F::of(core::f64::consts::TAU)
                / config.encoder.counts_per_revolution,
            rate_weight: t / (config.encoder.rate_time_constant + t),
            servo_gain,
            last_count: None,
            motor_offset: F::zero(),
            motor_rate: F::zero(),
            last_pitch_rate: F::zero(),
            servo: config.initial_servo_angle,
            servo_rate: F::zero(),
            estimate: Estimate::default(),
            filter,
            config,
        }
    }

    /// The attitude filter (bias, restarts).
    pub fn attitude_filter(&self) -> &AttitudeFilter<F> {
        &self.filter
    }

    /// The last estimate.
    pub fn estimate(&self) -> Estimate<F> {
        self.estimate
    }

    /// One sample: the IMU reading, the encoder's count now, and the servo
    /// angle β commanded over the period that just ended (rad, pendulum side).
    /// Never panics; on a bad reading the last estimate is returned with
    /// `status.bad_reading` set, and a non-finite servo command is ignored.
    pub fn update(&mut self, imu: &ImuReading<F>, count: i32, servo_command: F) -> Estimate<F> {
        let t = self.config.attitude.period;
        // The servo model: a first-order step toward the command, rate-limited.
        if servo_command.finite() {
            let max_step = self.config.servo.max_rate * t;
            let step = (self.servo_gain * (servo_command - self.servo))
                .max(-max_step)
                .min(max_step);
            self.servo = self.servo + step;
            self.servo_rate = step / t;
        }
        // Encoder: the difference wraps like the counter does.
        let delta = match self.last_count {
            Some(last) => count.wrapping_sub(last),
            None => 0,
        };
        self.last_count = Some(count);
        let raw_rate = F::of(f64::from(delta)) * self.radians_per_count / t;

        // x6, the shell's spin about its shaft s = α̇ + ω_y, is formed inside
        // the attitude filter's sample (which needs it for the rolling
        // acceleration). The low-pass acts on α̇ + ω_y, not on α̇ alone:
        // filtering only the encoder's part would leave the box's pitching
        // (the swinging pendulum, seen at once by the gyro) in x6 as the
        // filter's lag times its rate of change. The count difference is
        // the mean of α̇ over the period, so ω_y is taken as the period's
        // trapezoid mean too (a half-sample mismatch would leave T/2·γ̈_b).
        let (motor_rate, last_shaft_rate, weight) = (
            &mut self.motor_rate,
            &mut self.last_pitch_rate,
            self.rate_weight,
        );
        let status = self.filter.update_rolling(imu, |w| {
            let shaft_rate = -w[1];
            let mean = F::of(0.5) * (shaft_rate + *last_shaft_rate);
            *last_shaft_rate = shaft_rate;
            *motor_rate = *motor_rate + weight * (raw_rate - mean - *motor_rate);
            *motor_rate
        });
        if status.bad_reading {
            self.estimate.status = status;
            return self.estimate;
        }
        let b = self.filter.attitude();
        let counted = F::of(f64::from(count)) * self.radians_per_count;
        if !status.ready || !self.estimate.status.ready {
            // Until (and at) the end of the calibration the encoder's origin
            // follows the box, so that x5 starts at its configured value.
            self.motor_offset = self.config.initial_shell_angle + b.pitch - counted;
        }
        let alpha = counted + self.motor_offset;
        let p = pendulum_angles(&b, self.servo, self.servo_rate);
        self.estimate = Estimate {
            x: [
                b.lean,
                b.lean_rate,
                p.zeta,
                p.zeta_rate,
                alpha - b.pitch,
                self.motor_rate,
                p.gamma,
                p.gamma_rate,
            ],
            attitude: b,
            servo_angle: self.servo,
            motor_angle: alpha,
            status,
        };
        self.estimate
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::kinematics::joint_angles;

    const T: f64 = 0.01;
    const G: f64 = 9.81;
    const CPR: f64 = 4480.0;

    fn config() -> EstimatorConfig<f64> {
        EstimatorConfig {
            attitude: AttitudeConfig {
                calibration_samples: 50,
                ..AttitudeConfig::new(T)
            },
            encoder: EncoderConfig {
                counts_per_revolution: CPR,
                direction: 1.0,
                rate_time_constant: 0.0,
            },
            servo: ServoModelConfig {
                time_constant: 0.0,
                max_rate: 100.0,
            },
            initial_shell_angle: 0.0,
            initial_servo_angle: 0.0,
        }
    }

    /// What a still robot at the model state `x` gives the sensors: the IMU
    /// reading, the encoder's α (before counting) and the servo's β.
    fn sensors(x: &State<f64>) -> (ImuReading<f64>, f64, f64) {
        let (pitch, servo) = joint_angles(x[0], x[2], x[6]);
        let lean = x[0];
        let imu = ImuReading {
            accel: [
                pitch.sin() * lean.cos() * G,
                -lean.sin() * G,
                pitch.cos() * lean.cos() * G,
            ],
            gyro: [0.0; 3],
        };
        (imu, pitch + x[4], servo)
    }

    fn count(alpha: f64) -> i32 {
        (alpha * CPR / core::f64::consts::TAU).round() as i32
    }

    /// sensors → estimate reproduces the angles of a still robot, to the
    /// encoder's quantisation (2π/4480 ≈ 1.4e-3 rad) for x5.
    #[test]
    fn still_states_round_trip() {
        for x in [
            [0.0; 8],
            [0.05, 0.0, 0.525, 0.0, 0.0, 0.0, 0.078, 0.0],
            [-0.2, 0.0, -0.4, 0.0, 0.0, 0.0, 0.3, 0.0],
            [0.1, 0.0, 0.2, 0.0, 0.0, 0.0, -0.6, 0.0],
        ] {
            let (imu, alpha, servo) = sensors(&x);
            let mut e = StateEstimator::new(EstimatorConfig {
                initial_shell_angle: x[4],
                ..config()
            })
            .unwrap();
            let mut est = Estimate::default();
            for _ in 0..200 {
                est = e.update(&imu, count(alpha), servo);
            }
            assert!(est.ready());
            for i in [0, 2, 6] {
                assert!((est.x[i] - x[i]).abs() < 1e-12, "x{} {:?}", i + 1, est.x);
            }
            for i in [1, 3, 5, 7] {
                assert!(est.x[i].abs() < 1e-12);
            }
            assert!((est.x[4] - x[4]).abs() < 1e-12);
            // The shell rolls by 0.5 rad with the box still: x5 follows to one count (two roundings).
            let rolled = e.update(&imu, count(alpha + 0.5), servo);
            assert!((rolled.x[4] - (x[4] + 0.5)).abs() <= core::f64::consts::TAU / CPR);
        }
    }

    /// The servo model: a step below the rate limit follows 1 − e^(−kT/τ);
    /// above it, a ramp at the limit.
    #[test]
    fn servo_model_step_responses() {
        let tau = 0.05;
        let mut e = StateEstimator::new(EstimatorConfig {
            servo: ServoModelConfig {
                time_constant: tau,
                max_rate: 100.0,
            },
            ..config()
        })
        .unwrap();
        let (imu, _, _) = sensors(&[0.0; 8]);
        for k in 1..=30 {
            let est = e.update(&imu, 0, 0.2);
            let expected = 0.2 * (1.0 - (-(k as f64) * T / tau).exp());
            assert!((est.servo_angle - expected).abs() < 1e-14, "k={k}");
        }
        let mut e = StateEstimator::new(EstimatorConfig {
            servo: ServoModelConfig {
                time_constant: 0.0,
                max_rate: 5.0,
            },
            ..config()
        })
        .unwrap();
        for k in 1..=10 {
            let est = e.update(&imu, 0, 1.0);
            let expected = (5.0 * T * k as f64).min(1.0);
            assert!((est.servo_angle - expected).abs() < 1e-14);
            assert!((est.servo_angle - 0.0).abs() <= 5.0 * T * k as f64 + 1e-15);
        }
    }

    /// The encoder rate low-pass converges as 1 − (1 − w)ᵏ, w = T/(τ + T),
    /// to the exact rate; the counter's wrap-around is a small difference.
    #[test]
    fn encoder_rate_and_wrap() {
        let tau = 0.04;
        let mut e = StateEstimator::new(EstimatorConfig {
            encoder: EncoderConfig {
                counts_per_revolution: CPR,
                direction: 1.0,
                rate_time_constant: tau,
            },
            attitude: AttitudeConfig {
                calibration_samples: 0,
                ..AttitudeConfig::new(T)
            },
            ..config()
        })
        .unwrap();
        let (imu, _, _) = sensors(&[0.0; 8]);
        let per_sample = 7; // counts per sample
        let rate = per_sample as f64 * core::f64::consts::TAU / CPR / T;
        let w = T / (tau + T);
        let start = i32::MAX - 50;
        e.update(&imu, start, 0.0);
        for k in 1..=40 {
            let c = start.wrapping_add(per_sample * k);
            let est = e.update(&imu, c, 0.0);
            let expected = rate * (1.0 - (1.0 - w).powi(k));
            assert!((est.x[5] - expected).abs() < 1e-12, "k={k} {}", est.x[5]);
        }
    }

    /// The box pitching with the shell still (θ = 0, so α = γ_b): x6 = 0
    /// whatever the pitching, up to the encoder's rounding (one count per
    /// sample at most, 0.14 rad/s at 100 Hz, low-passed) and the trapezoid
    /// mean's T²/12·γ⃛_b (3e-3 rad/s). Filtering the encoder's
    /// α̇ alone and then subtracting the gyro's γ̇_b would leave the lag
    /// times γ̈_b: A·ω²·τ = 0.9 rad/s here.
    #[test]
    fn a_pitching_box_is_not_a_rolling_shell() {
        let tau = 0.03;
        let mut e = StateEstimator::new(EstimatorConfig {
            encoder: EncoderConfig {
                counts_per_revolution: CPR,
                direction: 1.0,
                rate_time_constant: tau,
            },
            attitude: AttitudeConfig {
                calibration_samples: 0,
                ..AttitudeConfig::new(T)
            },
            ..config()
        })
        .unwrap();
        let (a, w) = (0.3, 10.0);
        let mut worst = 0.0f64;
        for k in 0..400 {
            let t = k as f64 * T;
            let (pitch, rate) = (a * (w * t).sin(), a * w * (w * t).cos());
            let imu = ImuReading {
                accel: [pitch.sin() * G, 0.0, pitch.cos() * G],
                gyro: [0.0, -rate, 0.0],
            };
            let est = e.update(&imu, count(pitch), 0.0);
            if k > 20 {
                worst = worst.max(est.x[5].abs());
            }
        }
        let count_rate = core::f64::consts::TAU / CPR / T;
        assert!(worst <= count_rate + 3e-3, "{worst}");
        assert!(a * w * w * tau > 10.0 * worst);
    }

    #[test]
    fn bad_input_holds_the_estimate() {
        let mut e = StateEstimator::new(config()).unwrap();
        let x = [0.05, 0.0, 0.3, 0.0, 0.0, 0.0, 0.1, 0.0];
        let (imu, alpha, servo) = sensors(&x);
        for _ in 0..100 {
            e.update(&imu, count(alpha), servo);
        }
        let good = e.estimate();
        let mut bad = imu;
        bad.accel[0] = f64::NAN;
        let held = e.update(&bad, count(alpha), f64::NAN);
        assert!(!held.ready() && held.status.bad_reading);
        assert_eq!(held.x, good.x);
        let again = e.update(&imu, count(alpha), f64::INFINITY);
        assert!(again.ready() && again.x.iter().all(|v| v.is_finite()));
        // f32, absurd raw words, absurd counts: finite.
        let mut f = StateEstimator::<f32>::new(EstimatorConfig {
            attitude: AttitudeConfig::new(0.01f32),
            encoder: EncoderConfig {
                counts_per_revolution: 4480.0,
                direction: -1.0,
                rate_time_constant: 0.05,
            },
            servo: ServoModelConfig {
                time_constant: 0.02,
                max_rate: 3.7,
            },
            initial_shell_angle: 0.0,
            initial_servo_angle: 0.0,
        })
        .unwrap();
        let m = crate::attitude::Mpu6050::<f32>::default_ranges(9.81);
        for k in 0..400 {
            let raw = if k % 3 == 0 {
                [i16::MAX; 7]
            } else {
                [i16::MIN; 7]
            };
            let c = if k % 2 == 0 { i32::MAX } else { i32::MIN };
            let est = f.update(&m.reading(&raw), c, 1e30);
            assert!(est.x.iter().all(|v| v.is_finite()), "{k}: {:?}", est.x);
        }
        for bad in [
            EncoderConfig {
                counts_per_revolution: 0.0,
                ..config().encoder
            },
            EncoderConfig {
                direction: 0.5,
                ..config().encoder
            },
        ] {
            assert!(StateEstimator::new(EstimatorConfig {
                encoder: bad,
                ..config()
            })
            .is_err());
        }
    }
}
