//! Where the rows of a run go as they are produced: a CSV writer, a
//! decimating in-memory store, both, or nowhere. A run's memory does not
//! grow with its length unless a sink keeps every row.

use crate::error::RunError;
use crate::log::Row;
use crate::trajectory::{TimeStamp, POSE_HEADER, TRAJECTORY_HEADER};

/// Takes the rows of a run, one every `output_period`, in order.
pub trait RowSink {
    /// Row `index` (0, 1, 2, …: t = index·output_period).
    fn push(&mut self, index: u64, row: &Row) -> Result<(), RunError>;
}

/// Keeps no rows.
#[derive(Clone, Copy, Debug, Default)]
pub struct NoRows;

impl RowSink for NoRows {
    fn push(&mut self, _: u64, _: &Row) -> Result<(), RunError> {
        Ok(())
    }
}

/// Keeps at most `limit` rows in memory, evenly spaced: when full it drops
/// every other row kept and keeps one in twice as many from then on, so a run
/// of any length ends with between `limit / 2` and `limit` rows (every row
/// when the run has no more than `limit`). For figures and tests.
#[derive(Clone, Debug)]
pub struct KeptRows {
    rows: Vec<Row>,
    limit: usize,
    stride: u64,
}

impl KeptRows {
    /// Rows a figure needs at most: 2¹⁶ (the 2001 rows of a section-4 run are all kept).
    pub const FIGURE_LIMIT: usize = 1 << 16;

    /// At most `limit` rows (at least 2).
    pub fn new(limit: usize) -> Self {
        Self {
            rows: Vec::new(),
            limit: limit.max(2),
            stride: 1,
        }
    }

    /// Every row, however many (only for runs known to be short: tests).
    pub fn all() -> Self {
        Self::new(usize::MAX)
    }

    /// One row kept in this many.
    pub fn stride(&self) -> u64 {
        self.stride
    }

    /// The rows kept.
    pub fn rows(&self) -> &[Row] {
        &self.rows
    }

    /// The rows kept, taken.
    pub fn into_rows(self) -> Vec<Row> {
        self.rows
    }
}

impl RowSink for KeptRows {
    fn push(&mut self, index: u64, row: &Row) -> Result<(), RunError> {
        if !index.is_multiple_of(self.stride) {
            return Ok(());
        }
        if self.rows.len() == self.limit {
            // Rows 0, s, 2s, …: keep 0, 2s, 4s, …
            let mut i = 0;
            self.rows.retain(|_| {
                i += 1;
                i % 2 == 1
            });
            self.stride *= 2;
            if !index.is_multiple_of(self.stride) {
                return Ok(());
            }
        }
        self.rows.push(*row);
        Ok(())
    }
}

/// Writes every row as CSV (the columns of [`TRAJECTORY_HEADER`], time stamps
/// as the exact decimal of index·output_period, the rest at full `f64`
/// precision) as it comes.
pub struct CsvRows<W: std::io::Write> {
    out: csv::Writer<W>,
    time: TimeStamp,
    /// `None` until the first row (or the end) writes the header; then
    /// whether the rows carry a 3D pose (columns `POSE_HEADER` appended)
    /// and path following (`GUIDANCE_HEADER` after them).
    with_pose: Option<(bool, bool)>,
    /// Names the destination in errors.
    name: String,
}

impl<W: std::io::Write> CsvRows<W> {
    /// A CSV of rows every `output_period` s into `w`, named `name` in
    /// errors. The header is written with the first row (a 3D run's rows add
    /// the pose columns), or at [`CsvRows::finish`] when there is none.
    pub fn new(w: W, output_period: f64, name: &str) -> Result<Self, RunError> {
        Ok(Self {
            out: csv::Writer::from_writer(w),
            time: TimeStamp::new(output_period),
            with_pose: None,
            name: name.to_string(),
        })
    }

    fn header(&mut self, with_pose: bool, with_guidance: bool) -> Result<(), RunError> {
        self.with_pose = Some((with_pose, with_guidance));
        let guidance: &[&str] = if with_guidance {
            &crate::trajectory::GUIDANCE_HEADER
        } else {
            &[]
        };
        let r = if with_pose {
            self.out
                .write_record(TRAJECTORY_HEADER.iter().chain(&POSE_HEADER).chain(guidance))
        } else {
            self.out.write_record(TRAJECTORY_HEADER)
        };
        r.map_err(|e| self.fail(e))
    }

    fn fail(&self, e: csv::Error) -> RunError {
        RunError::Output(crate::error::one_line(&format!(
            "cannot write {}: {e}",
            self.name
        )))
    }

    /// Flushes and returns the writer.
    pub fn finish(mut self) -> Result<W, RunError> {
        if self.with_pose.is_none() {
            self.header(false, false)?;
        }
        let name = self.name.clone();
        self.out.into_inner().map_err(|e| {
            RunError::Output(crate::error::one_line(&format!(
                "cannot write {name}: {}",
                e.error()
            )))
        })
    }
}

impl<W: std::io::Write> RowSink for CsvRows<W> {
    fn push(&mut self, index: u64, row: &Row) -> Result<(), RunError> {
        let (with_pose, with_guidance) = match self.with_pose {
            Some(p) => p,
            None => {
                let kinds = (
                    row.pose.is_some(),
                    row.pose.is_some() && row.guidance.is_some(),
                );
                self.header(kinds.0, kinds.1)?;
                kinds
            }
        };
        let record = crate::trajectory::trajectory_record(&self.time.at(index), row);
        let r = if with_pose {
            let p = row.pose.map_or([f64::NAN; 4], |p| {
                [p.position[0], p.position[1], p.heading, p.tilt]
            });
            let mut extra: Vec<String> = p.iter().map(|v| v.to_string()).collect();
            if with_guidance {
                let g = crate::trajectory::guidance_numbers(row);
                extra.extend(g.iter().map(|v| v.to_string()));
            }
            self.out.write_record(record.iter().chain(&extra))
        } else {
            self.out.write_record(&record)
        };
        r.map_err(|e| self.fail(e))
    }
}

/// Both sinks get every row.
impl<A: RowSink, B: RowSink> RowSink for (A, B) {
    fn push(&mut self, index: u64, row: &Row) -> Result<(), RunError> {
        self.0.push(index, row)?;
        self.1.push(index, row)
    }
}

/// A sink that may be absent (an output not asked for) takes the rows or nothing.
impl<S: RowSink> RowSink for Option<S> {
    fn push(&mut self, index: u64, row: &Row) -> Result<(), RunError> {
        match self {
            Some(s) => s.push(index, row),
            None => Ok(()),
        }
    }
}

impl<S: RowSink + ?Sized> RowSink for &mut S {
    fn push(&mut self, index: u64, row: &Row) -> Result<(), RunError> {
        (**self).push(index, row)
    }
}
