//! What the controller measures: an MPU6050-like sensor model with noise,
//! bias, quantisation, dropouts and a delay of whole samples.
//!
//! Angles (x1, x3, x5, x7) and rates (x2, x4, x6, x8) each get
//! `measured = quantise(true + bias + noise)`, the noise white and Gaussian,
//! drawn from a seeded generator so that a run is reproducible. All off by
//! default (the paper's perfect measurement).

use crate::rng::Xoshiro256;
use spherebot_core::State;
use std::collections::VecDeque;

/// What happens to a sample that drops out.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Dropout {
    /// The controller gets the previous measurement again (a stale read).
    Hold,
    /// The controller gets NaN in every field (a failed read); it must hold its output.
    Nan,
}

/// `[sensor]` of a scenario.
#[derive(Clone, Debug, PartialEq)]
pub struct SensorModel {
    /// Seed of the noise and dropout generator.
    pub seed: u64,
    /// Standard deviation of the white noise on angles, rad.
    pub angle_noise: f64,
    /// Standard deviation of the white noise on rates, rad/s.
    pub rate_noise: f64,
    /// Constant bias added to every angle, rad.
    pub angle_bias: f64,
    /// Constant bias added to every rate, rad/s.
    pub rate_bias: f64,
    /// Quantisation step of angles, rad (0 = none).
    pub angle_resolution: f64,
    /// Quantisation step of rates, rad/s (0 = none).
    pub rate_resolution: f64,
    /// Probability that a sample drops out.
    pub dropout_probability: f64,
    /// What a dropped sample becomes.
    pub dropout: Dropout,
    /// Measurement delay in whole control samples.
    pub delay: usize,
}

impl Default for SensorModel {
    fn default() -> Self {
        Self {
            seed: 1,
            angle_noise: 0.0,
            rate_noise: 0.0,
            angle_bias: 0.0,
            rate_bias: 0.0,
            angle_resolution: 0.0,
            rate_resolution: 0.0,
            dropout_probability: 0.0,
            dropout: Dropout::Hold,
            delay: 0,
        }
    }
}

impl SensorModel {
    /// True when the measurement is the true state, undelayed.
    pub fn is_perfect(&self) -> bool {
        *self
            == Self {
                seed: self.seed,
                ..Self::default()
            }
    }
}

fn quantise(v: f64, step: f64) -> f64 {
    if step > 0.0 {
        (v / step).round() * step
    } else {
        v
    }
}

/// The sensor in a run: its generator, the last reading and the delay line.
#[derive(Clone, Debug)]
pub struct Sensor {
    model: SensorModel,
    /// The true state, undelayed (the fast path of the paper's runs).
    perfect: bool,
    rng: Xoshiro256,
    last: Option<State<f64>>,
    line: VecDeque<State<f64>>,
}

impl Sensor {
    /// A sensor following `model`.
    pub fn new(model: SensorModel) -> Self {
        Self {
            perfect: model.is_perfect(),
            rng: Xoshiro256::new(model.seed),
            line: VecDeque::with_capacity(model.delay + 1),
            last: None,
            model,
        }
    }

    /// The measurement the controller gets at this sample of the true state `x`.
    pub fn measure(&mut self, x: &State<f64>) -> State<f64> {
        if self.perfect {
            return *x;
        }
        let m = &self.model;
        let mut y = *x;
        for (i, v) in y.iter_mut().enumerate() {
            let (noise, bias, step) = if i % 2 == 0 {
                (m.angle_noise, m.angle_bias, m.angle_resolution)
            } else {
                (m.rate_noise, m.rate_bias, m.rate_resolution)
            };
            let n = if noise > 0.0 {
                noise * self.rng.next_normal()
            } else {
                0.0
            };
            *v = quantise(*v + bias + n, step);
        }
        if m.dropout_probability > 0.0 && self.rng.next_f64() < m.dropout_probability {
            y = match m.dropout {
                Dropout::Hold => self.last.unwrap_or(y),
                Dropout::Nan => [f64::NAN; 8],
            };
        }
        if y.iter().all(|v| v.is_finite()) {
            self.last = Some(y);
        }
        // The delay line: the reading of `delay` samples ago (the oldest
        // available at the start of the run).
        self.line.push_back(y);
        if self.line.len() > m.delay + 1 {
            self.line.pop_front();
        }
        self.line[0]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_default_sensor_is_perfect() {
        let mut s = Sensor::new(SensorModel::default());
        let x = [0.1, -0.2, 0.3, 0.4, 5.0, 0.5, 0.07, -0.01];
        assert_eq!(s.measure(&x), x);
        assert!(SensorModel::default().is_perfect());
    }

    #[test]
    fn bias_quantisation_and_delay() {
        let model = SensorModel {
            angle_bias: 0.01,
            rate_resolution: 0.25,
            delay: 2,
            ..SensorModel::default()
        };
        let mut s = Sensor::new(model);
        let x = |k: f64| [k, 0.3 + k, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0];
        let y0 = s.measure(&x(0.0));
        assert_eq!(y0[0], 0.01);
        assert_eq!(y0[1], 0.25); // 0.3 rounds to the nearest 0.25
        assert_eq!(s.measure(&x(1.0))[0], 0.01); // still the first reading
        assert_eq!(s.measure(&x(2.0))[0], 0.01);
        assert_eq!(s.measure(&x(3.0))[0], 1.01); // two samples late
    }

    /// White noise of std σ: the sample std over 20 000 readings is within
    /// 5·σ/√(2n) ≈ 2.5 % of σ.
    #[test]
    fn noise_has_the_stated_deviation() {
        let model = SensorModel {
            rate_noise: 0.02,
            ..SensorModel::default()
        };
        let mut s = Sensor::new(model);
        let n = 20_000;
        let v: Vec<f64> = (0..n).map(|_| s.measure(&[0.0; 8])[1]).collect();
        let std = (v.iter().map(|e| e * e).sum::<f64>() / n as f64).sqrt();
        assert!((std - 0.02).abs() < 0.025 * 0.02, "{std}");
    }

    #[test]
    fn dropouts_hold_or_give_nan() {
        for (mode, expect_nan) in [(Dropout::Hold, false), (Dropout::Nan, true)] {
            let mut s = Sensor::new(SensorModel {
                dropout_probability: 1.0,
                dropout: mode,
                ..SensorModel::default()
            });
            let first = s.measure(&[1.0; 8]);
            let second = s.measure(&[2.0; 8]);
            if expect_nan {
                assert!(second.iter().all(|v| v.is_nan()));
            } else {
                // Every sample drops out; the first has nothing older, so it is itself.
                assert_eq!(first, [1.0; 8]);
                assert_eq!(second, [1.0; 8]);
            }
        }
    }
}
