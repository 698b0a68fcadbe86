//! A virtual quadrature encoder: edges on A (PD2) and B (PD3) that follow
//! a plant angle (the stand-in's: the shell angle x5 at
//! spherebot_link::board's counts; the Nano image's (the chain): the motor's
//! angle α = γ_b + x5 at the `[hardware]` motor's counts),
//! one edge at a time so that each reaches the firmware's interrupt.

use spherebot_link::board::ENCODER_COUNTS_PER_REV;

/// Levels (A, B) of each quadrature phase; forward is 0 → 1 → 2 → 3 (A leads B).
const PHASES: [(bool, bool); 4] = [(false, false), (true, false), (true, true), (false, true)];

/// The count already signalled and the count the shaft is at.
#[derive(Clone, Copy, Debug)]
pub struct Encoder {
    /// Count signalled on the pins.
    pub emitted: i64,
    /// Count of the shaft now.
    pub target: i64,
    /// Radians per count.
    pub radians_per_count: f64,
}

impl Default for Encoder {
    /// The stand-in's encoder (spherebot_link::board).
    fn default() -> Self {
        Self::with_counts(f64::from(ENCODER_COUNTS_PER_REV))
    }
}

impl Encoder {
    /// An encoder of `counts` quadrature counts per revolution, at count 0.
    pub fn with_counts(counts: f64) -> Self {
        Self {
            emitted: 0,
            target: 0,
            radians_per_count: std::f64::consts::TAU / counts,
        }
    }

    /// The shaft moved to `angle` rad.
    pub fn follow(&mut self, angle: f64) {
        self.target = (angle / self.radians_per_count).floor() as i64;
    }

    /// The pin levels (A, B) now.
    pub fn levels(&self) -> (bool, bool) {
        PHASES[self.emitted.rem_euclid(4) as usize]
    }

    /// One edge toward the target: which pin changes (0 = A, 1 = B) and to
    /// what level; `None` when caught up.
    pub fn next_edge(&mut self) -> Option<(usize, bool)> {
        let before = self.levels();
        if self.emitted < self.target {
            self.emitted += 1;
        } else if self.emitted > self.target {
            self.emitted -= 1;
        } else {
            return None;
        }
        let after = self.levels();
        Some(if before.0 != after.0 {
            (0, after.0)
        } else {
            (1, after.1)
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The firmware's rule (A changed: forward when A ≠ B; B changed:
    /// forward when A = B) counts these edges back to the shaft's count.
    #[test]
    fn edges_decode_to_the_count() {
        let mut e = Encoder::default();
        let mut count = 0i64;
        for angle in [0.01, -0.02, 0.5, 0.49, -1.0] {
            e.follow(angle);
            while let Some((pin, _)) = e.next_edge() {
                let (a, b) = e.levels();
                count += match (pin, a != b) {
                    (0, true) | (1, false) => 1,
                    _ => -1,
                };
            }
            assert_eq!(count, e.target);
        }
    }
}
