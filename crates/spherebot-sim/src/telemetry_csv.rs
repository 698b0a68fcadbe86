//! `telemetry.csv`: every telemetry frame a firmware image sent (its own
//! view: estimated x1..x8, the torques it asked for, Ξ̂, the references
//! (x3d, x7d) of (16), its PWM outputs, timing and fault bits), one row per
//! decoded frame with the plant time it arrived. Both SITLs write it
//! (embedded/sitl, embedded/sitl-nrf; docs/FIRMWARE.md), from the same
//! header and the same formatting.

use spherebot_link::Telemetry;
use std::io::Write;

/// The header of `telemetry.csv`: `t` (plant time, s; negative before the
/// loop closed), the frame's fields in wire order, `cycle` (the emulator's
/// clock at the frame's last byte, empty where the SITL does not keep it)
/// and `fault_names` (the bits by name, '+'-joined).
pub const HEADER: [&str; 27] = [
    "t",
    "period",
    "mode",
    "faults",
    "x1",
    "x2",
    "x3",
    "x4",
    "x5",
    "x6",
    "x7",
    "x8",
    "tau_x",
    "tau_y",
    "setpoint_velocity",
    "setpoint_lean",
    "xi_hat_x",
    "xi_hat_y",
    "x3d",
    "x7d",
    "servo_half_us",
    "motor_duty",
    "awake_us",
    "max_awake_us",
    "overruns",
    "cycle",
    "fault_names",
];

/// One frame as it arrived: plant time `t`, the emulator's `cycle` if kept.
#[derive(Clone, Copy, Debug)]
pub struct Arrival<'a> {
    /// Plant time, s.
    pub t: f64,
    /// The emulator's clock at the frame's last byte.
    pub cycle: Option<u64>,
    /// The frame.
    pub frame: &'a Telemetry,
}

/// Writes `telemetry.csv` of `frames` into `w`.
pub fn write<'a>(
    frames: impl IntoIterator<Item = Arrival<'a>>,
    w: impl Write,
) -> Result<(), csv::Error> {
    let mut w = csv::Writer::from_writer(w);
    w.write_record(HEADER)?;
    for a in frames {
        let f = a.frame;
        let mut rec = vec![
            a.t.to_string(),
            f.period.to_string(),
            format!("{:?}", f.mode),
            format!("0x{:04X}", f.faults),
        ];
        for v in f
            .state
            .iter()
            .chain(&f.torque)
            .chain([&f.setpoint.velocity, &f.setpoint.lean])
            .chain(&f.estimate)
            .chain(&f.reference)
        {
            rec.push(v.to_string());
        }
        for v in [
            i64::from(f.servo_half_us),
            i64::from(f.motor_duty),
            i64::from(f.awake_us),
            i64::from(f.max_awake_us),
            i64::from(f.overruns),
        ] {
            rec.push(v.to_string());
        }
        rec.push(a.cycle.map_or(String::new(), |c| c.to_string()));
        rec.push(
            spherebot_link::fault_names(f.faults)
                .collect::<Vec<_>>()
                .join("+"),
        );
        w.write_record(&rec)?;
    }
    w.flush()?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use spherebot_link::{faults, Mode};

    /// One row per frame, the header's width, the bits in hex and by name,
    /// an empty cycle where none is kept.
    #[test]
    fn writes_one_row_per_frame() {
        let a = Telemetry {
            period: 7,
            mode: Mode::Failsafe,
            faults: faults::IMU_BUS | faults::OVERRUN,
            state: [0.25, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0],
            ..Telemetry::default()
        };
        let b = Telemetry::default();
        let mut out = Vec::new();
        write(
            [
                Arrival {
                    t: 0.07,
                    cycle: Some(42),
                    frame: &a,
                },
                Arrival {
                    t: 0.08,
                    cycle: None,
                    frame: &b,
                },
            ],
            &mut out,
        )
        .unwrap();
        let text = String::from_utf8(out).unwrap();
        let lines: Vec<&str> = text.lines().collect();
        assert_eq!(lines.len(), 3);
        assert_eq!(lines[0], HEADER.join(","));
        let first: Vec<&str> = lines[1].split(',').collect();
        assert_eq!(first.len(), HEADER.len());
        assert_eq!(&first[..5], ["0.07", "7", "Failsafe", "0x0011", "0.25"]);
        assert_eq!(first[25], "42");
        let names: Vec<&str> = spherebot_link::fault_names(a.faults).collect();
        assert_eq!(first[26], names.join("+"));
        assert!(names.len() == 2, "{names:?}");
        let second: Vec<&str> = lines[2].split(',').collect();
        assert_eq!(second[25], "");
    }
}
