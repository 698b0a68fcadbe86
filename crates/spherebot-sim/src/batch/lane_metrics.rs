//! The metrics of [`crate::metrics::Accumulator`] for every lane at once:
//! the same IEEE operations on the same values in the same order, each
//! `Option` and `if` of the scalar accumulator a mask per lane, so that a
//! lane's [`LaneMetrics::accumulator`] is the accumulator its rows would
//! have built one by one (tested below on random rows). The path's part
//! (the 3D plant's pose) is the scalar one's up to the rounding of its
//! step lengths (√(dx² + dy²) where the scalar accumulator takes `hypot`);
//! guidance is not in lanes.

use super::lane::{with_lane, TRUE, V};
use crate::log::Pose;
use crate::log::Row;
use crate::metrics::{
    Accumulator, Iae, PathAccumulator, Settle, E6_BAND_FRACTION, OBSTACLE_WINDOW, RAMP_START,
    X1_BAND,
};
use spherebot_core::controller::Faults;

/// The pose of every lane (the 3D plant's): [`Pose`] in lanes.
#[derive(Clone, Copy, Debug)]
pub(super) struct LanePose {
    pub position: [V; 2],
    pub heading: V,
    pub tilt: V,
}

/// One row of every lane: [`Row`] in structure of arrays (no guidance, the
/// faults kept per lane by the caller).
#[derive(Clone, Copy, Debug)]
pub(super) struct LaneRow {
    pub t: V,
    pub x: [V; 8],
    pub torque: [V; 2],
    pub disturbance: [V; 2],
    pub setpoint: [V; 2],
    pub estimate: [V; 2],
    pub pendulum_reference: [V; 2],
    pub true_reference: [V; 2],
    pub pose: Option<LanePose>,
}

impl LaneRow {
    /// Lane `i`'s row.
    pub fn row(&self, i: usize, faults: Faults) -> Row {
        let two = |v: &[V; 2]| [v[0].to_array()[i], v[1].to_array()[i]];
        Row {
            t: self.t.to_array()[i],
            x: core::array::from_fn(|j| self.x[j].to_array()[i]),
            torque: two(&self.torque),
            disturbance: two(&self.disturbance),
            setpoint: two(&self.setpoint),
            estimate: two(&self.estimate),
            pendulum_reference: two(&self.pendulum_reference),
            true_reference: two(&self.true_reference),
            faults,
            pose: self.pose.map(|p| Pose {
                position: [p.position[0].to_array()[i], p.position[1].to_array()[i]],
                heading: p.heading.to_array()[i],
                tilt: p.tilt.to_array()[i],
            }),
            guidance: None,
        }
    }
}

/// [`Settle`] in lanes: `entered` NaN where the scalar one is `None`.
#[derive(Clone, Copy, Debug)]
struct LaneSettle {
    entered: V,
    outside_now: V,
}

impl LaneSettle {
    const NEW: LaneSettle = LaneSettle {
        entered: V::splat(f64::NAN),
        outside_now: V::ZERO,
    };

    /// [`Settle::push`].
    #[inline(always)]
    fn push(&mut self, t: V, v: V, band: V) {
        let outside = v.abs().simd_gt(band);
        let enter = self.outside_now | self.entered.is_nan();
        self.entered = outside.select(V::splat(f64::NAN), enter.select(t, self.entered));
        self.outside_now = outside;
    }

    fn lane(&self, i: usize) -> Settle {
        let entered = self.entered.to_array()[i];
        Settle {
            entered: (!entered.is_nan()).then_some(entered),
            outside_now: self.outside_now.to_bitmask() & (1 << i) != 0,
        }
    }
}

/// [`Iae`] in lanes, the previous sample's |v| kept; whether there is a
/// previous sample is the caller's mask (the same for every integral of a lane).
#[derive(Clone, Copy, Debug)]
struct LaneIae {
    last_abs: V,
    value: V,
}

impl LaneIae {
    const NEW: LaneIae = LaneIae {
        last_abs: V::ZERO,
        value: V::ZERO,
    };

    /// [`Iae::push`] where `previous` holds (the previous sample at `t0`).
    #[inline(always)]
    fn push(&mut self, previous: V, t0: V, t: V, v: V) {
        let a = v.abs();
        let added = self.value + V::splat(0.5) * (self.last_abs + a) * (t - t0);
        self.value = previous.select(added, self.value);
        self.last_abs = a;
    }

    fn lane(&self, i: usize, last_t: Option<f64>) -> Iae {
        Iae {
            last: last_t.map(|t| (t, self.last_abs.to_array()[i])),
            value: self.value.to_array()[i],
        }
    }
}

/// [`PathAccumulator`] in lanes (`tilt_max_after` NaN where the scalar one
/// is `None`); whether a lane has had a row is [`LaneMetrics`]'s mask.
#[derive(Clone, Copy, Debug)]
struct LanePath {
    start: [V; 2],
    last: [V; 2],
    length: V,
    heading_max: V,
    lateral_max: V,
    tilt_max: V,
    tilt_max_after: V,
}

impl LanePath {
    const NEW: LanePath = LanePath {
        start: [V::ZERO; 2],
        last: [V::ZERO; 2],
        length: V::ZERO,
        heading_max: V::ZERO,
        lateral_max: V::ZERO,
        tilt_max: V::ZERO,
        tilt_max_after: V::splat(f64::NAN),
    };

    /// The scalar accumulator's path part of a row, `previous` where the
    /// lane has had a row.
    #[inline(always)]
    fn push(&mut self, previous: V, t: V, p: &LanePose) {
        for c in 0..2 {
            self.start[c] = previous.select(self.start[c], p.position[c]);
            self.last[c] = previous.select(self.last[c], p.position[c]);
        }
        let (dx, dy) = (p.position[0] - self.last[0], p.position[1] - self.last[1]);
        self.length += (dx * dx + dy * dy).sqrt();
        self.last = p.position;
        self.heading_max = self.heading_max.max(p.heading.abs());
        self.lateral_max = self.lateral_max.max((p.position[1] - self.start[1]).abs());
        let tilt = p.tilt.abs();
        self.tilt_max = self.tilt_max.max(tilt);
        let after = self
            .tilt_max_after
            .is_nan()
            .select(V::ZERO, self.tilt_max_after)
            .max(tilt);
        self.tilt_max_after = t
            .simd_ge(V::splat(RAMP_START))
            .select(after, self.tilt_max_after);
    }

    fn lane(&self, i: usize) -> PathAccumulator {
        let at = |v: V| v.to_array()[i];
        let after = at(self.tilt_max_after);
        PathAccumulator {
            start: [at(self.start[0]), at(self.start[1])],
            last: [at(self.last[0]), at(self.last[1])],
            length: at(self.length),
            heading_max: at(self.heading_max),
            lateral_max: at(self.lateral_max),
            tilt_max: at(self.tilt_max),
            tilt_max_after: (!after.is_nan()).then_some(after),
        }
    }
}

/// The accumulators of every lane.
#[derive(Clone, Copy, Debug)]
pub(super) struct LaneMetrics {
    /// Lanes that have had a row (all-ones) or not (zero).
    started: V,
    /// The t of each lane's last row.
    last_t: V,
    iae_x1: LaneIae,
    x1_min: V,
    x1_max: V,
    settle_x1: LaneSettle,
    iae_e6: LaneIae,
    /// ∫|e6| from [`RAMP_START`] on: its previous |e6| is `iae_e6`'s.
    iae_e6_after: V,
    /// max |e6| from [`RAMP_START`] on (0 before; the scalar `None` is
    /// a last row before it).
    max_e6_after: V,
    settle_e6: LaneSettle,
    iae_x3: LaneIae,
    iae_x7: LaneIae,
    iae_xi: [LaneIae; 2],
    max_xi_y: V,
    max_tau: [V; 2],
    tv_tau: [V; 2],
    last_torque: [V; 2],
    /// The obstacle event's t0 (+∞: none), whether its window was entered,
    /// x1 and x2 at its first row, the peak and the dip.
    event: V,
    event_seen: V,
    event_x1: [V; 2],
    event_peak: V,
    event_dip: V,
    /// Some lane has an event (else its part is skipped).
    any_event: bool,
    /// The path (rows with a pose).
    path: LanePath,
}

impl LaneMetrics {
    pub const NEW: LaneMetrics = LaneMetrics {
        started: V::ZERO,
        last_t: V::ZERO,
        iae_x1: LaneIae::NEW,
        x1_min: V::splat(f64::INFINITY),
        x1_max: V::splat(f64::NEG_INFINITY),
        settle_x1: LaneSettle::NEW,
        iae_e6: LaneIae::NEW,
        iae_e6_after: V::ZERO,
        max_e6_after: V::ZERO,
        settle_e6: LaneSettle::NEW,
        iae_x3: LaneIae::NEW,
        iae_x7: LaneIae::NEW,
        iae_xi: [LaneIae::NEW; 2],
        max_xi_y: V::ZERO,
        max_tau: [V::ZERO; 2],
        tv_tau: [V::ZERO; 2],
        last_torque: [V::ZERO; 2],
        event: V::splat(f64::INFINITY),
        event_seen: V::ZERO,
        event_x1: [V::ZERO; 2],
        event_peak: V::ZERO,
        event_dip: V::splat(f64::INFINITY),
        any_event: false,
        path: LanePath::NEW,
    };

    /// Lane `i` made new, with the obstacle event at `event` (if any).
    pub fn reset(&mut self, i: usize, event: Option<f64>) {
        let fresh = LaneMetrics::NEW;
        macro_rules! lane {
            ($($field:tt)+) => {
                self.$($field)+ = with_lane(self.$($field)+, i, fresh.$($field)+.to_array()[i]);
            };
        }
        lane!(started);
        lane!(last_t);
        for iae in [0, 1] {
            lane!(iae_xi[iae].last_abs);
            lane!(iae_xi[iae].value);
            lane!(max_tau[iae]);
            lane!(tv_tau[iae]);
            lane!(last_torque[iae]);
            lane!(event_x1[iae]);
        }
        lane!(iae_x1.last_abs);
        lane!(iae_x1.value);
        lane!(x1_min);
        lane!(x1_max);
        lane!(settle_x1.entered);
        lane!(settle_x1.outside_now);
        lane!(iae_e6.last_abs);
        lane!(iae_e6.value);
        lane!(iae_e6_after);
        lane!(max_e6_after);
        lane!(settle_e6.entered);
        lane!(settle_e6.outside_now);
        lane!(iae_x3.last_abs);
        lane!(iae_x3.value);
        lane!(iae_x7.last_abs);
        lane!(iae_x7.value);
        lane!(max_xi_y);
        lane!(event_seen);
        lane!(event_peak);
        lane!(event_dip);
        for c in 0..2 {
            lane!(path.start[c]);
            lane!(path.last[c]);
        }
        lane!(path.length);
        lane!(path.heading_max);
        lane!(path.lateral_max);
        lane!(path.tilt_max);
        lane!(path.tilt_max_after);
        self.event = with_lane(self.event, i, event.unwrap_or(f64::INFINITY));
        self.any_event = self.event.simd_lt(V::splat(f64::INFINITY)).to_bitmask() != 0;
    }

    /// [`Accumulator::push`] of each lane's row (every lane: an idle one
    /// accumulates a harmless row that is never read).
    #[inline(always)]
    pub fn push(&mut self, r: &LaneRow) {
        let t = r.t;
        let previous = self.started;
        let t0 = self.last_t;
        let x1 = r.x[0];
        let e1 = x1 - r.setpoint[0];
        self.iae_x1.push(previous, t0, t, e1);
        self.x1_min = self.x1_min.min(x1);
        self.x1_max = self.x1_max.max(x1);
        self.settle_x1.push(t, e1, V::splat(X1_BAND));
        let velocity = r.setpoint[1];
        let e6 = r.x[5] - velocity;
        // The integral from RAMP_START on has a previous sample once the
        // previous row was at or after it.
        let ramp = V::splat(RAMP_START);
        let after = t.simd_ge(ramp);
        let after_previous = previous & t0.simd_ge(ramp) & after;
        let added =
            self.iae_e6_after + V::splat(0.5) * (self.iae_e6.last_abs + e6.abs()) * (t - t0);
        self.iae_e6_after = after_previous.select(added, self.iae_e6_after);
        self.max_e6_after = after.select(self.max_e6_after.max(e6.abs()), self.max_e6_after);
        self.iae_e6.push(previous, t0, t, e6);
        let band = V::splat(E6_BAND_FRACTION) * velocity.abs();
        self.settle_e6.push(t, e6, band);
        self.iae_x3
            .push(previous, t0, t, r.x[2] - r.true_reference[0]);
        self.iae_x7
            .push(previous, t0, t, r.x[6] - r.true_reference[1]);
        for i in 0..2 {
            self.iae_xi[i].push(previous, t0, t, r.estimate[i] - r.disturbance[i]);
            self.max_tau[i] = self.max_tau[i].max(r.torque[i].abs());
            let tv = self.tv_tau[i] + (r.torque[i] - self.last_torque[i]).abs();
            self.tv_tau[i] = previous.select(tv, self.tv_tau[i]);
            self.last_torque[i] = r.torque[i];
        }
        self.max_xi_y = self.max_xi_y.max((r.estimate[1] - r.disturbance[1]).abs());
        if self.any_event {
            let t0 = self.event;
            let window = t.simd_ge(t0) & t.simd_le(t0 + V::splat(OBSTACLE_WINDOW));
            let first = window & !self.event_seen;
            self.event_x1[0] = first.select(x1, self.event_x1[0]);
            self.event_x1[1] = first.select(r.x[1], self.event_x1[1]);
            self.event_seen |= window;
            let deviation = x1 - (self.event_x1[0] + self.event_x1[1] * (t - t0));
            let higher = window & deviation.abs().simd_gt(self.event_peak.abs());
            self.event_peak = higher.select(deviation, self.event_peak);
            self.event_dip = window.select(self.event_dip.min(e6), self.event_dip);
        }
        if let Some(pose) = &r.pose {
            self.path.push(previous, t, pose);
        }
        self.started = V::splat(TRUE);
        self.last_t = t;
    }

    /// Lane `i`'s accumulator, its last row `last` (`None`: no row yet).
    pub fn accumulator(&self, i: usize, has_estimate: bool, last: Option<Row>) -> Accumulator {
        let at = |v: V| v.to_array()[i];
        let last_t = last.map(|r| r.t);
        let event = at(self.event);
        let seen = self.event_seen.to_bitmask() & (1 << i) != 0;
        let after = last_t.filter(|&t| t >= RAMP_START);
        Accumulator {
            has_estimate,
            // A lane's rows start at t = 0.
            start: last.map(|_| 0.0),
            last,
            iae_x1: self.iae_x1.lane(i, last_t),
            x1_range: (at(self.x1_min), at(self.x1_max)),
            settle_x1: self.settle_x1.lane(i),
            iae_e6: self.iae_e6.lane(i, last_t),
            iae_e6_after: Iae {
                last: after.map(|t| (t, at(self.iae_e6.last_abs))),
                value: at(self.iae_e6_after),
            },
            max_e6_after: after.map(|_| at(self.max_e6_after)),
            settle_e6: self.settle_e6.lane(i),
            iae_x3: self.iae_x3.lane(i, last_t),
            iae_x7: self.iae_x7.lane(i, last_t),
            iae_xi: [
                self.iae_xi[0].lane(i, last_t),
                self.iae_xi[1].lane(i, last_t),
            ],
            max_xi_y: at(self.max_xi_y),
            max_tau: [at(self.max_tau[0]), at(self.max_tau[1])],
            tv_tau: [at(self.tv_tau[0]), at(self.tv_tau[1])],
            event: (event < f64::INFINITY).then_some(event),
            event_x1: seen.then(|| (at(self.event_x1[0]), at(self.event_x1[1]))),
            event_peak: at(self.event_peak),
            event_dip: at(self.event_dip),
            // The scalar accumulator has a path once a row with a pose came.
            path: last.filter(|r| r.pose.is_some()).map(|_| self.path.lane(i)),
            guidance: None,
        }
    }
}

#[cfg(test)]
mod tests {
    use crate::batch::lane::{LANES, V};
    use crate::batch::lane_metrics::{LaneMetrics, LanePose, LaneRow};
    use crate::log::Row;
    use crate::metrics::Accumulator;
    use crate::rng::Xoshiro256;
    use spherebot_core::controller::Faults;

    /// Lanes fed random rows (each lane its own, some with an obstacle
    /// event, rows across RAMP_START and the event's window) give each
    /// lane the metrics of the scalar accumulator fed its rows, bit for bit.
    #[test]
    fn lane_metrics_are_the_scalar_ones() {
        let mut rng = Xoshiro256::new(11);
        let h = 0.01;
        let events = [
            None,
            Some(6.5),
            None,
            Some(0.0),
            Some(7.0),
            None,
            None,
            Some(9.0),
        ];
        let mut lanes = LaneMetrics::NEW;
        let mut scalar: Vec<Accumulator> = (0..LANES)
            .map(|i| {
                let acc = Accumulator::new(i % 2 == 0);
                match events[i] {
                    Some(t0) => acc.with_event(t0),
                    None => acc,
                }
            })
            .collect();
        for (i, event) in events.iter().enumerate().take(LANES) {
            lanes.reset(i, *event);
        }
        let mut last = [None; LANES];
        for k in 0..1000 {
            let t = k as f64 * h;
            let mut rows = [Row::zero(t); LANES];
            for row in rows.iter_mut() {
                let mut v = || 2.0 * rng.next_f64() - 1.0;
                row.x = core::array::from_fn(|_| 0.02 * v());
                row.torque = [v(), v()];
                row.disturbance = [v(), v()];
                row.setpoint = [0.005 * v(), 0.5 + 0.1 * v()];
                // Around the setpoint: in and out of the e6 band.
                row.x[5] = row.setpoint[1] + 0.03 * v();
                row.estimate = [v(), v()];
                row.true_reference = [v(), v()];
                // A pose rolling forward, wandering sideways (the 3D plant's).
                row.pose = Some(crate::log::Pose {
                    position: [1e-3 * k as f64 + 1e-4 * v(), 0.02 * v()],
                    heading: v(),
                    tilt: 0.1 * v(),
                });
            }
            let gather = |f: &dyn Fn(&Row) -> f64| V::from(core::array::from_fn(|i| f(&rows[i])));
            let lane_row = LaneRow {
                t: V::splat(t),
                x: core::array::from_fn(|j| gather(&|r| r.x[j])),
                torque: [gather(&|r| r.torque[0]), gather(&|r| r.torque[1])],
                disturbance: [gather(&|r| r.disturbance[0]), gather(&|r| r.disturbance[1])],
                setpoint: [gather(&|r| r.setpoint[0]), gather(&|r| r.setpoint[1])],
                estimate: [gather(&|r| r.estimate[0]), gather(&|r| r.estimate[1])],
                pendulum_reference: [V::ZERO; 2],
                true_reference: [
                    gather(&|r| r.true_reference[0]),
                    gather(&|r| r.true_reference[1]),
                ],
                pose: Some(LanePose {
                    position: [
                        gather(&|r| r.pose.unwrap().position[0]),
                        gather(&|r| r.pose.unwrap().position[1]),
                    ],
                    heading: gather(&|r| r.pose.unwrap().heading),
                    tilt: gather(&|r| r.pose.unwrap().tilt),
                }),
            };
            lanes.push(&lane_row);
            for i in 0..LANES {
                scalar[i].push(&rows[i]);
                last[i] = Some(lane_row.row(i, Faults::default()));
            }
        }
        for i in 0..LANES {
            let want = scalar[i].finish(0, 0, None);
            let mut got = lanes.accumulator(i, i % 2 == 0, last[i]).finish(0, 0, None);
            // The path's length: √(dx² + dy²) against hypot, summed over
            // 1000 steps (and the heading's drift per metre, divided by
            // it); everything else bit for bit.
            let (g, w) = (got.path.as_mut().unwrap(), want.path.as_ref().unwrap());
            assert!(
                (g.path_length - w.path_length).abs() <= 1e-13 * w.path_length,
                "lane {i}: path length {} vs {}",
                g.path_length,
                w.path_length
            );
            let drift = (g.heading_drift_per_metre - w.heading_drift_per_metre).abs();
            assert!(
                drift <= 1e-13 * w.heading_drift_per_metre.abs(),
                "lane {i}: drift"
            );
            g.path_length = w.path_length;
            g.heading_drift_per_metre = w.heading_drift_per_metre;
            assert_eq!(
                serde_json::to_string(&got).unwrap(),
                serde_json::to_string(&want).unwrap(),
                "lane {i}"
            );
        }
    }
}
