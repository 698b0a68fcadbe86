//! The trajectory CSV format: its columns, the exact decimal time stamps
//! and the cells of one row, every number at full `f64` precision (Rust's
//! `Display` of `f64` is the shortest string that parses back to the same
//! bits), so a file reads back exactly; the time stamp of row k is the exact
//! decimal of k·output_period. A leaf beside `log`: the sink that streams
//! rows and the files that hold them both use it.

use crate::log::Row;

/// The CSV header, one column per number of a [`Row`].
pub const TRAJECTORY_HEADER: [&str; 17] = [
    "t", "x1", "x2", "x3", "x4", "x5", "x6", "x7", "x8", "tau_x", "tau_y", "xi_x", "xi_y",
    "xi_hat_x", "xi_hat_y", "x3d", "x7d",
];

/// The columns a 3D run adds after [`TRAJECTORY_HEADER`]: the shell
/// centre's position (m), the heading and the shaft's tilt (rad).
pub const POSE_HEADER: [&str; 4] = ["px", "py", "heading", "tilt"];

/// The columns a guided run (`[guidance]`) adds after [`POSE_HEADER`]: the
/// lean setpoint x1d (rad) and the shell-rate setpoint θ̇d (rad/s) the law
/// gave, the pose it was given (m, m, rad), and the true pose against the
/// path ([`crate::log::GuidanceRow`]: m, m, rad).
pub const GUIDANCE_HEADER: [&str; 8] = [
    "lean_setpoint",
    "velocity_setpoint",
    "px_est",
    "py_est",
    "heading_est",
    "cross_track",
    "progress",
    "heading_error",
];

/// Bytes a row of `trajectory.csv` takes, for the size said before a run:
/// 20 a number (a sign, 17 significant digits, a point and a comma; the
/// section-4 run averages 17.8, its longest row 319 B for 17 numbers).
pub const TRAJECTORY_BYTES_PER_NUMBER: u64 = 20;

/// The size `trajectory.csv` will have, about: the header and `rows` rows
/// of [`TRAJECTORY_HEADER`] (and [`POSE_HEADER`] for a 3D run).
pub fn trajectory_bytes(rows: u64, with_pose: bool) -> u64 {
    let numbers = (TRAJECTORY_HEADER.len() + if with_pose { POSE_HEADER.len() } else { 0 }) as u64;
    rows.saturating_add(1)
        .saturating_mul(numbers * TRAJECTORY_BYTES_PER_NUMBER)
}

/// Time stamps k·period printed as exact decimals: `period` is read as the
/// decimal it prints as (0.01), so row 3 is `0.03`, never the binary product
/// `0.030000000000000002`.
#[derive(Clone, Debug)]
pub struct TimeStamp {
    /// period = digits·10^(−scale).
    digits: u128,
    scale: usize,
}

impl TimeStamp {
    /// Stamps for multiples of `period` (finite, > 0).
    pub fn new(period: f64) -> Self {
        let text = format!("{period}");
        let (int, frac) = text.split_once('.').unwrap_or((&text, ""));
        let all: String = format!("{int}{frac}");
        Self {
            digits: all.parse().unwrap_or(0),
            scale: frac.len(),
        }
    }

    /// k·period as a decimal: no exponent, no trailing zeros, no point for a
    /// whole number (as `Display` of `f64` prints it).
    pub fn at(&self, k: u64) -> String {
        let v = self.digits.saturating_mul(u128::from(k)).to_string();
        if self.scale == 0 {
            return v;
        }
        let padded = format!("{v:0>width$}", width = self.scale + 1);
        let (int, frac) = padded.split_at(padded.len() - self.scale);
        let frac = frac.trim_end_matches('0');
        if frac.is_empty() {
            int.to_string()
        } else {
            format!("{int}.{frac}")
        }
    }
}

/// The numbers of one row in [`TRAJECTORY_HEADER`] order after `t`.
pub fn trajectory_numbers(row: &Row) -> [f64; 16] {
    let x = &row.x;
    [
        x[0],
        x[1],
        x[2],
        x[3],
        x[4],
        x[5],
        x[6],
        x[7],
        row.torque[0],
        row.torque[1],
        row.disturbance[0],
        row.disturbance[1],
        row.estimate[0],
        row.estimate[1],
        row.pendulum_reference[0],
        row.pendulum_reference[1],
    ]
}

/// The numbers a guided row adds in [`GUIDANCE_HEADER`] order (NaN for a
/// row without guidance): the law's lean and shell-rate setpoints, the
/// pose it was given, the true pose against the path.
pub fn guidance_numbers(row: &Row) -> [f64; 8] {
    row.guidance.map_or([f64::NAN; 8], |g| {
        [
            row.setpoint[0],
            row.setpoint[1],
            g.estimated[0],
            g.estimated[1],
            g.estimated[2],
            g.cross_track,
            g.progress,
            g.heading_error,
        ]
    })
}

/// The cells of one row in [`TRAJECTORY_HEADER`] order, the time given.
pub fn trajectory_record(t: &str, row: &Row) -> [String; 17] {
    let mut out: [String; 17] = Default::default();
    out[0] = t.to_string();
    for (o, v) in out[1..].iter_mut().zip(trajectory_numbers(row)) {
        *o = v.to_string();
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::log::GuidanceRow;

    /// One number per guidance column, in the header's order; NaN without guidance.
    #[test]
    fn guidance_numbers_follow_the_header() {
        let mut row = Row::zero(1.0);
        assert!(guidance_numbers(&row).iter().all(|v| v.is_nan()));
        row.setpoint = [0.01, 2.5];
        row.guidance = Some(GuidanceRow {
            estimated: [3.0, 4.0, 5.0],
            cross_track: 6.0,
            progress: 7.0,
            heading_error: 8.0,
        });
        let named: Vec<(&str, f64)> = GUIDANCE_HEADER
            .iter()
            .copied()
            .zip(guidance_numbers(&row))
            .collect();
        assert_eq!(
            named,
            [
                ("lean_setpoint", 0.01),
                ("velocity_setpoint", 2.5),
                ("px_est", 3.0),
                ("py_est", 4.0),
                ("heading_est", 5.0),
                ("cross_track", 6.0),
                ("progress", 7.0),
                ("heading_error", 8.0),
            ]
        );
    }
}
