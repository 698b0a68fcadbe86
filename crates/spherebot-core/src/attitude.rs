//! The box's attitude from an MPU6050: a complementary filter on the
//! shaft's tilt λ and the box's pitch γ_b (frames in [`crate::kinematics`]),
//! with the gyro's bias averaged over a still period at start, and the
//! accelerometer compensated for the shell centre's own acceleration.
//!
//! **Rates.** With the heading ψ in front, R = R_z(ψ)·R_x(−λ)·R_y(−γ_b)
//! ([`crate::heading`]), the bias-corrected body rates ω invert exactly to
//!
//! ```text
//! λ̇ = −ω_x cos γ_b + ω_z sin γ_b
//! ψ̇ = (ω_x sin γ_b + ω_z cos γ_b) / cos λ
//! γ̇_b = −ω_y − ψ̇ sin λ
//! ```
//!
//! (−ω_y alone is the pitch rate only without yaw; in a turn at ψ̇ = Ωλ it
//! misses Ω·λ² of it.)
//!
//! **Acceleration compensation.** The IMU sits on the shaft's axis, at the
//! shell's centre C (an assumption of the mounting, docs/HARDWARE.md), so it
//! reads f = R_boxᵀ(a_C + g ẑ) with no lever-arm term. The shell turns with
//! the box but for the motor's rate about the shaft, so its rate in the box's
//! axes is (ω_x, s, ω_z), s = α̇ + ω_y its spin about the shaft (x6, from the
//! encoder); rolling without slip moves C at R·(ω_shell × ẑ). In the heading
//! frame H (forward, left, up), which turns at ψ̇ about ẑ:
//!
//! ```text
//! v_f = R·(cos λ·s + sin λ·cos λ·ψ̇),   v_l = R·λ̇              (the velocity of C)
//! a_f = v̇_f − ψ̇·v_l,                  a_l = v̇_l + ψ̇·v_f       (its acceleration)
//! f − R_boxᵀ(a_f, a_l, 0) = g·R_boxᵀ ẑ                           (gravity alone)
//! ```
//!
//! v̇ is the backward difference of v over one sample (the mean over the
//! period, half a sample late), so nothing is differentiated twice: v_f comes
//! from the encoder's low-passed rate, v_l from the gyro. ψ̇·v_f is the
//! centripetal term of a turn (ψ̇ = Ωλ: v²λ/R, read as a lean of v²λ/(gR)
//! without it, 0.146·λ at 0.5 m/s and R = 0.175 m); R·θ̈ is a pitch error
//! of R·θ̈/g and R·λ̈ a lean error of R·λ̈/g. With `shell_radius` = 0 the
//! compensation is off (the filter of the gravity direction alone).
//!
//! **Blend.** Each sample:
//!
//! ```text
//! γ_acc = atan2(f'_x, f'_z),   λ_acc = atan2(−f'_y, √(f'_x² + f'_z²))   (f' compensated)
//! angle ← a·(angle + T·rate) + (1 − a)·angle_acc,   a = τ/(τ + T)
//! ```
//!
//! An error of the initial angle decays as aᵏ (time constant −T/ln a ≈ τ + T/2);
//! an uncorrected rate bias b leaves a steady error τ·b, which is why the
//! bias is measured first. A sample whose compensated |f'| is off g by more
//! than the tolerance (a bump, a fall) updates from the gyro alone. The
//! heading itself is not estimated here ([`crate::heading`] integrates ψ̇).
//!
//! Cost over the uncompensated filter, per sample: one sincos of λ (the
//! pitch's was already there), one divide (1/cos λ), 17 multiplies and 12
//! additions or subtractions (docs/HARDWARE.md counts them).

use crate::kinematics::BoxAttitude;
use crate::params::{require_non_negative, require_positive, ParamError, Problem};
use crate::real::Real;

/// One IMU sample in SI units, in the box frame (x forward, y along the
/// shaft, z away from the pendulum).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct ImuReading<F> {
    /// Specific force (accelerometer), m/s²: (0, 0, +g) at rest and level.
    pub accel: [F; 3],
    /// Angular rate (gyro), rad/s.
    pub gyro: [F; 3],
}

/// The MPU6050's scale factors and how its axes sit on the box.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Mpu6050<F> {
    /// m/s² per LSB (±2 g range: g/16384, MPU-6000/6050 product specification, AFS_SEL = 0).
    pub accel_per_lsb: F,
    /// rad/s per LSB (±250 °/s range: 1/131 °/s, FS_SEL = 0).
    pub gyro_per_lsb: F,
    /// Box axis i is sensor axis `axis[i]` times `sign[i]` (the mounting; docs/HARDWARE.md).
    pub axis: [u8; 3],
    /// ±1 per box axis.
    pub sign: [F; 3],
}

impl<F: Real> Mpu6050<F> {
    /// ±2 g, ±250 °/s, sensor axes = box axes, with g = `gravity`.
    pub fn default_ranges(gravity: F) -> Self {
        Self {
            accel_per_lsb: gravity / F::of(16384.0),
            gyro_per_lsb: F::of(core::f64::consts::PI / 180.0 / 131.0),
            axis: [0, 1, 2],
            sign: [F::one(); 3],
        }
    }

    /// [`Mpu6050::reading`] with the scale converted to `G` first (an `f64`
    /// description of the sensor used by an `f32` estimator).
    pub fn cast_reading<G: Real>(&self, raw: &[i16; 7]) -> ImuReading<G> {
        Mpu6050 {
            accel_per_lsb: G::of(self.accel_per_lsb.to_f64_lossy()),
            gyro_per_lsb: G::of(self.gyro_per_lsb.to_f64_lossy()),
            axis: self.axis,
            sign: self.sign.map(|s| G::of(s.to_f64_lossy())),
        }
        .reading(raw)
    }

    /// The reading of a 14-byte burst from ACCEL_XOUT_H, as seven big-endian
    /// words: accel x, y, z, temperature, gyro x, y, z.
    pub fn reading(&self, raw: &[i16; 7]) -> ImuReading<F> {
        let mut r = ImuReading::default();
        for i in 0..3 {
            // An axis index beyond 2 is a configuration error: read it as 0 rather than panic.
            let a = usize::from(self.axis[i]).min(2);
            r.accel[i] = self.sign[i] * F::of(f64::from(raw[a])) * self.accel_per_lsb;
            r.gyro[i] = self.sign[i] * F::of(f64::from(raw[4 + a])) * self.gyro_per_lsb;
        }
        r
    }
}

/// How the filter is set up.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct AttitudeConfig<F> {
    /// Sample period T, s.
    pub period: F,
    /// τ of the complementary filter, s: below it the accelerometer wins, above it the gyro.
    pub time_constant: F,
    /// Samples averaged for the gyro bias and the initial attitude (0 = no calibration).
    pub calibration_samples: u16,
    /// Largest standard deviation of any gyro axis over the calibration, rad/s;
    /// above it the robot was moving and the calibration starts again.
    pub still_rate: F,
    /// g, m/s².
    pub gravity: F,
    /// The accelerometer is used while ||f| − g| ≤ tolerance·g.
    pub accel_tolerance: F,
    /// R, the shell's radius, m: the rolling acceleration R·(θ̈, λ̈) and the
    /// turn's centripetal term are taken out of the accelerometer (module
    /// docs). 0 = no compensation.
    pub shell_radius: F,
}

impl<F: Real> AttitudeConfig<F> {
    /// T = `period`, τ = 0.5 s, 1 s of calibration (at most 65 535 samples),
    /// still below 0.02 rad/s, g = 9.81, accelerometer within ±20 % of g,
    /// no acceleration compensation (set `shell_radius` to the robot's R).
    pub fn new(period: F) -> Self {
        let samples = (F::one() / period).round().to_f64_lossy();
        Self {
            period,
            time_constant: F::of(0.5),
            calibration_samples: if samples.is_finite() {
                samples.clamp(1.0, 65535.0) as u16
            } else {
                1
            },
            still_rate: F::of(0.02),
            gravity: F::of(9.81),
            accel_tolerance: F::of(0.2),
            shell_radius: F::zero(),
        }
    }

    /// Rejects non-finite or non-positive values, naming the field.
    pub fn validate(&self) -> Result<(), ParamError> {
        require_positive("estimation.period", self.period)?;
        require_positive("estimation.attitude_time_constant", self.time_constant)?;
        require_positive("estimation.still_rate", self.still_rate)?;
        require_positive("estimation.gravity", self.gravity)?;
        require_positive("estimation.accel_tolerance", self.accel_tolerance)?;
        require_non_negative("robot.shell_radius", self.shell_radius)?;
        if self.accel_tolerance >= F::one() {
            return Err(ParamError {
                field: "estimation.accel_tolerance",
                problem: Problem::OutOfRange,
            });
        }
        Ok(())
    }
}

/// What one update did.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct AttitudeStatus {
    /// The calibration is complete: the bias is known and the filter runs.
    pub ready: bool,
    /// The accelerometer corrected this sample (|f| was close to g).
    pub accel_used: bool,
    /// The reading was not finite or beyond any MPU6050 range (|f| > 1000
    /// m/s², |ω| > 100 rad/s): the attitude was held.
    pub bad_reading: bool,
}

/// The complementary filter and its calibration.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct AttitudeFilter<F> {
    config: AttitudeConfig<F>,
    weight: F,
    /// 1/T (the velocity's difference is a rate without a divide per sample).
    per_period: F,
    count: u16,
    gyro_sum: [F; 3],
    gyro_square_sum: [F; 3],
    accel_sum: [F; 3],
    restarts: u16,
    bias: [F; 3],
    attitude: BoxAttitude<F>,
    ready: bool,
    /// ψ̇ at the last sample, rad/s.
    heading_rate: F,
    /// The bias-corrected body rates of the last sample, rad/s.
    rates: [F; 3],
    /// The velocity of C in the heading frame (v_f, v_l) at the last
    /// sample, m/s (`None` until the first sample after the calibration).
    velocity: Option<[F; 2]>,
}

/// The angle in (−π, π] (a gyro-only stretch must not grow without bound).
#[inline]
fn wrap<F: Real>(a: F) -> F {
    let pi = F::PI();
    if a > pi {
        a - F::TAU()
    } else if a <= -pi {
        a + F::TAU()
    } else {
        a
    }
}

/// (γ_acc, λ_acc) from the specific force.
#[inline]
fn accel_angles<F: Real>(f: &[F; 3]) -> (F, F) {
    let horizontal = (f[0] * f[0] + f[2] * f[2]).square_root();
    (f[0].arctan2(f[2]), (-f[1]).arctan2(horizontal))
}

impl<F: Real> AttitudeFilter<F> {
    /// A filter that calibrates first (unless `calibration_samples` is 0).
    pub fn new(config: AttitudeConfig<F>) -> Result<Self, ParamError> {
        config.validate()?;
        Ok(Self::from_checked(config))
    }

    /// A filter from a configuration that passed [`AttitudeConfig::validate`]
    /// elsewhere (as [`crate::state_estimate::StateEstimator::from_checked`]).
    pub fn from_checked(config: AttitudeConfig<F>) -> Self {
        Self {
            weight: config.time_constant / (config.time_constant + config.period),
            per_period: F::one() / config.period,
            config,
            count: 0,
            gyro_sum: [F::zero(); 3],
            gyro_square_sum: [F::zero(); 3],
            accel_sum: [F::zero(); 3],
            restarts: 0,
            bias: [F::zero(); 3],
            attitude: BoxAttitude::default(),
            ready: config.calibration_samples == 0,
            heading_rate: F::zero(),
            rates: [F::zero(); 3],
            velocity: None,
        }
    }

    /// The blend weight a = τ/(τ + T).
    pub fn weight(&self) -> F {
        self.weight
    }

    /// The gyro bias in use, rad/s (box axes).
    pub fn bias(&self) -> [F; 3] {
        self.bias
    }

    /// How many times the calibration started again because the box moved.
    pub fn restarts(&self) -> u16 {
        self.restarts
    }

    /// The current estimate.
    pub fn attitude(&self) -> BoxAttitude<F> {
        self.attitude
    }

    /// ψ̇, the heading's rate at the last sample, rad/s (module docs).
    pub fn heading_rate(&self) -> F {
        self.heading_rate
    }

    /// The bias-corrected body rates ω of the last sample, rad/s (box axes).
    pub fn rates(&self) -> [F; 3] {
        self.rates
    }

    /// One sample with the shell's spin taken as zero (a robot whose encoder
    /// is not read): [`AttitudeFilter::update_rolling`] with s = 0.
    pub fn update(&mut self, r: &ImuReading<F>) -> AttitudeStatus {
        self.update_rolling(r, |_| F::zero())
    }

    /// One sample. `spin` gives the shell's spin about its shaft s = α̇ + ω_y
    /// (rad/s, x6) from the bias-corrected body rates ω; it is called once
    /// per sample after the calibration, for a plausible reading only.
    /// During the calibration the attitude is the accelerometer's (rates
    /// zero) and `ready` is false.
    pub fn update_rolling(
        &mut self,
        r: &ImuReading<F>,
        spin: impl FnOnce(&[F; 3]) -> F,
    ) -> AttitudeStatus {
        // Beyond these no MPU6050 range reads (±16 g, ±2000 °/s): a fault, like NaN.
        let (accel_limit, gyro_limit) = (F::of(1e3), F::of(100.0));
        let plausible = r.accel.iter().all(|v| v.within(accel_limit))
            & r.gyro.iter().all(|v| v.within(gyro_limit));
        if !plausible {
            return AttitudeStatus {
                ready: self.ready,
                accel_used: false,
                bad_reading: true,
            };
        }
        if !self.ready {
            self.calibrate(r);
            return AttitudeStatus {
                ready: self.ready,
                accel_used: true,
                bad_reading: false,
            };
        }
        let c = &self.config;
        let w = [0, 1, 2].map(|i| r.gyro[i] - self.bias[i]);
        let (sp, cp) = self.attitude.pitch.sincos();
        let (sl, cl) = self.attitude.lean.sincos();
        let lean_rate = -w[0] * cp + w[2] * sp;
        // |λ| < π/2 on any robot that has not fallen; the guard keeps a fallen
        // one finite (ψ̇ is then meaningless, the filter's angles are not).
        let cl_safe = if cl.abs() < F::of(1e-3) {
            F::of(1e-3)
        } else {
            cl
        };
        let heading_rate = (w[0] * sp + w[2] * cp) / cl_safe;
        let pitch_rate = -w[1] - heading_rate * sl;
        let s = spin(&w);
        let mut pitch = wrap(self.attitude.pitch + c.period * pitch_rate);
        let mut lean = wrap(self.attitude.lean + c.period * lean_rate);
        // The shell centre's velocity and acceleration in the heading frame
        // (module docs), with the attitude of the last sample.
        let radius = c.shell_radius;
        let velocity = [radius * cl * (s + sl * heading_rate), radius * lean_rate];
        let accel_h = match self.velocity {
            Some(last) => [
                (velocity[0] - last[0]) * self.per_period - heading_rate * velocity[1],
                (velocity[1] - last[1]) * self.per_period + heading_rate * velocity[0],
            ],
            None => [-heading_rate * velocity[1], heading_rate * velocity[0]],
        };
        self.velocity = Some(velocity);
        // R_boxᵀ·(a_f, a_l, 0) = R_y(γ_b)·R_x(λ)·(a_f, a_l, 0).
        let u = [accel_h[0], cl * accel_h[1], sl * accel_h[1]];
        let a_box = [cp * u[0] + sp * u[2], u[1], -sp * u[0] + cp * u[2]];
        let f = [0, 1, 2].map(|i| r.accel[i] - a_box[i]);
        let norm2 = f[0] * f[0] + f[1] * f[1] + f[2] * f[2];
        let (lo, hi) = (
            (F::one() - c.accel_tolerance) * c.gravity,
            (F::one() + c.accel_tolerance) * c.gravity,
        );
        let accel_used = norm2 >= lo * lo && norm2 <= hi * hi;
        if accel_used {
            let (pitch_acc, lean_acc) = accel_angles(&f);
            let b = F::one() - self.weight;
            pitch = self.weight * pitch + b * pitch_acc;
            lean = self.weight * lean + b * lean_acc;
        }
        self.heading_rate = heading_rate;
        self.rates = w;
        self.attitude = BoxAttitude {
            lean,
            pitch,
            lean_rate,
            pitch_rate,
        };
        AttitudeStatus {
            ready: true,
            accel_used,
            bad_reading: false,
        }
    }

    fn calibrate(&mut self, r: &ImuReading<F>) {
        for i in 0..3 {
            self.gyro_sum[i] = self.gyro_sum[i] + r.gyro[i];
            self.gyro_square_sum[i] = self.gyro_square_sum[i] + r.gyro[i] * r.gyro[i];
            self.accel_sum[i] = self.accel_sum[i] + r.accel[i];
        }
        self.count += 1;
        let n = F::of(f64::from(self.count));
        let mean_accel = self.accel_sum.map(|s| s / n);
        let (pitch, lean) = accel_angles(&mean_accel);
        self.attitude = BoxAttitude {
            lean,
            pitch,
            ..BoxAttitude::default()
        };
        if self.count < self.config.calibration_samples {
            return;
        }
        let mean = self.gyro_sum.map(|s| s / n);
        let limit = self.config.still_rate * self.config.still_rate;
        let still = (0..3).all(|i| self.gyro_square_sum[i] / n - mean[i] * mean[i] <= limit);
        if still {
            self.bias = mean;
            self.ready = true;
        } else {
            self.restarts = self.restarts.saturating_add(1);
        }
        self.count = 0;
        self.gyro_sum = [F::zero(); 3];
        self.gyro_square_sum = [F::zero(); 3];
        self.accel_sum = [F::zero(); 3];
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const G: f64 = 9.81;
    const T_SAMPLE: f64 = 0.01;

    /// The specific force of a still box at (λ, γ_b): R_boxᵀ·(0, 0, g).
    fn still(lean: f64, pitch: f64, gyro: [f64; 3]) -> ImuReading<f64> {
        ImuReading {
            accel: [
                pitch.sin() * lean.cos() * G,
                -lean.sin() * G,
                pitch.cos() * lean.cos() * G,
            ],
            gyro,
        }
    }

    fn config(samples: u16) -> AttitudeConfig<f64> {
        AttitudeConfig {
            calibration_samples: samples,
            ..AttitudeConfig::new(0.01)
        }
    }

    #[test]
    fn static_tilt_is_recovered() {
        for &(l, p) in &[(0.0, 0.0), (0.3, -0.2), (-0.5, 0.9), (0.05, 0.078)] {
            let mut f = AttitudeFilter::new(config(100)).unwrap();
            for _ in 0..300 {
                f.update(&still(l, p, [0.0; 3]));
            }
            let a = f.attitude();
            assert!(
                (a.lean - l).abs() < 1e-12 && (a.pitch - p).abs() < 1e-12,
                "{a:?}"
            );
        }
    }

    /// A constant gyro bias is measured during the still period and removed:
    /// the attitude stays put. Without calibration the same bias leaves the
    /// closed-form steady error τ·b.
    #[test]
    fn gyro_bias_is_removed() {
        let b = [0.02, -0.03, 0.01];
        let mut f = AttitudeFilter::new(config(100)).unwrap();
        for _ in 0..2000 {
            f.update(&still(0.1, 0.2, b));
        }
        assert!((0..3).all(|i| (f.bias()[i] - b[i]).abs() < 1e-15));
        assert!((f.attitude().pitch - 0.2).abs() < 1e-12);
        assert!((f.attitude().lean - 0.1).abs() < 1e-12);

        let mut raw = AttitudeFilter::new(config(0)).unwrap();
        let pitch_bias = 0.03; // ω_y = −0.03 → γ̇_b = +0.03
        for _ in 0..5000 {
            raw.update(&still(0.0, 0.0, [0.0, -pitch_bias, 0.0]));
        }
        // Fixed point of e = a(e + T·b): e = a·T·b/(1 − a) = τ·b exactly.
        let tau = raw.config.time_constant;
        assert!((raw.attitude().pitch - tau * pitch_bias).abs() < 1e-12);
    }

    /// An initial error decays as aᵏ, a = τ/(τ + T); the time constant
    /// −T/ln a is τ + T/2 to O(T²/τ).
    #[test]
    fn convergence_matches_the_closed_form() {
        let mut f = AttitudeFilter::new(config(0)).unwrap();
        let a = f.weight();
        let (t, tau) = (f.config.period, f.config.time_constant);
        assert_eq!(a, tau / (tau + t));
        let target = 0.4;
        for k in 1..=200 {
            f.update(&still(0.0, target, [0.0; 3]));
            let expected = target * (1.0 - a.powi(k));
            assert!((f.attitude().pitch - expected).abs() < 1e-13, "k={k}");
        }
        let effective = -t / a.ln();
        assert!(
            (effective - (tau + t / 2.0)).abs() < t * t / tau,
            "{effective}"
        );
    }

    /// With a consistent gyro and accelerometer the filter tracks a pitch
    /// ramp with no lag: γ_{k−1} + T·γ̇ is the new angle, and so is γ_acc.
    #[test]
    fn a_ramp_is_tracked_without_lag() {
        let mut f = AttitudeFilter::new(config(0)).unwrap();
        let rate = 0.8;
        let start = -0.4;
        f.attitude.pitch = start;
        for k in 1..100 {
            let p = start + rate * 0.01 * k as f64;
            f.update(&still(0.0, p, [0.0, -rate, 0.0]));
            assert!((f.attitude().pitch - p).abs() < 1e-13, "k={k}");
        }
    }

    #[test]
    fn a_moving_box_restarts_the_calibration() {
        let mut f = AttitudeFilter::new(config(50)).unwrap();
        for k in 0..50 {
            let w = if k % 2 == 0 { 0.5 } else { -0.5 };
            assert!(!f.update(&still(0.0, 0.0, [w, 0.0, 0.0])).ready);
        }
        assert_eq!(f.restarts(), 1);
        for _ in 0..50 {
            f.update(&still(0.0, 0.0, [0.0; 3]));
        }
        assert!(f.update(&still(0.0, 0.0, [0.0; 3])).ready);
    }

    /// Body rates map to λ̇ through the exact Euler-rate relation at the
    /// current pitch, and a bump (|f| ≈ 2g) skips the accelerometer.
    #[test]
    fn rates_and_bumps() {
        let mut f = AttitudeFilter::new(config(0)).unwrap();
        let p = 0.6;
        for _ in 0..2000 {
            f.update(&still(0.0, p, [0.0; 3]));
        }
        // λ̇ = 0.1 at pitch γ_b: ω_b = (−λ̇ cos γ_b, 0, λ̇ sin γ_b).
        let r = still(0.0, p, [-0.1 * p.cos(), 0.0, 0.1 * p.sin()]);
        f.update(&r);
        assert!((f.attitude().lean_rate - 0.1).abs() < 1e-15);
        let mut bump = still(0.0, p, [0.0; 3]);
        bump.accel = bump.accel.map(|v| 2.0 * v + 1.0);
        let before = f.attitude().pitch;
        let s = f.update(&bump);
        assert!(!s.accel_used);
        assert_eq!(f.attitude().pitch, before);
    }

    /// The box at a fixed (λ, γ_b) turning at ψ̇ about the vertical (a
    /// steady turn): ω_b = ψ̇·(sin γ_b cos λ, −sin λ, cos γ_b cos λ). The
    /// exact Euler rates give γ̇_b = λ̇ = 0 and the attitude holds; taking
    /// γ̇_b = −ω_y would integrate ψ̇·sin λ as a pitch rate, a steady error
    /// τ·ψ̇·sin λ (the bias test's closed form): 0.015 rad here.
    #[test]
    fn a_turn_is_not_a_pitch_rate() {
        let (lean, pitch, yaw_rate): (f64, f64, f64) = (0.1, 0.3, 0.3);
        let (sl, cl) = lean.sin_cos();
        let (sg, cg) = pitch.sin_cos();
        let gyro = [yaw_rate * sg * cl, -yaw_rate * sl, yaw_rate * cg * cl];
        let mut f = AttitudeFilter::new(config(0)).unwrap();
        f.attitude.lean = lean;
        f.attitude.pitch = pitch;
        for _ in 0..1000 {
            f.update(&still(lean, pitch, gyro));
        }
        let a = f.attitude();
        assert!((a.pitch - pitch).abs() < 1e-12, "{a:?}");
        assert!((a.lean - lean).abs() < 1e-12, "{a:?}");
        assert!(a.pitch_rate.abs() < 1e-15 && a.lean_rate.abs() < 1e-15);
        assert!((f.heading_rate() - yaw_rate).abs() < 1e-15);
        // What −ω_y alone would leave (the fixed point e = τ·b).
        assert!(f.config.time_constant * yaw_rate * sl > 1e-2);
    }

    /// A box at (λ, γ_b) whose shell's centre accelerates: the specific
    /// force R_boxᵀ·(a_f, a_l, g) with the rolling (s ramping at ṡ, C at
    /// R·cos λ·s forward) and the turn's centripetal ψ̇·v_f on the left,
    /// ψ̇ from the body rates. The compensated filter holds the attitude to
    /// rounding (the backward difference is exact for a ramp of v); without
    /// R it reads most of the tilt of the specific force toward the acceleration.
    #[test]
    fn rolling_and_turning_accelerations_are_not_tilt() {
        let (lean, pitch, radius): (f64, f64, f64) = (0.2, -0.3, 0.175);
        let (sl, cl) = f64::sin_cos(lean);
        let (sg, cg) = f64::sin_cos(pitch);
        let specific_force = |a: [f64; 2]| {
            let u = [a[0], cl * a[1] - sl * G, sl * a[1] + cl * G];
            [cg * u[0] + sg * u[2], u[1], -sg * u[0] + cg * u[2]]
        };
        for (spin_accel, yaw_rate) in [(3.0, 0.0), (0.0, 0.4), (-2.0, 0.7)] {
            let body = [yaw_rate * sg * cl, -yaw_rate * sl, yaw_rate * cg * cl];
            let run = |radius: f64| {
                let mut f = AttitudeFilter::new(AttitudeConfig {
                    shell_radius: radius,
                    ..config(0)
                })
                .unwrap();
                f.attitude.lean = lean;
                f.attitude.pitch = pitch;
                let mut worst = 0.0f64;
                for k in 0..600 {
                    // s, the spin about the shaft, from 3 rad/s; C moves at R·cos λ·(s + sin λ·ψ̇).
                    let s = 3.0 + spin_accel * T_SAMPLE * k as f64;
                    let v_f = 0.175 * cl * (s + sl * yaw_rate);
                    let a = [0.175 * cl * spin_accel, yaw_rate * v_f];
                    let r = ImuReading {
                        accel: specific_force(if k == 0 { [0.0, a[1]] } else { a }),
                        gyro: body,
                    };
                    f.update_rolling(&r, |_| s);
                    let e = f.attitude();
                    worst = worst
                        .max((e.lean - lean).abs())
                        .max((e.pitch - pitch).abs());
                }
                (worst, f.attitude())
            };
            let (worst, _) = run(radius);
            assert!(worst < 1e-12, "{spin_accel} {yaw_rate}: {worst}");
            // Without the compensation: the tilt of gravity plus the acceleration.
            let (_, plain) = run(0.0);
            let s_end = 3.0 + spin_accel * T_SAMPLE * 599.0;
            let a = [
                0.175 * cl * spin_accel,
                yaw_rate * 0.175 * cl * (s_end + sl * yaw_rate),
            ];
            let (pitch_acc, lean_acc) = accel_angles(&specific_force(a));
            let moved = (pitch_acc - pitch).abs().max((lean_acc - lean).abs());
            assert!(moved > 1e-2, "{moved}");
            // 600 samples ≫ τ: the plain filter reads most of that tilt (not
            // all: at its wrong attitude the yaw rate leaks into λ̇, γ̇_b).
            let error = (plain.pitch - pitch).abs().max((plain.lean - lean).abs());
            assert!(
                error > 0.5 * moved,
                "{spin_accel} {yaw_rate}: {error} {moved}"
            );
        }
    }

    #[test]
    fn bad_readings_never_give_nan() {
        let mut f = AttitudeFilter::new(config(10)).unwrap();
        for _ in 0..20 {
            f.update(&still(0.1, 0.1, [0.0; 3]));
        }
        let before = f.attitude();
        for bad in [f64::NAN, f64::INFINITY, -f64::INFINITY] {
            let mut r = still(0.1, 0.1, [0.0; 3]);
            r.gyro[1] = bad;
            assert!(f.update(&r).bad_reading);
            let mut r = still(0.1, 0.1, [0.0; 3]);
            r.accel[2] = bad;
            assert!(f.update(&r).bad_reading);
        }
        // All-zero (a disconnected sensor reads 0): gyro-only, finite.
        f.update(&ImuReading::default());
        let a = f.attitude();
        assert_eq!(a.pitch, before.pitch);
        assert!(a.lean.is_finite() && a.pitch.is_finite());
        // Extreme raw values stay finite in f32.
        let m = Mpu6050::<f32>::default_ranges(9.81);
        let mut g = AttitudeFilter::new(AttitudeConfig::new(0.01f32)).unwrap();
        for raw in [[i16::MIN; 7], [i16::MAX; 7], [0; 7]] {
            for _ in 0..200 {
                g.update(&m.reading(&raw));
            }
            let a = g.attitude();
            assert!(a.lean.is_finite() && a.pitch.is_finite() && a.lean_rate.is_finite());
        }
        assert!(AttitudeFilter::new(AttitudeConfig {
            time_constant: f64::NAN,
            ..config(0)
        })
        .is_err());
    }

    #[test]
    fn raw_words_scale_and_map_axes() {
        let mut m = Mpu6050::<f64>::default_ranges(G);
        let r = m.reading(&[0, 0, 16384, 0, 131, 0, -262]);
        assert!((r.accel[2] - G).abs() < 1e-12);
        assert!((r.gyro[0] - 1f64.to_radians()).abs() < 1e-12);
        assert!((r.gyro[2] + 2f64.to_radians()).abs() < 1e-12);
        // Sensor mounted with x and y swapped and y reversed.
        m.axis = [1, 0, 2];
        m.sign = [1.0, -1.0, 1.0];
        let r = m.reading(&[100, 200, 300, 0, 10, 20, 30]);
        assert_eq!(r.accel[0], 200.0 * m.accel_per_lsb);
        assert_eq!(r.accel[1], -100.0 * m.accel_per_lsb);
        assert_eq!(r.gyro[1], -10.0 * m.gyro_per_lsb);
    }
}
