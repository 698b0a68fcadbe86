//! A [`Schedule`] read in lanes: each lane holds the segment its run's time
//! is in, evaluated with [`Schedule::at`]'s formula (so bit for bit its
//! value), and a lane is looked up again only when its time leaves the
//! segment: at a breakpoint, a handful of times in a run.

use super::lane::{with_lane, TRUE, V};
use crate::disturbance::Schedule;

/// One segment of a schedule: the values at t in [lo, hi) are
/// `v0 + dv·(t − t0)/dt` where `linear`, else `v0`.
#[derive(Clone, Copy, Debug, PartialEq)]
struct Segment {
    lo: f64,
    hi: f64,
    t0: f64,
    v0: f64,
    dv: f64,
    dt: f64,
    linear: bool,
}

impl Segment {
    /// The segment of `s` that holds `t`, as [`Schedule::at`] chooses it.
    fn of(s: &Schedule, t: f64) -> Segment {
        let p = s.points();
        let first = p[0];
        let constant = |lo: f64, hi: f64, v0: f64| Segment {
            lo,
            hi,
            t0: 0.0,
            v0,
            dv: 0.0,
            dt: 1.0,
            linear: false,
        };
        if p.len() == 1 {
            return constant(f64::NEG_INFINITY, f64::INFINITY, first.1);
        }
        // `at` answers the first value up to and at the first breakpoint.
        let after_first = first.0.next_up();
        if t <= first.0 {
            return constant(f64::NEG_INFINITY, after_first, first.1);
        }
        let i = p.partition_point(|&(ti, _)| ti <= t);
        if i == p.len() {
            let (t_last, v_last) = p[i - 1];
            return constant(t_last.max(after_first), f64::INFINITY, v_last);
        }
        let (t0, v0) = p[i - 1];
        let (t1, v1) = p[i];
        Segment {
            lo: t0.max(after_first),
            hi: t1,
            t0,
            v0,
            dv: v1 - v0,
            dt: t1 - t0,
            linear: true,
        }
    }
}

/// A schedule per lane: the current segment of each in lanes.
#[derive(Clone, Copy, Debug)]
pub(super) struct LaneSchedule {
    lo: V,
    hi: V,
    t0: V,
    v0: V,
    dv: V,
    dt: V,
    linear: V,
}

impl LaneSchedule {
    /// No segment in any lane: the first [`LaneSchedule::at`] looks each up.
    pub const NEW: LaneSchedule = LaneSchedule {
        lo: V::splat(f64::NAN),
        hi: V::splat(f64::NAN),
        t0: V::ZERO,
        v0: V::ZERO,
        dv: V::ZERO,
        dt: V::ONE,
        linear: V::ZERO,
    };

    /// Lane `i` with no segment (its next [`LaneSchedule::at`] looks it up).
    pub fn forget(&mut self, i: usize) {
        self.lo = with_lane(self.lo, i, f64::NAN);
    }

    fn set(&mut self, i: usize, s: Segment) {
        self.lo = with_lane(self.lo, i, s.lo);
        self.hi = with_lane(self.hi, i, s.hi);
        self.t0 = with_lane(self.t0, i, s.t0);
        self.v0 = with_lane(self.v0, i, s.v0);
        self.dv = with_lane(self.dv, i, s.dv);
        self.dt = with_lane(self.dt, i, s.dt);
        let mask = if s.linear { TRUE } else { 0.0 };
        self.linear = with_lane(self.linear, i, mask);
    }

    /// Each lane's schedule at its `t`: `schedule(i)` is lane `i`'s
    /// schedule (`None`: an idle lane, whose value is then its last).
    #[inline(always)]
    pub fn at<'s>(&mut self, t: V, schedule: impl Fn(usize) -> Option<&'s Schedule>) -> V {
        let inside = t.simd_ge(self.lo) & t.simd_lt(self.hi);
        let outside = !inside;
        if outside.any() {
            let bits = outside.to_bitmask();
            let times = t.to_array();
            for (i, &ti) in times.iter().enumerate() {
                if bits & (1 << i) != 0 {
                    match schedule(i) {
                        Some(s) => self.set(i, Segment::of(s, ti)),
                        // Idle: any t is inside, its value a harmless 0.
                        None => self.set(
                            i,
                            Segment {
                                lo: f64::NEG_INFINITY,
                                hi: f64::INFINITY,
                                t0: 0.0,
                                v0: 0.0,
                                dv: 0.0,
                                dt: 1.0,
                                linear: false,
                            },
                        ),
                    }
                }
            }
        }
        let ramp = self.v0 + self.dv * (t - self.t0) / self.dt;
        self.linear.select(ramp, self.v0)
    }
}

#[cfg(test)]
mod tests {
    use crate::batch::lane::{LANES, V};
    use crate::batch::lane_schedule::LaneSchedule;
    use crate::disturbance::Schedule;

    /// Every lane's value is `Schedule::at`'s bit for bit: schedules with
    /// one breakpoint, ramps, steps (repeated times) and a first
    /// breakpoint after 0, at times across every breakpoint, forward and
    /// then backward.
    #[test]
    fn lane_schedules_are_schedule_at() {
        let schedules = [
            Schedule::constant(-0.0),
            Schedule::new(vec![
                (0.0, 0.5),
                (6.0, 0.5),
                (7.0, 1.5),
                (13.0, 1.5),
                (14.0, 0.5),
            ])
            .unwrap(),
            Schedule::new(vec![(1.0, 2.0), (1.0, 3.0), (2.0, -1.0)]).unwrap(),
            Schedule::new(vec![(0.5, 0.1), (0.75, 0.3)]).unwrap(),
            Schedule::new(vec![(2.0, 1.0), (2.0, 4.0)]).unwrap(),
            Schedule::new(vec![
                (0.0, 0.0),
                (0.3, 0.7),
                (0.3, 0.2),
                (5.0, 0.2),
                (9.5, -3.0),
            ])
            .unwrap(),
            Schedule::new(vec![(-1.0, 1.0), (3.0, 2.0)]).unwrap(),
            Schedule::constant(4.25),
        ];
        let mut lanes = LaneSchedule::NEW;
        let h = 1e-3;
        let times: Vec<f64> = (0..16_000).map(|k| k as f64 * h).collect();
        let check = |lanes: &mut LaneSchedule, t: f64| {
            let got = lanes.at(V::splat(t), |i| schedules.get(i));
            for (i, &v) in got.to_array().iter().enumerate().take(LANES) {
                let want = schedules[i].at(t);
                assert_eq!(
                    v.to_bits(),
                    want.to_bits(),
                    "lane {i} at t = {t}: {v} vs {want}"
                );
            }
        };
        for &t in times.iter().chain(times.iter().rev()) {
            check(&mut lanes, t);
            check(&mut lanes, t + 0.5 * h);
        }
        for t in [
            1.0,
            2.0,
            0.3,
            6.0,
            14.0,
            1.0f64.next_up(),
            2.0f64.next_down(),
        ] {
            check(&mut lanes, t);
        }
    }
}
