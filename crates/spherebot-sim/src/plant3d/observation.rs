//! From the 3D state to the paper's x1..x8, to what the robot's sensors
//! read, and back from x1..x8 to an initial 3D state.
//!
//! World-frame definitions (docs/PLANT3D.md): x5 = θ and x1 = φ are rolling
//! coordinates, the centre's displacement over R along +x and +y, and x6, x2
//! their rates; x7 = γ and x3 = ζ are the angles from the vertical of the
//! pendulum rod's projections on the world's x–z and y–z planes, x8, x4
//! their rates. For pure fore/aft or pure sideways motion these are exactly
//! the angles of (5)/(11).

use super::dynamics::{Frames, Kane, Plant3d};
use super::geometry::*;
use super::state::State3d;
use spherebot_core::{Lane, State};

/// The attitude of the main shaft: what an attitude filter on the box yields.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ShaftAttitude<T = f64> {
    /// λ, the shaft's tilt out of the horizontal (positive: the left end
    /// down, as φ > 0 rolls it), rad.
    pub tilt: T,
    /// λ̇, rad/s.
    pub tilt_rate: T,
    /// ψ, the heading: the direction ⟂ the shaft's horizontal projection,
    /// from +x towards +y, rad.
    pub heading: T,
    /// ψ̇, rad/s.
    pub heading_rate: T,
}

/// What an IMU fixed to the box (the yoke) reads.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ImuReading {
    /// The box's angular velocity in the box's frame, rad/s.
    pub gyro: Vec3,
    /// Specific force a − g⃗ at the IMU, in the box's frame, m/s².
    pub specific_force: Vec3,
    /// The shaft's attitude (tilt and heading, with rates).
    pub shaft: ShaftAttitude,
    /// σ, the box's pitch about the shaft from the vertical, rad (γ in pure fore/aft motion).
    pub pitch: f64,
}

/// The joint encoders: the motor's α and the servo's β, with rates.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Encoders {
    /// α, rad.
    pub motor: f64,
    /// α̇, rad/s.
    pub motor_rate: f64,
    /// β, rad.
    pub servo: f64,
    /// β̇, rad/s.
    pub servo_rate: f64,
}

/// The angle of a projection from the vertical and its rate: atan2(a, −z)
/// for a rod direction with components a (x or y) and z, and rates ȧ, ż.
#[inline(always)]
fn projected_angle<T: Lane>(a: T, z: T, ad: T, zd: T) -> (T, T) {
    let angle = a.atan2_each(-z);
    let rate = (zd * a - ad * z) / (a * a + z * z);
    (angle, rate)
}

/// The pendulum rod's direction (pivot → mass, the pendulum's −ẑ) and its rate.
#[inline(always)]
fn rod<T: Lane>(fr: &Frames<T>) -> (Vec3<T>, Vec3<T>) {
    let rod = scale(T::splat(-1.0), column(&fr.pendulum, 2));
    (rod, cross(fr.pendulum_rate, rod))
}

impl<T: Lane> Kane<'_, T> {
    /// [`Plant3d::paper_state`] from the frames at `s`.
    #[inline(always)]
    pub fn paper_state_from(&self, s: &State3d<T>, fr: &Frames<T>) -> [T; 8] {
        let r = self.bodies.radius;
        let (rod, rod_rate) = rod(fr);
        let (zeta, zeta_rate) = projected_angle(rod[1], rod[2], rod_rate[1], rod_rate[2]);
        let (gamma, gamma_rate) = projected_angle(rod[0], rod[2], rod_rate[0], rod_rate[2]);
        [
            s.centre[1] / r,
            fr.centre_velocity[1] / r,
            zeta,
            zeta_rate,
            s.centre[0] / r,
            fr.centre_velocity[0] / r,
            gamma,
            gamma_rate,
        ]
    }

    /// [`Plant3d::shaft_attitude`] from the frames at `s`.
    #[inline(always)]
    pub fn shaft_attitude_from(&self, s: &State3d<T>, fr: &Frames<T>) -> ShaftAttitude<T> {
        let shaft = column(&fr.shell, 1);
        let sd = cross(s.omega, shaft);
        let horizontal = (shaft[0] * shaft[0] + shaft[1] * shaft[1]).sqrt_each();
        ShaftAttitude {
            tilt: (-shaft[2]).atan2_each(horizontal),
            tilt_rate: -sd[2] / horizontal,
            heading: (-shaft[0]).atan2_each(shaft[1]),
            heading_rate: (shaft[0] * sd[1] - sd[0] * shaft[1]) / (horizontal * horizontal),
        }
    }
}

impl Plant3d {
    /// x1..x8 in the world-frame definitions (module docs).
    pub fn paper_state(&self, s: &State3d) -> State<f64> {
        let k = self.kane();
        k.paper_state_from(s, &k.frames(s))
    }

    /// The shaft's tilt and heading with rates.
    pub fn shaft_attitude(&self, s: &State3d) -> ShaftAttitude {
        let k = self.kane();
        k.shaft_attitude_from(s, &k.frames(s))
    }

    /// The box's pitch σ about the shaft: the angle of the box's −ẑ from the
    /// steepest downward direction perpendicular to the shaft, positive forward.
    pub fn box_pitch(&self, s: &State3d) -> f64 {
        let fr = self.frames(s);
        let shaft = column(&fr.shell, 1);
        let down = [0.0, 0.0, -1.0];
        let n = sub(down, scale(dot(down, shaft), shaft));
        let n = scale(1.0 / norm(n), n);
        let forward = cross(n, shaft);
        let d = scale(-1.0, column(&fr.yoke, 2));
        dot(d, forward).atan2(dot(d, n))
    }

    /// The box IMU at `imu` (box frame, m from C), the torques and
    /// disturbances acting (the specific force needs the accelerations).
    pub fn imu(
        &self,
        s: &State3d,
        imu: Vec3,
        torque: [f64; 2],
        disturbance: [f64; 2],
    ) -> ImuReading {
        let fr = self.frames(s);
        let ud = self.accelerations(s, torque, disturbance);
        let r = self.bodies.radius;
        let a_c = [r * ud[1], -r * ud[0], 0.0];
        let eps = add(
            add([ud[0], ud[1], ud[2]], scale(ud[3], fr.motor_axis)),
            scale(s.motor_rate, cross(s.omega, fr.motor_axis)),
        );
        let d = mat_vec(&fr.yoke, imu);
        let a = add(
            add(a_c, cross(eps, d)),
            cross(fr.yoke_rate, cross(fr.yoke_rate, d)),
        );
        let f = add(a, [0.0, 0.0, self.bodies.gravity]);
        ImuReading {
            gyro: mat_t_vec(&fr.yoke, fr.yoke_rate),
            specific_force: mat_t_vec(&fr.yoke, f),
            shaft: self.shaft_attitude(s),
            pitch: self.box_pitch(s),
        }
    }

    /// The encoders.
    pub fn encoders(&self, s: &State3d) -> Encoders {
        Encoders {
            motor: s.motor,
            motor_rate: s.motor_rate,
            servo: s.servo,
            servo_rate: s.servo_rate,
        }
    }

    /// x1..x8 as the robot can form them from its IMU and encoders: x1, x2
    /// the shaft's tilt λ and its rate (not the rolling coordinate); x5 the
    /// shell's turn about the shaft by odometry, α − σ, and x6 = α̇ − (gyro
    /// about the motor axis), the shell's spin about its shaft; x3, x4, x7,
    /// x8 the rod's projections from the box attitude and β, as in
    /// [`Plant3d::paper_state`]. Equal to it in pure fore/aft motion and,
    /// for x1, while the roll angle Ω·t stays small (the coning of
    /// docs/PLANT3D.md).
    pub fn sensed_state(&self, s: &State3d) -> State<f64> {
        let mut x = self.paper_state(s);
        let fr = self.frames(s);
        let att = self.shaft_attitude(s);
        x[0] = att.tilt;
        x[1] = att.tilt_rate;
        x[4] = s.motor - self.box_pitch(s);
        x[5] = s.motor_rate - dot(fr.yoke_rate, fr.motor_axis);
        x
    }

    /// [`Plant3d::sensed_state`] with the pendulum's angles taken in the
    /// heading frame instead of the world's: x3, x4 (x7, x8) the angles from
    /// the vertical of the rod's projections on the vertical plane through
    /// the shaft (the heading), and their rates. That is what the box IMU's
    /// attitude (which has no heading) and β give. Under a heading ψ the
    /// world-frame x3 also carries the forward lean, ≈ γ·sin ψ
    /// (docs/PLANT3D.md, "Why exact states lose the balance").
    pub fn heading_frame_state(&self, s: &State3d) -> State<f64> {
        let mut x = self.sensed_state(s);
        let fr = self.frames(s);
        let att = self.shaft_attitude(s);
        let (sin, cos) = att.heading.sin_cos();
        let (rod, rod_rate) = rod(&fr);
        // Rz(−ψ) r and its rate, the frame turning at ψ̇ about ẑ.
        let rot = |v: Vec3| [cos * v[0] + sin * v[1], -sin * v[0] + cos * v[1], v[2]];
        let r = rot(rod);
        let rr = rot(rod_rate);
        let rd = [
            rr[0] + att.heading_rate * r[1],
            rr[1] - att.heading_rate * r[0],
            rr[2],
        ];
        let (zeta, zeta_rate) = projected_angle(r[1], r[2], rd[1], rd[2]);
        let (gamma, gamma_rate) = projected_angle(r[0], r[2], rd[0], rd[2]);
        x[2] = zeta;
        x[3] = zeta_rate;
        x[6] = gamma;
        x[7] = gamma_rate;
        x
    }

    /// The 3D state whose [`Plant3d::paper_state`] is `x`, with the robot
    /// heading +x and not spinning (ωz = 0): the centre at (R·x5, R·x1) (the
    /// origin for x1 = x5 = 0), the shell turned by x5 about ŷ and then
    /// rolled sideways by x1 about −x̂ (so the shaft's tilt is x1), the
    /// joints set so that the rod's projections are x3, x7 with rates x4, x8.
    pub fn initial_state(&self, x: &State<f64>) -> Result<State3d, String> {
        if let Some(i) = x.iter().position(|v| !v.is_finite()) {
            return Err(format!("x{} must be finite", i + 1));
        }
        for (i, name) in [(2, "x3"), (6, "x7")] {
            if x[i].abs() >= core::f64::consts::FRAC_PI_2 {
                return Err(format!("{name} must lie in (-pi/2, pi/2)"));
            }
        }
        let r = self.bodies.radius;
        let shell = quat_mul(
            quat_axis_angle([-1.0, 0.0, 0.0], x[0]),
            quat_axis_angle([0.0, 1.0, 0.0], x[4]),
        );
        let rs = quat_to_mat(shell);
        let (tz, tg) = (x[2].tan(), x[6].tan());
        let n = [tg, tz, -1.0];
        let len = norm(n);
        let rod = scale(1.0 / len, n);
        let rb = mat_t_vec(&rs, rod);
        let servo = rb[1].clamp(-1.0, 1.0).asin();
        let motor = rb[0].atan2(-rb[2]);
        let omega = [-x[1], x[5], 0.0];
        let mut s = State3d {
            centre: [r * x[4], r * x[0]],
            shell,
            motor,
            servo,
            omega,
            motor_rate: 0.0,
            servo_rate: 0.0,
        };
        // ṙ − ω×r = α̇ (a₁×r) + β̇ (a₂×r), solved in least squares (exact:
        // both sides lie in the plane ⟂ r).
        let fr = self.frames(&s);
        let nd = [
            x[7] / (x[6].cos() * x[6].cos()),
            x[3] / (x[2].cos() * x[2].cos()),
            0.0,
        ];
        let rod_rate = scale(1.0 / len, sub(nd, scale(dot(rod, nd), rod)));
        let rhs = sub(rod_rate, cross(omega, rod));
        let c1 = cross(fr.motor_axis, rod);
        let c2 = cross(fr.servo_axis, rod);
        let (m11, m12, m22) = (dot(c1, c1), dot(c1, c2), dot(c2, c2));
        let (b1, b2) = (dot(c1, rhs), dot(c2, rhs));
        let det = m11 * m22 - m12 * m12;
        if det.is_nan() || det <= 1e-12 * m11 * m22 {
            return Err(
                "the pendulum lies along the shaft: x3, x7 do not fix the joint rates".into(),
            );
        }
        s.motor_rate = (b1 * m22 - b2 * m12) / det;
        s.servo_rate = (m11 * b2 - m12 * b1) / det;
        Ok(s)
    }
}
