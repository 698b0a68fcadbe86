//! The plants in lanes, behind the one interface the batch loop steps:
//! the decoupled model (6) + (12) (the core's [`CoupledTerms`] on lanes)
//! and the 3D plant of docs/PLANT3D.md (its Kane's equations,
//! [`Kane`], on lanes), as [`crate::run`]'s adapters are for one run.

use super::lane::{with_lane, LANES, TRUE, V};
use super::lane_metrics::LanePose;
use crate::plant3d::geometry::quat_normalize;
use crate::plant3d::{Bodies, ContactOf, Kane, Plant3d, SpinOf, State3d, BODIES_LEN, STATE3D_LEN};
use crate::plant_spec::Observe;
use crate::scenario::Scenario;
use spherebot_core::guidance::wrap_angle;
use spherebot_core::model::MassProperties;
use spherebot_core::plant::CoupledTerms;

/// A run as its plant sees it: its scenario, and the 3D plant with its
/// initial state when the scenario asks for one.
#[derive(Clone, Copy)]
pub(super) struct PlantOf<'a> {
    pub scenario: &'a Scenario,
    pub three_d: Option<&'a (Plant3d, State3d)>,
}

/// A plant of every lane: loaded run by run, stepped all together.
pub(super) trait LanePlant {
    /// Every lane idle.
    fn new() -> Self;
    /// Lane `i` set to `run`'s initial state and robot (`None`: idle).
    fn load(&mut self, i: usize, run: Option<PlantOf>);
    /// x1..x8 of every lane now.
    fn x(&self) -> &[V; 8];
    /// The pendulum angles of (16) at the current state under the true Ξ
    /// ([`crate::run::RunPlant::true_reference`]); called once per step
    /// before [`LanePlant::advance`].
    fn true_reference(&mut self, disturbance: [V; 2]) -> [V; 2];
    /// The pose of every lane (the 3D plant).
    fn pose(&self) -> Option<LanePose>;
    /// One RK4 step of `h` with `torque` held, Ξ at t, t + h/2 and t + h.
    fn advance(&mut self, h: V, torque: [V; 2], xi: [[V; 2]; 3]);
    /// What lane `i`'s sensor model is given ([`crate::run::RunPlant::observed`]).
    fn observed(&self, i: usize, run: PlantOf) -> [f64; 8];
}

/// Lane `i` of each of `v`.
fn lane_of<const N: usize>(v: &[V; N], i: usize) -> [f64; N] {
    core::array::from_fn(|j| v[j].to_array()[i])
}

/// Lane `i` of each of `v` set to `values`.
fn set_lanes<const N: usize>(v: &mut [V; N], i: usize, values: &[f64; N]) {
    for (v, value) in v.iter_mut().zip(values) {
        *v = with_lane(*v, i, *value);
    }
}

/// Lane `i` of a mask set to `value`.
fn with_mask(v: V, i: usize, value: bool) -> V {
    with_lane(v, i, if value { TRUE } else { 0.0 })
}

/// Lane `i` of every mass product set to `m`'s.
fn set_mass(mass: &mut MassProperties<V>, i: usize, m: MassProperties<f64>) {
    mass.a = with_lane(mass.a, i, m.a);
    mass.mp = with_lane(mass.mp, i, m.mp);
    mass.mp_r = with_lane(mass.mp_r, i, m.mp_r);
    mass.mp_g = with_lane(mass.mp_g, i, m.mp_g);
    mass.length = with_lane(mass.length, i, m.length);
}

/// `m` in every lane.
fn splat_mass(m: MassProperties<f64>) -> MassProperties<V> {
    MassProperties {
        a: V::splat(m.a),
        mp: V::splat(m.mp),
        mp_r: V::splat(m.mp_r),
        mp_g: V::splat(m.mp_g),
        length: V::splat(m.length),
    }
}

/// An idle lane's robot.
fn idle_robot() -> spherebot_core::RobotParams<f64> {
    Scenario::section4().robot
}

/// One RK4 step in lanes from k1, as [`crate::integrator::rk4_step_from`]
/// (the same operations in the same order); `f(stage, y)` for stages 2, 3
/// (at t + h/2) and 4 (at t + h).
#[inline(always)]
pub(super) fn rk4<const N: usize>(
    x: &[V; N],
    h: V,
    k1: [V; N],
    mut f: impl FnMut(usize, &[V; N]) -> [V; N],
) -> [V; N] {
    let stage = |k: &[V; N], s: V| -> [V; N] { core::array::from_fn(|i| x[i] + s * k[i]) };
    let half = V::splat(0.5) * h;
    let k2 = f(2, &stage(&k1, half));
    let k3 = f(3, &stage(&k2, half));
    let k4 = f(4, &stage(&k3, h));
    let two = V::splat(2.0);
    let sixth = h / V::splat(6.0);
    core::array::from_fn(|i| x[i] + sixth * (k1[i] + two * k2[i] + two * k3[i] + k4[i]))
}

/// The decoupled model (6) + (12) in lanes.
pub(super) struct DecoupledLanes {
    x: [V; 8],
    mass: MassProperties<V>,
    /// The model at x (true references, RK4's first stage).
    terms: Option<CoupledTerms<V>>,
    idle_mass: MassProperties<f64>,
}

impl LanePlant for DecoupledLanes {
    fn new() -> Self {
        let idle_mass = MassProperties::of(&idle_robot());
        Self {
            x: [V::ZERO; 8],
            mass: splat_mass(idle_mass),
            terms: None,
            idle_mass,
        }
    }

    fn load(&mut self, i: usize, run: Option<PlantOf>) {
        match run {
            Some(r) => {
                set_lanes(&mut self.x, i, &r.scenario.initial);
                set_mass(&mut self.mass, i, MassProperties::of(&r.scenario.robot));
            }
            None => {
                set_lanes(&mut self.x, i, &[0.0; 8]);
                set_mass(&mut self.mass, i, self.idle_mass);
            }
        }
        self.terms = None;
    }

    fn x(&self) -> &[V; 8] {
        &self.x
    }

    #[inline(always)]
    fn true_reference(&mut self, disturbance: [V; 2]) -> [V; 2] {
        let terms = CoupledTerms::with(&self.mass, &self.x);
        self.terms = Some(terms);
        [
            terms.balance.equilibrium_angle(disturbance[0]).0,
            terms.velocity.equilibrium_angle(disturbance[1]).0,
        ]
    }

    fn pose(&self) -> Option<LanePose> {
        None
    }

    #[inline(always)]
    fn advance(&mut self, h: V, torque: [V; 2], xi: [[V; 2]; 3]) {
        let terms = self
            .terms
            .take()
            .unwrap_or_else(|| CoupledTerms::with(&self.mass, &self.x));
        let k1 = terms.derivative(&self.x, torque, xi[0]);
        self.x = rk4_decoupled(&self.mass, &self.x, h, k1, torque, [xi[1], xi[2]]);
    }

    fn observed(&self, i: usize, _run: PlantOf) -> [f64; 8] {
        lane_of(&self.x, i)
    }
}

/// RK4 of the decoupled model from k1: stages 2 and 3 with Ξ at t + h/2
/// (`xi[0]`), stage 4 with Ξ at t + h (`xi[1]`).
#[inline(always)]
pub(super) fn rk4_decoupled(
    mass: &MassProperties<V>,
    x: &[V; 8],
    h: V,
    k1: [V; 8],
    torque: [V; 2],
    xi: [[V; 2]; 2],
) -> [V; 8] {
    rk4(x, h, k1, |stage, y| {
        let d = if stage == 4 { xi[1] } else { xi[0] };
        CoupledTerms::with(mass, y).derivative(y, torque, d)
    })
}

/// The 3D plant in lanes: each lane its own bodies, floor and joint
/// friction; x1..x8, the unwrapped heading and the tilt kept as
/// [`crate::run::ThreeD`] keeps them.
pub(super) struct ThreeDLanes {
    flat: [V; BODIES_LEN],
    bodies: Bodies<V>,
    contact: ContactOf<V>,
    joint_friction: [V; 2],
    state: State3d<V>,
    x: [V; 8],
    /// The decoupled model's mass products, for the true references (16).
    mass: MassProperties<V>,
    heading: V,
    tilt: V,
    idle: Plant3d,
}

impl ThreeDLanes {
    fn kane(&self) -> Kane<'_, V> {
        Kane {
            bodies: &self.bodies,
            contact: self.contact,
            joint_friction: self.joint_friction,
        }
    }
}

impl LanePlant for ThreeDLanes {
    fn new() -> Self {
        let robot = idle_robot();
        let idle = Plant3d::paper(&robot);
        let zero = V::ZERO;
        let mut lanes = Self {
            flat: [zero; BODIES_LEN],
            bodies: Bodies::from_flat(&[zero; BODIES_LEN]),
            contact: ContactOf {
                spin: SpinOf {
                    held: zero,
                    coulomb: zero,
                    torque: zero,
                    rate: V::ONE,
                },
                opposing: zero,
                resistance_rate: V::ONE,
            },
            joint_friction: [zero; 2],
            state: State3d::from_array(&[zero; STATE3D_LEN]),
            x: [zero; 8],
            mass: splat_mass(MassProperties::of(&robot)),
            heading: zero,
            tilt: zero,
            idle,
        };
        for i in 0..LANES {
            lanes.load(i, None);
        }
        lanes
    }

    fn load(&mut self, i: usize, run: Option<PlantOf>) {
        let (plant, state, robot) = match run.and_then(|r| r.three_d.map(|p| (p, r))) {
            Some(((plant, state), r)) => (*plant, *state, r.scenario.robot),
            None => (self.idle, State3d::REST, idle_robot()),
        };
        set_lanes(&mut self.flat, i, &plant.bodies.to_flat());
        self.bodies = Bodies::from_flat(&self.flat);
        let c = plant.contact.numbers();
        let k = &mut self.contact;
        k.spin.held = with_mask(k.spin.held, i, c.spin.held);
        k.spin.coulomb = with_mask(k.spin.coulomb, i, c.spin.coulomb);
        k.spin.torque = with_lane(k.spin.torque, i, c.spin.torque);
        k.spin.rate = with_lane(k.spin.rate, i, c.spin.rate);
        k.opposing = with_mask(k.opposing, i, c.opposing);
        k.resistance_rate = with_lane(k.resistance_rate, i, c.resistance_rate);
        set_lanes(&mut self.joint_friction, i, &plant.joint_friction);
        let mut s = self.state.to_array();
        set_lanes(&mut s, i, &state.to_array());
        self.state = State3d::from_array(&s);
        set_lanes(&mut self.x, i, &plant.paper_state(&state));
        let attitude = plant.shaft_attitude(&state);
        self.heading = with_lane(self.heading, i, attitude.heading);
        self.tilt = with_lane(self.tilt, i, attitude.tilt);
        set_mass(&mut self.mass, i, MassProperties::of(&robot));
    }

    fn x(&self) -> &[V; 8] {
        &self.x
    }

    #[inline(always)]
    fn true_reference(&mut self, disturbance: [V; 2]) -> [V; 2] {
        let terms = CoupledTerms::with(&self.mass, &self.x);
        [
            terms.balance.equilibrium_angle(disturbance[0]).0,
            terms.velocity.equilibrium_angle(disturbance[1]).0,
        ]
    }

    fn pose(&self) -> Option<LanePose> {
        Some(LanePose {
            position: self.state.centre,
            heading: self.heading,
            tilt: self.tilt,
        })
    }

    #[inline(always)]
    fn advance(&mut self, h: V, torque: [V; 2], xi: [[V; 2]; 3]) {
        let kane = self.kane();
        let x0 = self.state.to_array();
        let k1 = kane.derivative(&x0, torque, xi[0]);
        let next = rk4(&x0, h, k1, |stage, y| {
            kane.derivative(y, torque, if stage == 4 { xi[2] } else { xi[1] })
        });
        // As Plant3d::step: the quaternion renormalised after the step.
        let mut s = State3d::from_array(&next);
        s.shell = quat_normalize(s.shell);
        let frames = kane.frames(&s);
        let x = kane.paper_state_from(&s, &frames);
        let attitude = kane.shaft_attitude_from(&s, &frames);
        // The heading unwrapped per lane, as the scalar adapter does.
        let wrapped = attitude.heading.to_array();
        let mut heading = self.heading.to_array();
        for (h, w) in heading.iter_mut().zip(wrapped) {
            *h += wrap_angle(w - *h);
        }
        self.x = x;
        self.heading = V::from(heading);
        self.tilt = attitude.tilt;
        self.state = s;
    }

    fn observed(&self, i: usize, run: PlantOf) -> [f64; 8] {
        let Some((plant, _)) = run.three_d else {
            return lane_of(&self.x, i);
        };
        let state = || State3d::from_array(&lane_of(&self.state.to_array(), i));
        match run.scenario.plant.observe {
            Observe::World => lane_of(&self.x, i),
            Observe::Sensors => plant.sensed_state(&state()),
            Observe::HeadingFrame => plant.heading_frame_state(&state()),
        }
    }
}
