//! The plant adapters: the decoupled model (6) + (12) and the 3D plant of
//! docs/PLANT3D.md behind one interface, [`RunPlant`], which the run loop
//! steps (the host's controller, or a firmware image in the loop through
//! [`super::image`]). [`plant_for`] builds the one a scenario's `[plant]`
//! asks for.

use crate::integrator::rk4_step_from;
use crate::log::{bad_state, Cause, Pose};
use crate::onboard::BoxSignals;
use crate::plant3d::{Plant3d, State3d};
use crate::plant_spec::Observe;
use spherebot_core::guidance::wrap_angle;
use spherebot_core::plant::CoupledTerms;
use spherebot_core::{Plant, State};

use crate::error::RunError;
use crate::plant_spec::PlantKind;
use crate::scenario::Scenario;

/// The decoupled plant of a scenario, from its initial state (with its
/// opposing rolling friction when the scenario asks for it).
pub fn decoupled_for(scenario: &Scenario) -> Decoupled {
    Decoupled {
        plant: Plant::new(scenario.robot),
        robot: scenario.robot,
        x: scenario.initial,
        terms: None,
        friction_rate: scenario.rolling_friction_opposes.then_some(
            match scenario.plant.contact.rolling_resistance {
                crate::plant3d::RollingResistance::Opposing { rate } => rate,
                crate::plant3d::RollingResistance::AlongShaft => 0.05,
            },
        ),
    }
}

/// The 3D plant of a scenario (`[plant] kind = "3d"`), from its initial
/// state; a configuration error in one line.
pub fn three_d_for(scenario: &Scenario) -> Result<ThreeD, RunError> {
    scenario
        .plant
        .plant3d(&scenario.robot)
        .and_then(|plant| {
            let state = plant.initial_state(&scenario.initial)?;
            Ok(ThreeD::new(
                plant,
                state,
                scenario.plant.observe,
                scenario.robot,
            ))
        })
        .map_err(|e| RunError::Config(format!("3D plant: {e}")))
}

/// The plant a scenario's `[plant] kind` asks for, behind the interface.
pub fn plant_for(scenario: &Scenario) -> Result<Box<dyn RunPlant>, RunError> {
    Ok(match scenario.plant.kind {
        PlantKind::Decoupled => Box::new(decoupled_for(scenario)),
        PlantKind::ThreeD => Box::new(three_d_for(scenario)?),
    })
}

/// A plant as the run loop sees it: its state x1..x8, what its sensors
/// read ([`BoxSignals`]: the IMU's specific force and rates, the joints for
/// the encoder and the servo) and one RK4 step under torques (τx, τy) and
/// the disturbance Ξ = (Ξx, Ξy).
pub trait RunPlant {
    /// x1..x8 (world frame on the 3D plant), logged.
    fn state(&self) -> State<f64>;
    /// What the sensor model is given.
    fn observed(&self) -> State<f64>;
    /// What the on-board estimator's error is measured against: the states
    /// its sensors define (on the 3D plant the heading frame's, which a box
    /// IMU without a heading gives; the world frame's x1 grows in a turn).
    fn estimated(&self) -> State<f64> {
        self.state()
    }
    /// The pendulum angles of (16) with the true Ξ at the current l1, l2;
    /// called once per step before [`RunPlant::advance`].
    fn true_reference(&mut self, disturbance: [f64; 2]) -> [f64; 2];
    /// The pose, on the 3D plant.
    fn pose(&self) -> Option<Pose>;
    /// The disturbance acting at the current state when the schedules give
    /// `scheduled` (the decoupled plant's opposing friction; the 3D plant
    /// applies its own form inside).
    fn acting(&self, scheduled: [f64; 2]) -> [f64; 2] {
        scheduled
    }
    /// The centre's speed along the heading, m/s (on the 3D plant).
    fn forward_speed(&self) -> f64 {
        0.0
    }
    /// What the on-board chain reads at the current state, under the
    /// torques and disturbance acting (the IMU's specific force needs the
    /// accelerations).
    fn box_signals(&mut self, torque: [f64; 2], disturbance: [f64; 2]) -> BoxSignals;
    /// The same with the robot held still at the current pose.
    fn still_signals(&self) -> BoxSignals;
    /// The joints (α, α̇, β, β̇), which the actuator models act on.
    fn joints(&self) -> crate::plant3d::Encoders;
    /// One RK4 step of `h` from `t` with the torque held and the disturbance
    /// `xi(t)` at the stage times; `Some(cause)` when the state went bad.
    fn advance(
        &mut self,
        t: f64,
        h: f64,
        torque: [f64; 2],
        disturbance: [f64; 2],
        xi: &dyn Fn(f64) -> [f64; 2],
    ) -> Option<Cause>;
}

/// The decoupled model (6) + (12).
pub struct Decoupled {
    /// The model (6) + (12) of `robot`.
    pub plant: Plant<f64>,
    /// The robot's parameters (the IMU's synthesis needs g and R).
    pub robot: spherebot_core::RobotParams<f64>,
    /// x1..x8 now.
    pub x: State<f64>,
    /// The model at the current x: the true references and RK4's first stage.
    pub terms: Option<CoupledTerms<f64>>,
    /// `Some(rate)`: Ξy opposes the rolling, Ξy·x6/max(|x6|, rate).
    pub friction_rate: Option<f64>,
}

/// Ξ acting at `x`: with `friction_rate`, the regularised Coulomb Ξy.
#[inline]
fn opposing(friction_rate: Option<f64>, x: &State<f64>, d: [f64; 2]) -> [f64; 2] {
    match friction_rate {
        Some(rate) => [d[0], d[1] * x[5] / x[5].abs().max(rate)],
        None => d,
    }
}

impl RunPlant for Decoupled {
    fn state(&self) -> State<f64> {
        self.x
    }
    fn observed(&self) -> State<f64> {
        self.x
    }
    fn true_reference(&mut self, disturbance: [f64; 2]) -> [f64; 2] {
        let terms = self.plant.terms(&self.x);
        self.terms = Some(terms);
        [
            terms.balance.equilibrium_angle(disturbance[0]).0,
            terms.velocity.equilibrium_angle(disturbance[1]).0,
        ]
    }
    fn pose(&self) -> Option<Pose> {
        None
    }
    fn acting(&self, scheduled: [f64; 2]) -> [f64; 2] {
        opposing(self.friction_rate, &self.x, scheduled)
    }
    fn box_signals(&mut self, torque: [f64; 2], disturbance: [f64; 2]) -> BoxSignals {
        let terms = self.terms.unwrap_or_else(|| self.plant.terms(&self.x));
        let xdot = self
            .plant
            .derivative_from(&terms, &self.x, torque, disturbance);
        BoxSignals::of_decoupled(&self.robot, &self.x, &xdot)
    }
    fn still_signals(&self) -> BoxSignals {
        BoxSignals::still_decoupled(&self.robot, &self.x)
    }
    fn joints(&self) -> crate::plant3d::Encoders {
        BoxSignals::decoupled_joints(&self.x)
    }
    fn advance(
        &mut self,
        t: f64,
        h: f64,
        torque: [f64; 2],
        disturbance: [f64; 2],
        xi: &dyn Fn(f64) -> [f64; 2],
    ) -> Option<Cause> {
        let terms = self
            .terms
            .take()
            .unwrap_or_else(|| self.plant.terms(&self.x));
        let rate = self.friction_rate;
        let k1 = self.plant.derivative_from(
            &terms,
            &self.x,
            torque,
            opposing(rate, &self.x, disturbance),
        );
        // Stages 2 and 3 share t + h/2: evaluate the disturbance there once.
        let mut cached = (f64::NAN, disturbance);
        let plant = &self.plant;
        self.x = rk4_step_from(t, &self.x, h, k1, |t, x| {
            if t != cached.0 {
                cached = (t, xi(t));
            }
            plant.derivative(x, torque, opposing(rate, x, cached.1))
        });
        bad_state(&self.x)
    }
}

/// The 3D plant of docs/PLANT3D.md.
pub struct ThreeD {
    plant: Plant3d,
    state: State3d,
    observe: Observe,
    /// The decoupled model's mass products, for the true references (16).
    mass: spherebot_core::model::MassProperties<f64>,
    x: State<f64>,
    /// The heading unwrapped: continuous from the start, counting turns.
    heading: f64,
    /// The shaft's tilt at the current state.
    tilt: f64,
}

impl ThreeD {
    /// The adapter of `plant` from `state`, observed as `observe`.
    pub fn new(
        plant: Plant3d,
        state: State3d,
        observe: Observe,
        robot: spherebot_core::RobotParams<f64>,
    ) -> Self {
        let x = plant.paper_state(&state);
        let attitude = plant.shaft_attitude(&state);
        Self {
            plant,
            state,
            observe,
            mass: spherebot_core::model::MassProperties::of(&robot),
            x,
            heading: attitude.heading,
            tilt: attitude.tilt,
        }
    }
}

impl RunPlant for ThreeD {
    fn state(&self) -> State<f64> {
        self.x
    }
    fn observed(&self) -> State<f64> {
        match self.observe {
            Observe::World => self.x,
            Observe::Sensors => self.plant.sensed_state(&self.state),
            Observe::HeadingFrame => self.plant.heading_frame_state(&self.state),
        }
    }
    fn estimated(&self) -> State<f64> {
        self.plant.heading_frame_state(&self.state)
    }
    fn true_reference(&mut self, disturbance: [f64; 2]) -> [f64; 2] {
        let terms = CoupledTerms::with(&self.mass, &self.x);
        [
            terms.balance.equilibrium_angle(disturbance[0]).0,
            terms.velocity.equilibrium_angle(disturbance[1]).0,
        ]
    }
    fn box_signals(&mut self, torque: [f64; 2], disturbance: [f64; 2]) -> BoxSignals {
        BoxSignals::of_plant3d(&self.plant, &self.state, torque, disturbance)
    }
    fn still_signals(&self) -> BoxSignals {
        BoxSignals::still_plant3d(&self.plant, &self.state)
    }
    fn joints(&self) -> crate::plant3d::Encoders {
        self.plant.encoders(&self.state)
    }
    fn forward_speed(&self) -> f64 {
        let r = self.plant.bodies.radius;
        let w = self.state.omega;
        let (s, c) = self.heading.sin_cos();
        r * (w[1] * c - w[0] * s)
    }
    fn pose(&self) -> Option<Pose> {
        Some(Pose {
            position: self.state.centre,
            heading: self.heading,
            tilt: self.tilt,
        })
    }
    fn advance(
        &mut self,
        t: f64,
        h: f64,
        torque: [f64; 2],
        _disturbance: [f64; 2],
        xi: &dyn Fn(f64) -> [f64; 2],
    ) -> Option<Cause> {
        self.state = self.plant.step_varying(&self.state, t, h, torque, xi);
        // x1..x8 and the shaft's attitude from one evaluation of the frames.
        let kane = self.plant.kane();
        let frames = kane.frames(&self.state);
        // A non-finite 3D state (a singular mass matrix) gives non-finite x.
        self.x = kane.paper_state_from(&self.state, &frames);
        let attitude = kane.shaft_attitude_from(&self.state, &frames);
        self.tilt = attitude.tilt;
        // One step turns the heading by far less than π: the wrapped
        // difference is the turn.
        self.heading += wrap_angle(attitude.heading - self.heading);
        bad_state(&self.x)
    }
}
