//! The 3D plant's state: 13 numbers.

use super::geometry::{Quat, Vec3, IDENTITY};
use spherebot_core::Lane;

/// Number of numbers in a [`State3d`] as integrated.
pub const STATE3D_LEN: usize = 13;

/// The configuration and the generalised speeds of the 3D plant.
///
/// The generalised speeds are u = (ωx, ωy, ωz, α̇, β̇): the shell's angular
/// velocity in the world frame, then the two joint rates. Rolling without
/// slip makes the centre's velocity v_C = ω × R·ẑ, so C's position is a
/// configuration coordinate with no speed of its own.
///
/// `T` is `f64` for one robot, a lane type for the batch engine's eight.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct State3d<T = f64> {
    /// (x, y) of the shell's centre C on the floor, m.
    pub centre: [T; 2],
    /// The shell's orientation (body → world), a unit quaternion (w, x, y, z).
    pub shell: Quat<T>,
    /// α, the motor angle: the yoke relative to the shell about shell-fixed −ŷ, rad.
    pub motor: T,
    /// β, the servo angle: the pendulum relative to the yoke about yoke-fixed +x̂, rad.
    pub servo: T,
    /// ω, the shell's angular velocity in the world frame, rad/s.
    pub omega: Vec3<T>,
    /// α̇, rad/s.
    pub motor_rate: T,
    /// β̇, rad/s.
    pub servo_rate: T,
}

impl State3d {
    /// At rest at the origin, upright, heading +x, pendulum hanging.
    pub const REST: State3d = State3d {
        centre: [0.0; 2],
        shell: IDENTITY,
        motor: 0.0,
        servo: 0.0,
        omega: [0.0; 3],
        motor_rate: 0.0,
        servo_rate: 0.0,
    };

    /// `true` when every number is finite.
    pub fn is_finite(&self) -> bool {
        self.to_array().iter().all(|v| v.is_finite())
    }
}

impl<T: Lane> State3d<T> {
    /// The state as the integrator's vector:
    /// (Cx, Cy, qw, qx, qy, qz, α, β, ωx, ωy, ωz, α̇, β̇).
    pub fn to_array(&self) -> [T; STATE3D_LEN] {
        let q = self.shell;
        let w = self.omega;
        [
            self.centre[0],
            self.centre[1],
            q[0],
            q[1],
            q[2],
            q[3],
            self.motor,
            self.servo,
            w[0],
            w[1],
            w[2],
            self.motor_rate,
            self.servo_rate,
        ]
    }

    /// The inverse of [`State3d::to_array`].
    pub fn from_array(a: &[T; STATE3D_LEN]) -> Self {
        Self {
            centre: [a[0], a[1]],
            shell: [a[2], a[3], a[4], a[5]],
            motor: a[6],
            servo: a[7],
            omega: [a[8], a[9], a[10]],
            motor_rate: a[11],
            servo_rate: a[12],
        }
    }

    /// The generalised speeds u = (ωx, ωy, ωz, α̇, β̇).
    pub fn speeds(&self) -> [T; 5] {
        [
            self.omega[0],
            self.omega[1],
            self.omega[2],
            self.motor_rate,
            self.servo_rate,
        ]
    }
}
