//! The actuators between the controller's command and the plant: the servo
//! that drives the balance pendulum through the cable (Σ_X) and the DC motor
//! of the velocity pendulum (Σ_Y). Each has a torque limit and a slew-rate
//! limit; both off by default (the paper's ideal actuator).

/// `[actuator]` of a scenario: per channel (τx, τy).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ActuatorModel {
    /// |τ| limit, N·m (infinite = none).
    pub torque_limit: [f64; 2],
    /// |dτ/dt| limit, N·m/s (infinite = none).
    pub rate_limit: [f64; 2],
}

impl Default for ActuatorModel {
    fn default() -> Self {
        Self {
            torque_limit: [f64::INFINITY; 2],
            rate_limit: [f64::INFINITY; 2],
        }
    }
}

/// The actuators in a run: the torque they apply now.
#[derive(Clone, Copy, Debug)]
pub struct Actuator {
    model: ActuatorModel,
    /// No limits at all: the command passes through (the fast path of the paper's runs).
    ideal: bool,
    applied: [f64; 2],
}

impl Actuator {
    /// Actuators at rest (τ = 0).
    pub fn new(model: ActuatorModel) -> Self {
        Self {
            model,
            ideal: model == ActuatorModel::default(),
            applied: [0.0; 2],
        }
    }

    /// Moves the applied torque toward `command` over one step of `h`
    /// seconds (at most rate·h), clamps it to the limit, and returns it; the
    /// plant holds it over the step.
    pub fn apply(&mut self, command: [f64; 2], h: f64) -> [f64; 2] {
        if self.ideal {
            return command;
        }
        let m = &self.model;
        for (i, applied) in self.applied.iter_mut().enumerate() {
            let max_step = m.rate_limit[i] * h;
            let delta = (command[i] - *applied).clamp(-max_step, max_step);
            let limit = m.torque_limit[i];
            *applied = (*applied + delta).clamp(-limit, limit);
        }
        self.applied
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ideal_actuator_passes_the_command() {
        let mut a = Actuator::new(ActuatorModel::default());
        assert_eq!(a.apply([3.0, -1e6], 1e-4), [3.0, -1e6]);
    }

    /// A step command of 2 N·m through a 10 N·m/s slew limit is a ramp reaching
    /// 2 N·m after 0.2 s, then clipped at the 1.5 N·m torque limit from 0.15 s.
    #[test]
    fn slew_and_torque_limits() {
        let mut a = Actuator::new(ActuatorModel {
            torque_limit: [1.5, f64::INFINITY],
            rate_limit: [10.0, 10.0],
        });
        let h = 1e-3;
        let mut out = [0.0; 2];
        for k in 1..=300 {
            out = a.apply([2.0, 2.0], h);
            if k == 100 {
                assert!((out[0] - 1.0).abs() < 1e-12 && (out[1] - 1.0).abs() < 1e-12);
            }
        }
        assert_eq!(out[0], 1.5);
        assert!((out[1] - 2.0).abs() < 1e-12);
    }
}
