//! `[guidance]` in a run: the path, the path speed and the guidance law's
//! gains (spherebot_core::guidance, docs/GUIDANCE.md). It replaces
//! `[reference]`: the controller's lean and shell-rate setpoints come from
//! the law, fed the pose the robot knows (dead reckoning through the
//! on-board chain, or the exact pose without `[estimation]`).

use spherebot_core::guidance::{GuidanceConfig, Path};

/// The path of `[guidance]`, owned.
#[derive(Clone, Debug, PartialEq)]
pub enum PathShape {
    /// `path = [[x, y], ...]`, m.
    Polyline(Vec<[f64; 2]>),
    /// `circle = { centre = [x, y], radius = r, clockwise = false }`.
    Circle {
        /// m.
        centre: [f64; 2],
        /// m.
        radius: f64,
        /// The sense of travel (anticlockwise by default).
        clockwise: bool,
    },
}

impl PathShape {
    /// The core's view of it.
    pub fn path(&self) -> Path<'_, f64> {
        match self {
            PathShape::Polyline(points) => Path::Polyline(points),
            PathShape::Circle {
                centre,
                radius,
                clockwise,
            } => Path::Circle {
                centre: *centre,
                radius: *radius,
                clockwise: *clockwise,
            },
        }
    }
}

/// `[guidance]`.
#[derive(Clone, Debug, PartialEq)]
pub struct GuidanceSpec {
    /// The path speed, m/s.
    pub speed: f64,
    /// The path.
    pub path: PathShape,
    /// p, the error dynamics' triple pole, rad/s (`bandwidth`).
    pub bandwidth: f64,
    /// λ_max, rad (`lean_limit`).
    pub lean_limit: f64,
    /// The speed ramp, m/s² (`acceleration`).
    pub acceleration: f64,
    /// The cross-track integral on (`integral`, default true).
    pub integral: bool,
}

impl GuidanceSpec {
    /// For `speed` on `path`: the poles at −0.2 rad/s (what the 3D plant
    /// through the robust preset's lean loop follows, docs/GUIDANCE.md),
    /// otherwise the defaults of [`GuidanceConfig::new`].
    pub fn new(speed: f64, path: PathShape) -> Self {
        let c = GuidanceConfig::new(speed, 0.175, 0.01);
        Self {
            speed,
            path,
            bandwidth: 0.2,
            lean_limit: c.lean_limit,
            acceleration: c.acceleration,
            integral: true,
        }
    }

    /// The law's configuration for a shell of radius `radius` updated every `period`.
    pub fn config(&self, radius: f64, period: f64) -> GuidanceConfig<f64> {
        let c = GuidanceConfig::with_bandwidth(self.speed, radius, period, self.bandwidth);
        GuidanceConfig {
            lean_limit: self.lean_limit,
            acceleration: self.acceleration,
            integral_gain: if self.integral { c.integral_gain } else { 0.0 },
            ..c
        }
    }
}
