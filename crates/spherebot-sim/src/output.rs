//! Trajectory output: `trajectory.csv` written and read back (the format,
//! one row per logged [`Row`] at full precision, is [`crate::trajectory`]'s),
//! JSON and text files, each written atomically.

use crate::log::Row;
use crate::sink::{CsvRows, RowSink};
use std::path::Path;

pub use crate::trajectory::{
    guidance_numbers, trajectory_bytes, trajectory_numbers, trajectory_record, TimeStamp,
    GUIDANCE_HEADER, POSE_HEADER, TRAJECTORY_BYTES_PER_NUMBER, TRAJECTORY_HEADER,
};

pub use crate::error::{one_line, shortest};

/// Writes `rows` (consecutive rows every `output_period` from t = 0) as CSV
/// with the header [`TRAJECTORY_HEADER`].
pub fn write_trajectory_csv<W: std::io::Write>(
    rows: &[Row],
    output_period: f64,
    w: W,
) -> Result<(), String> {
    let mut sink = CsvRows::new(w, output_period, "the trajectory").map_err(|e| e.to_string())?;
    for (k, row) in rows.iter().enumerate() {
        sink.push(k as u64, row).map_err(|e| e.to_string())?;
    }
    sink.finish().map(|_| ()).map_err(|e| e.to_string())
}

/// Reads a trajectory CSV back (this crate's format, from `simulate`,
/// `sitl` or `telemetry`): the columns of [`TRAJECTORY_HEADER`] in order.
/// What the CSV does not hold (`setpoint`, `true_reference`, `faults`) is
/// NaN and none. The error is one line naming the row.
pub fn read_trajectory_csv<R: std::io::Read>(r: R) -> Result<Vec<Row>, String> {
    let mut reader = csv::Reader::from_reader(r);
    let header = reader.headers().map_err(|e| format!("header: {e}"))?;
    if header.iter().ne(TRAJECTORY_HEADER) {
        return Err(format!(
            "header: expected {}, got {}",
            TRAJECTORY_HEADER.join(","),
            header.iter().collect::<Vec<_>>().join(",")
        ));
    }
    let mut rows = Vec::new();
    for (i, record) in reader.records().enumerate() {
        let line = i + 2;
        let record = record.map_err(|e| one_line(&format!("line {line}: {e}")))?;
        let mut v = [0.0f64; 17];
        for (slot, field) in v.iter_mut().zip(record.iter()) {
            *slot = field
                .parse()
                .map_err(|_| format!("line {line}: not a number: {field:?}"))?;
        }
        rows.push(Row {
            t: v[0],
            x: [v[1], v[2], v[3], v[4], v[5], v[6], v[7], v[8]],
            torque: [v[9], v[10]],
            disturbance: [v[11], v[12]],
            setpoint: [f64::NAN; 2],
            estimate: [v[13], v[14]],
            pendulum_reference: [v[15], v[16]],
            true_reference: [f64::NAN; 2],
            faults: Default::default(),
            pose: None,
            guidance: None,
        });
    }
    Ok(rows)
}

/// Writes `rows` to the file `path` (as [`write_trajectory_csv`]),
/// atomically: a complete file or none; the error is one line naming the path.
pub fn write_trajectory_file(rows: &[Row], output_period: f64, path: &Path) -> Result<(), String> {
    crate::files::write_atomic(path, |w| {
        write_trajectory_csv(rows, output_period, w).map_err(std::io::Error::other)
    })
}

/// Writes `value` as pretty-printed JSON to `path`, atomically; the error is
/// one line naming the path.
pub fn write_json_file<T: serde::Serialize>(value: &T, path: &Path) -> Result<(), String> {
    let text = serde_json::to_string_pretty(value)
        .map_err(|e| format!("cannot encode {}: {e}", path.display()))?;
    write_text_file(&(text + "\n"), path)
}

/// Writes `text` to `path`, atomically; the error is one line naming the path.
pub fn write_text_file(text: &str, path: &Path) -> Result<(), String> {
    crate::files::write_atomic(path, |w| w.write_all(text.as_bytes()))
}
