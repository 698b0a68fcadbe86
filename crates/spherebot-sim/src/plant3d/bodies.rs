//! The three rigid bodies of the robot and their mass properties.
//!
//! Frames at rest (the robot upright, heading +x): x̂ forward, ŷ left along
//! the main shaft, ẑ up, origin at the shell's centre C. The shell carries
//! the shaft (shell-fixed ŷ); the yoke (the box) turns on it about −ŷ (motor
//! joint, angle α); the pendulum turns on the yoke about yoke-fixed +x̂
//! (servo joint, angle β). Each body's inertia tensor is about its own centre
//! of mass, in its own frame.

use super::geometry::{Mat3, Vec3};
use spherebot_core::RobotParams;

/// Mass, centre of mass and inertia tensor of one rigid body (`T`: `f64`,
/// or lanes of the batch engine's robots).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Body<T = f64> {
    /// Mass, kg.
    pub mass: T,
    /// Centre of mass in the body's frame, m (from C for the shell and the
    /// yoke, from the servo pivot for the pendulum).
    pub centre_of_mass: Vec3<T>,
    /// Inertia tensor about the centre of mass, in the body's frame, kg·m².
    pub inertia: Mat3<T>,
}

impl Body {
    /// A body with no mass (the paper's massless yoke).
    pub const MASSLESS: Body = Body {
        mass: 0.0,
        centre_of_mass: [0.0; 3],
        inertia: [[0.0; 3]; 3],
    };

    /// A diagonal inertia tensor diag(ixx, iyy, izz).
    pub fn diagonal(ixx: f64, iyy: f64, izz: f64) -> Mat3 {
        [[ixx, 0.0, 0.0], [0.0, iyy, 0.0], [0.0, 0.0, izz]]
    }
}

/// The robot's bodies: shell, yoke (box) and pendulum, with the geometry the
/// joints and the contact need (`T` as for [`Body`]).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Bodies<T = f64> {
    /// R, the shell's radius, m.
    pub radius: T,
    /// g, m/s².
    pub gravity: T,
    /// The shell, Ms. A centre-of-mass offset produces an eccentric torque
    /// physically (along ŷ it is the paper's Ξx = Ms·g·|offset| at rest).
    pub shell: Body<T>,
    /// The yoke (the box) on the main shaft: the motor's rotor side.
    pub yoke: Body<T>,
    /// The pendulum, mp, on the servo joint.
    pub pendulum: Body<T>,
    /// The servo pivot in the yoke's frame, m (the paper: at C).
    pub servo_pivot: Vec3<T>,
}

impl Bodies {
    /// The paper's idealisation of section 2.2, for which the 3D plant
    /// reduces to (5)/(11): a thin shell (inertia 2/3·Ms·R² about every axis,
    /// centre of mass at C), a massless yoke, and a point-mass pendulum mp at
    /// distance l below the servo pivot, which sits at C.
    pub fn paper(p: &RobotParams<f64>) -> Self {
        let j = 2.0 / 3.0 * p.shell_mass * p.shell_radius * p.shell_radius;
        Self {
            radius: p.shell_radius,
            gravity: p.gravity,
            shell: Body {
                mass: p.shell_mass,
                centre_of_mass: [0.0; 3],
                inertia: Body::diagonal(j, j, j),
            },
            yoke: Body::MASSLESS,
            pendulum: Body {
                mass: p.pendulum_mass,
                centre_of_mass: [0.0, 0.0, -p.pendulum_length],
                inertia: [[0.0; 3]; 3],
            },
            servo_pivot: [0.0; 3],
        }
    }

    /// Rejects values the dynamics cannot use, naming the field as in a
    /// scenario's `[robot.inertia]` table.
    pub fn validate(&self) -> Result<(), String> {
        let finite = |name: &str, v: f64| {
            if v.is_finite() {
                Ok(())
            } else {
                Err(format!("`{name}` must be finite"))
            }
        };
        let positive = |name: &str, v: f64| {
            finite(name, v)?;
            if v > 0.0 {
                Ok(())
            } else {
                Err(format!("`{name}` must be positive"))
            }
        };
        positive("shell_radius", self.radius)?;
        positive("gravity", self.gravity)?;
        for (name, b) in [
            ("shell", &self.shell),
            ("yoke", &self.yoke),
            ("pendulum", &self.pendulum),
        ] {
            finite(&format!("{name}_mass"), b.mass)?;
            if b.mass < 0.0 {
                return Err(format!("`{name}_mass` must not be negative"));
            }
            for v in b.centre_of_mass {
                finite(&format!("{name}_centre_of_mass"), v)?;
            }
            let i = &b.inertia;
            for row in i {
                for &v in row {
                    finite(&format!("{name}_inertia"), v)?;
                }
            }
            if (i[0][1] - i[1][0]).abs() > 0.0
                || (i[0][2] - i[2][0]).abs() > 0.0
                || (i[1][2] - i[2][1]).abs() > 0.0
            {
                return Err(format!("`{name}_inertia` must be symmetric"));
            }
            if !positive_semidefinite(i) {
                return Err(format!(
                    "`{name}_inertia` must be positive semi-definite (principal moments obey the triangle inequality)"
                ));
            }
        }
        positive("shell_mass", self.shell.mass)?;
        positive("pendulum_mass", self.pendulum.mass)?;
        for v in self.servo_pivot {
            finite("servo_pivot", v)?;
        }
        // Everything hangs inside the shell: a centre of mass or pivot on
        // or beyond it is a typo (1e300), not a robot.
        let norm = |v: Vec3| (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt();
        for (name, v) in [
            ("shell_centre_of_mass", self.shell.centre_of_mass),
            ("yoke_centre_of_mass", self.yoke.centre_of_mass),
            ("servo_pivot", self.servo_pivot),
        ] {
            if norm(v) >= self.radius {
                return Err(format!(
                    "`{name}` must lie inside the shell (|offset| = {} m, shell_radius = {} m)",
                    norm(v),
                    self.radius
                ));
            }
        }
        let reach = norm(self.servo_pivot) + norm(self.pendulum.centre_of_mass);
        if reach >= self.radius {
            return Err(format!(
                "the pendulum must swing inside the shell (|servo_pivot| + its centre of mass = {reach} m, shell_radius = {} m)",
                self.radius
            ));
        }
        if self.shell.inertia[0][0] <= 0.0
            || self.shell.inertia[1][1] <= 0.0
            || self.shell.inertia[2][2] <= 0.0
        {
            return Err("`shell_inertia` must be positive definite".into());
        }
        Ok(())
    }
}

/// The numbers of a [`Bodies`] in one array (the batch engine gathers them
/// into lanes): R, g, then each body's mass, centre of mass and inertia
/// (row by row), then the servo pivot.
pub const BODIES_LEN: usize = 2 + 3 * 13 + 3;

impl<T: Copy> Bodies<T> {
    /// The numbers in [`BODIES_LEN`]'s order.
    pub fn to_flat(&self) -> [T; BODIES_LEN] {
        let mut out = [self.radius; BODIES_LEN];
        out[1] = self.gravity;
        for (b, body) in [&self.shell, &self.yoke, &self.pendulum].iter().enumerate() {
            let o = 2 + 13 * b;
            out[o] = body.mass;
            out[o + 1..o + 4].copy_from_slice(&body.centre_of_mass);
            for r in 0..3 {
                out[o + 4 + 3 * r..o + 7 + 3 * r].copy_from_slice(&body.inertia[r]);
            }
        }
        out[41..44].copy_from_slice(&self.servo_pivot);
        out
    }

    /// The inverse of [`Bodies::to_flat`].
    pub fn from_flat(a: &[T; BODIES_LEN]) -> Self {
        let body = |b: usize| {
            let o = 2 + 13 * b;
            Body {
                mass: a[o],
                centre_of_mass: [a[o + 1], a[o + 2], a[o + 3]],
                inertia: core::array::from_fn(|r| core::array::from_fn(|c| a[o + 4 + 3 * r + c])),
            }
        };
        Bodies {
            radius: a[0],
            gravity: a[1],
            shell: body(0),
            yoke: body(1),
            pendulum: body(2),
            servo_pivot: [a[41], a[42], a[43]],
        }
    }
}

/// Sylvester's criterion for semi-definiteness on a symmetric 3×3 matrix
/// (all principal minors ≥ 0), plus the triangle inequality of a physical
/// inertia tensor's diagonal.
fn positive_semidefinite(i: &Mat3) -> bool {
    let m1 = [i[0][0], i[1][1], i[2][2]];
    let m2 = [
        i[0][0] * i[1][1] - i[0][1] * i[1][0],
        i[0][0] * i[2][2] - i[0][2] * i[2][0],
        i[1][1] * i[2][2] - i[1][2] * i[2][1],
    ];
    let det = i[0][0] * (i[1][1] * i[2][2] - i[1][2] * i[2][1])
        - i[0][1] * (i[1][0] * i[2][2] - i[1][2] * i[2][0])
        + i[0][2] * (i[1][0] * i[2][1] - i[1][1] * i[2][0]);
    let tol = 1e-12 * (m1[0] + m1[1] + m1[2]).abs();
    let triangle = m1[0] <= m1[1] + m1[2] + tol
        && m1[1] <= m1[0] + m1[2] + tol
        && m1[2] <= m1[0] + m1[1] + tol;
    m1.iter().all(|&v| v >= 0.0)
        && m2.iter().all(|&v| v >= -tol * tol)
        && det >= -tol * tol * tol
        && triangle
}
