//! Kane's equations of the shell–yoke–pendulum chain rolling without slip.
//!
//! Generalised speeds u = (ωx, ωy, ωz, α̇, β̇). For every body i with mass mᵢ,
//! world inertia Iᵢ, angular velocity Ωᵢ and centre-of-mass velocity vᵢ, the
//! partial velocities are Wᵢₖ = ∂Ωᵢ/∂uₖ and Vᵢₖ = ∂vᵢ/∂uₖ, and the
//! accelerations split as aᵢ = Σₖ Vᵢₖ u̇ₖ + āᵢ, Ω̇ᵢ = Σₖ Wᵢₖ u̇ₖ + ε̄ᵢ. Kane's
//! equations Fₖ + F*ₖ = 0 become M u̇ = f with
//!
//! ```text
//! Mₖₗ = Σᵢ mᵢ Vᵢₖ·Vᵢₗ + Wᵢₖ·Iᵢ Wᵢₗ
//! fₖ  = Σᵢ Vᵢₖ·(Fᵢ − mᵢ āᵢ) + Wᵢₖ·(Tᵢ − Iᵢ ε̄ᵢ − Ωᵢ × IᵢΩᵢ) + Qₖ
//! ```
//!
//! The contact point has zero velocity (rolling without slip), so the contact
//! force has zero partial velocities and drops out; the joint torques are
//! equal-and-opposite pairs about the current joint axes, whose partial
//! powers cancel except on their own joint: Q = (Ξ couple on the shell, τy, τx).
//! See docs/PLANT3D.md for the derivation.

// Index loops read as the index notation of the equations above.
#![allow(clippy::needless_range_loop)]

use super::bodies::{Bodies, Body};
use super::contact::{Contact, ContactOf};
use super::geometry::*;
use super::state::{State3d, STATE3D_LEN};
use spherebot_core::Lane;

/// Number of generalised speeds.
pub const SPEEDS: usize = 5;

/// The 3D plant: bodies, contact and joint friction.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Plant3d {
    /// The bodies and the geometry.
    pub bodies: Bodies,
    /// The floor.
    pub contact: Contact,
    /// Viscous joint friction (motor, servo), N·m·s/rad: −b·α̇ and −b·β̇.
    pub joint_friction: [f64; 2],
}

/// Positions and velocities of every frame at one state (world frame).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Frames<T = f64> {
    /// The shell's rotation matrix.
    pub shell: Mat3<T>,
    /// The yoke's rotation matrix, shell · Rot(−ŷ, α).
    pub yoke: Mat3<T>,
    /// The pendulum's rotation matrix, yoke · Rot(x̂, β).
    pub pendulum: Mat3<T>,
    /// The motor axis a₁ = shell-fixed −ŷ.
    pub motor_axis: Vec3<T>,
    /// The servo axis a₂ = yoke-fixed +x̂.
    pub servo_axis: Vec3<T>,
    /// The shell's angular velocity ω.
    pub shell_rate: Vec3<T>,
    /// The yoke's angular velocity ω + α̇a₁.
    pub yoke_rate: Vec3<T>,
    /// The pendulum's angular velocity ω + α̇a₁ + β̇a₂.
    pub pendulum_rate: Vec3<T>,
    /// The centre's velocity v_C = ω × Rẑ.
    pub centre_velocity: Vec3<T>,
    /// Shell centre of mass − C.
    pub shell_offset: Vec3<T>,
    /// Yoke centre of mass − C.
    pub yoke_offset: Vec3<T>,
    /// Servo pivot − C.
    pub pivot_offset: Vec3<T>,
    /// Pendulum centre of mass − servo pivot.
    pub pendulum_offset: Vec3<T>,
}

/// One body's share of the equations: partial velocities and bias accelerations.
struct Share<'a, T> {
    body: &'a Body<T>,
    rotation: &'a Mat3<T>,
    rate: Vec3<T>,
    lin: [Vec3<T>; SPEEDS],
    ang: [Vec3<T>; SPEEDS],
    lin_bias: Vec3<T>,
    ang_bias: Vec3<T>,
}

/// The 3D plant's equations on numbers of type `T`: `f64` for one robot
/// ([`Plant3d`]'s methods call these), a lane type for the batch engine's
/// eight robots at once, each lane its own bodies and floor. The same
/// operations in the same order for either, so a lane is the scalar
/// plant up to its transcendentals (`sin`, `cos`, `atan2`).
#[derive(Clone, Copy)]
pub struct Kane<'a, T: Lane> {
    /// The bodies.
    pub bodies: &'a Bodies<T>,
    /// The floor.
    pub contact: ContactOf<T>,
    /// Viscous joint friction (motor, servo), N·m·s/rad.
    pub joint_friction: [T; 2],
}

impl Plant3d {
    /// The paper's idealised robot ([`Bodies::paper`]) on a hard floor, no joint friction.
    pub fn paper(p: &spherebot_core::RobotParams<f64>) -> Self {
        Self {
            bodies: Bodies::paper(p),
            contact: Contact::default(),
            joint_friction: [0.0; 2],
        }
    }

    /// Rejects parameters the dynamics cannot use, naming the key.
    pub fn validate(&self) -> Result<(), String> {
        self.bodies.validate()?;
        self.contact.validate()?;
        for (name, b) in [
            ("motor_friction", self.joint_friction[0]),
            ("servo_friction", self.joint_friction[1]),
        ] {
            if !(b.is_finite() && b >= 0.0) {
                return Err(format!("`{name}` must be finite and not negative"));
            }
        }
        Ok(())
    }

    /// The generic equations of this plant on `f64`.
    #[inline(always)]
    pub fn kane(&self) -> Kane<'_, f64> {
        Kane {
            bodies: &self.bodies,
            contact: self.contact.numbers(),
            joint_friction: self.joint_friction,
        }
    }

    /// The frames and velocities at `s`.
    pub fn frames(&self, s: &State3d) -> Frames {
        self.kane().frames(s)
    }

    /// The mass matrix M and the right-hand side f of M u̇ = f at `s`, with
    /// `torque` = (τx servo, τy motor) and `disturbance` = (Ξx, Ξy).
    pub fn equations(
        &self,
        s: &State3d,
        torque: [f64; 2],
        disturbance: [f64; 2],
    ) -> ([[f64; SPEEDS]; SPEEDS], [f64; SPEEDS]) {
        self.kane().equations(s, torque, disturbance)
    }

    /// u̇ = (ω̇, α̈, β̈) at `s`; NaN when the mass matrix is singular (a
    /// massless yoke with the pendulum along the shaft).
    pub fn accelerations(
        &self,
        s: &State3d,
        torque: [f64; 2],
        disturbance: [f64; 2],
    ) -> [f64; SPEEDS] {
        self.kane().accelerations(s, torque, disturbance)
    }

    /// The time derivative of the integrator's vector (see [`State3d::to_array`]).
    pub fn derivative(
        &self,
        x: &[f64; STATE3D_LEN],
        torque: [f64; 2],
        disturbance: [f64; 2],
    ) -> [f64; STATE3D_LEN] {
        self.kane().derivative(x, torque, disturbance)
    }

    /// One classical RK4 step of `h` with the torques and disturbances held,
    /// the quaternion renormalised afterwards.
    pub fn step(&self, s: &State3d, h: f64, torque: [f64; 2], disturbance: [f64; 2]) -> State3d {
        let x = crate::integrator::rk4_step(0.0, &s.to_array(), h, |_, x| {
            self.derivative(x, torque, disturbance)
        });
        let mut next = State3d::from_array(&x);
        next.shell = quat_normalize(next.shell);
        next
    }

    /// [`Plant3d::step`] from time `t` with the disturbance `xi(t)`
    /// evaluated at RK4's stage times (a ramp in Ξ is integrated as such).
    pub fn step_varying(
        &self,
        s: &State3d,
        t: f64,
        h: f64,
        torque: [f64; 2],
        xi: &dyn Fn(f64) -> [f64; 2],
    ) -> State3d {
        let mut cached = (f64::NAN, [0.0; 2]);
        let x = crate::integrator::rk4_step(t, &s.to_array(), h, |t, x| {
            if t != cached.0 {
                cached = (t, xi(t));
            }
            self.derivative(x, torque, cached.1)
        });
        let mut next = State3d::from_array(&x);
        next.shell = quat_normalize(next.shell);
        next
    }

    /// Kinetic energy T = Σ ½mᵢ|vᵢ|² + ½Ωᵢ·IᵢΩᵢ, J.
    pub fn kinetic_energy(&self, s: &State3d) -> f64 {
        let fr = self.frames(s);
        let v = fr.centre_velocity;
        let parts = [
            (
                &self.bodies.shell,
                &fr.shell,
                fr.shell_rate,
                add(v, cross(fr.shell_rate, fr.shell_offset)),
            ),
            (
                &self.bodies.yoke,
                &fr.yoke,
                fr.yoke_rate,
                add(v, cross(fr.yoke_rate, fr.yoke_offset)),
            ),
            (
                &self.bodies.pendulum,
                &fr.pendulum,
                fr.pendulum_rate,
                add(
                    add(v, cross(fr.yoke_rate, fr.pivot_offset)),
                    cross(fr.pendulum_rate, fr.pendulum_offset),
                ),
            ),
        ];
        parts
            .iter()
            .map(|(b, rot, o, vel)| {
                let i = rotate_tensor(rot, &b.inertia);
                0.5 * b.mass * dot(*vel, *vel) + 0.5 * dot(*o, mat_vec(&i, *o))
            })
            .sum()
    }

    /// Potential energy Σ mᵢ g zᵢ with z measured from C's height, J.
    pub fn potential_energy(&self, s: &State3d) -> f64 {
        let fr = self.frames(s);
        let b = &self.bodies;
        b.gravity
            * (b.shell.mass * fr.shell_offset[2]
                + b.yoke.mass * fr.yoke_offset[2]
                + b.pendulum.mass * (fr.pivot_offset[2] + fr.pendulum_offset[2]))
    }

    /// Mechanical energy T + V, J. With τ = Ξ = 0 and no joint friction it is
    /// conserved; otherwise its rate is τy·α̇ + τx·β̇ + (Ξ couple)·ω − friction.
    pub fn energy(&self, s: &State3d) -> f64 {
        self.kinetic_energy(s) + self.potential_energy(s)
    }

    /// The power of everything but gravity at `s`: joint torques, joint
    /// friction and the Ξ couples, W (the rate of [`Plant3d::energy`]).
    pub fn power(&self, s: &State3d, torque: [f64; 2], disturbance: [f64; 2]) -> f64 {
        let fr = self.frames(s);
        let couple =
            self.contact
                .disturbance_couple(scale(-1.0, fr.motor_axis), s.omega, disturbance);
        let b = self.joint_friction;
        (torque[1] - b[0] * s.motor_rate) * s.motor_rate
            + (torque[0] - b[1] * s.servo_rate) * s.servo_rate
            + dot(couple, s.omega)
    }
}

impl<T: Lane> Kane<'_, T> {
    /// The frames and velocities at `s`.
    pub fn frames(&self, s: &State3d<T>) -> Frames<T> {
        let b = self.bodies;
        let zero = T::splat(0.0);
        let shell = quat_to_mat(s.shell);
        let yoke = mat_mul(&shell, &rot_neg_y(s.motor));
        let pendulum = mat_mul(&yoke, &rot_x(s.servo));
        let motor_axis = scale(T::splat(-1.0), column(&shell, 1));
        let servo_axis = column(&yoke, 0);
        let w = s.omega;
        let yoke_rate = add(w, scale(s.motor_rate, motor_axis));
        let pendulum_rate = add(yoke_rate, scale(s.servo_rate, servo_axis));
        Frames {
            shell,
            yoke,
            pendulum,
            motor_axis,
            servo_axis,
            shell_rate: w,
            yoke_rate,
            pendulum_rate,
            centre_velocity: [b.radius * w[1], -b.radius * w[0], zero],
            shell_offset: mat_vec(&shell, b.shell.centre_of_mass),
            yoke_offset: mat_vec(&yoke, b.yoke.centre_of_mass),
            pivot_offset: mat_vec(&yoke, b.servo_pivot),
            pendulum_offset: mat_vec(&pendulum, b.pendulum.centre_of_mass),
        }
    }

    /// The mass matrix M and the right-hand side f of M u̇ = f at `s`, with
    /// `torque` = (τx servo, τy motor) and `disturbance` = (Ξx, Ξy).
    pub fn equations(
        &self,
        s: &State3d<T>,
        torque: [T; 2],
        disturbance: [T; 2],
    ) -> ([[T; SPEEDS]; SPEEDS], [T; SPEEDS]) {
        let fr = self.frames(s);
        let r = self.bodies.radius;
        // ∂v_C/∂u: e_k × Rẑ.
        let (zero, one) = (T::splat(0.0), T::splat(1.0));
        let z = [zero; 3];
        let vc = [[zero, -r, zero], [r, zero, zero], z, z, z];
        let ex = [[one, zero, zero], [zero, one, zero], [zero, zero, one]];
        let ang_shell = [ex[0], ex[1], ex[2], z, z];
        let ang_yoke = [ex[0], ex[1], ex[2], fr.motor_axis, z];
        let ang_pend = [ex[0], ex[1], ex[2], fr.motor_axis, fr.servo_axis];
        let lin = |ang: &[Vec3<T>; SPEEDS], d: Vec3<T>| -> [Vec3<T>; SPEEDS] {
            core::array::from_fn(|k| add(vc[k], cross(ang[k], d)))
        };
        let w = fr.shell_rate;
        let wy = fr.yoke_rate;
        let wp = fr.pendulum_rate;
        // Bias angular accelerations: the joint axes turn with their bodies.
        let eps_y = scale(s.motor_rate, cross(w, fr.motor_axis));
        let eps_p = add(eps_y, scale(s.servo_rate, cross(wy, fr.servo_axis)));
        let centripetal = |o: Vec3<T>, d: Vec3<T>| cross(o, cross(o, d));
        let d_s = fr.shell_offset;
        let d_y = fr.yoke_offset;
        let d_v = fr.pivot_offset;
        let d_pc = fr.pendulum_offset;
        let lin_pend: [Vec3<T>; SPEEDS] = core::array::from_fn(|k| {
            add(
                add(vc[k], cross(ang_yoke[k], d_v)),
                cross(ang_pend[k], d_pc),
            )
        });
        let shares = [
            Share {
                body: &self.bodies.shell,
                rotation: &fr.shell,
                rate: w,
                lin: lin(&ang_shell, d_s),
                ang: ang_shell,
                lin_bias: centripetal(w, d_s),
                ang_bias: z,
            },
            Share {
                body: &self.bodies.yoke,
                rotation: &fr.yoke,
                rate: wy,
                lin: lin(&ang_yoke, d_y),
                ang: ang_yoke,
                lin_bias: add(cross(eps_y, d_y), centripetal(wy, d_y)),
                ang_bias: eps_y,
            },
            Share {
                body: &self.bodies.pendulum,
                rotation: &fr.pendulum,
                rate: wp,
                lin: lin_pend,
                ang: ang_pend,
                lin_bias: add(
                    add(cross(eps_y, d_v), centripetal(wy, d_v)),
                    add(cross(eps_p, d_pc), centripetal(wp, d_pc)),
                ),
                ang_bias: eps_p,
            },
        ];
        let g = self.bodies.gravity;
        let mut m = [[zero; SPEEDS]; SPEEDS];
        let mut f = [zero; SPEEDS];
        for sh in &shares {
            let mass = sh.body.mass;
            let inertia = rotate_tensor(sh.rotation, &sh.body.inertia);
            let force = sub([zero, zero, -mass * g], scale(mass, sh.lin_bias));
            let iw = mat_vec(&inertia, sh.rate);
            let torque = scale(
                T::splat(-1.0),
                add(mat_vec(&inertia, sh.ang_bias), cross(sh.rate, iw)),
            );
            let i_ang: [Vec3<T>; SPEEDS] = core::array::from_fn(|l| mat_vec(&inertia, sh.ang[l]));
            for k in 0..SPEEDS {
                f[k] = f[k] + (dot(sh.lin[k], force) + dot(sh.ang[k], torque));
                for l in k..SPEEDS {
                    m[k][l] =
                        m[k][l] + (mass * dot(sh.lin[k], sh.lin[l]) + dot(sh.ang[k], i_ang[l]));
                }
            }
        }
        // Couples on the shell (partial angular velocities e_k), joint torques.
        let couple =
            self.contact
                .disturbance_couple(scale(T::splat(-1.0), fr.motor_axis), w, disturbance);
        f[0] = f[0] + couple[0];
        f[1] = f[1] + couple[1];
        f[2] = f[2] + couple[2];
        f[3] = f[3] + (torque[1] - self.joint_friction[0] * s.motor_rate);
        f[4] = f[4] + (torque[0] - self.joint_friction[1] * s.servo_rate);
        for k in 0..SPEEDS {
            for l in 0..k {
                m[k][l] = m[l][k];
            }
        }
        let held = self.contact.spin.held;
        if T::any(held) {
            // ωz held at zero: its equation is replaced by ω̇z = 0.
            for k in 0..SPEEDS {
                m[2][k] = T::select(held, zero, m[2][k]);
                m[k][2] = T::select(held, zero, m[k][2]);
            }
            m[2][2] = T::select(held, one, m[2][2]);
            f[2] = T::select(held, zero, f[2]);
        }
        (m, f)
    }

    /// u̇ = (ω̇, α̈, β̈) at `s`; NaN when the mass matrix is singular (a
    /// massless yoke with the pendulum along the shaft).
    pub fn accelerations(
        &self,
        s: &State3d<T>,
        torque: [T; 2],
        disturbance: [T; 2],
    ) -> [T; SPEEDS] {
        let (m, f) = self.equations(s, torque, disturbance);
        let (u, bad) = cholesky_solve(m, f);
        u.map(|v| T::select(bad, T::splat(f64::NAN), v))
    }

    /// The time derivative of the integrator's vector (see [`State3d::to_array`]).
    pub fn derivative(
        &self,
        x: &[T; STATE3D_LEN],
        torque: [T; 2],
        disturbance: [T; 2],
    ) -> [T; STATE3D_LEN] {
        let mut s = State3d::from_array(x);
        // RK4's stages leave the unit sphere by O(h²); the geometry takes the
        // rotation the stage quaternion stands for, the kinematics its rate.
        let q = s.shell;
        s.shell = quat_normalize(q);
        let ud = self.accelerations(&s, torque, disturbance);
        let r = self.bodies.radius;
        let qd = quat_rate(q, s.omega);
        [
            r * s.omega[1],
            -r * s.omega[0],
            qd[0],
            qd[1],
            qd[2],
            qd[3],
            s.motor_rate,
            s.servo_rate,
            ud[0],
            ud[1],
            ud[2],
            ud[3],
            ud[4],
        ]
    }
}

/// Solves M u = f for a symmetric positive-definite 5×5 M by Cholesky
/// (M = LLᵀ); `None` when M is not positive definite.
pub fn solve_spd(m: [[f64; SPEEDS]; SPEEDS], f: [f64; SPEEDS]) -> Option<[f64; SPEEDS]> {
    let (u, bad) = cholesky_solve(m, f);
    (!bad).then_some(u)
}

/// [`solve_spd`] per lane: u, and the mask of the lanes whose M is not
/// positive definite (their u is meaningless).
#[inline(always)]
fn cholesky_solve<T: Lane>(m: [[T; SPEEDS]; SPEEDS], f: [T; SPEEDS]) -> ([T; SPEEDS], T::Mask) {
    let zero = T::splat(0.0);
    let mut bad = zero.lt_mask(zero);
    let mut l = [[zero; SPEEDS]; SPEEDS];
    for i in 0..SPEEDS {
        for j in 0..=i {
            let mut s = m[i][j];
            for k in 0..j {
                s = s - l[i][k] * l[j][k];
            }
            if i == j {
                bad = bad | s.nan_mask() | s.le_mask(zero);
                l[i][i] = s.sqrt_each();
            } else {
                l[i][j] = s / l[j][j];
            }
        }
    }
    let mut y = [zero; SPEEDS];
    for i in 0..SPEEDS {
        let mut s = f[i];
        for k in 0..i {
            s = s - l[i][k] * y[k];
        }
        y[i] = s / l[i][i];
    }
    let mut u = [zero; SPEEDS];
    for i in (0..SPEEDS).rev() {
        let mut s = y[i];
        for k in i + 1..SPEEDS {
            s = s - l[k][i] * u[k];
        }
        u[i] = s / l[i][i];
    }
    (u, bad)
}
