//! Errors every layer shares, and the one-line rule: every error spherebot
//! reports is one line. A leaf module: it depends on nothing in the crate.

/// Collapses a possibly multi-line message into one line (`; ` between the
/// lines): every error spherebot reports is one line.
pub fn one_line(s: &str) -> String {
    s.lines()
        .map(str::trim)
        .filter(|l| !l.is_empty())
        .collect::<Vec<_>>()
        .join("; ")
}

/// A number for a message: its shortest round-trip form, in exponent form
/// beyond [1e-4, 1e15) (`1e300`, not 301 digits; `1e-320`, not `0.000…`).
pub fn shortest(x: f64) -> String {
    let a = x.abs();
    if x == 0.0 || !x.is_finite() || (1e-4..1e15).contains(&a) {
        format!("{x}")
    } else {
        format!("{x:e}")
    }
}

/// Why a run could not be done at all (as opposed to a run that diverged,
/// which is a result): a configuration the controller refuses, or rows that
/// could not be written.
#[derive(Debug)]
pub enum RunError {
    /// The scenario passed validation but the controller refuses it (e.g.
    /// gains that break a condition of the paper once combined): one line
    /// naming the field.
    Config(String),
    /// Writing the rows failed (e.g. a full disk): one line naming the file.
    Output(String),
    /// A firmware image in the loop did not close its loop or could not go
    /// on (crate::run::Image): one line.
    Image(String),
}

impl std::fmt::Display for RunError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            RunError::Config(m) => write!(f, "controller configuration: {m}"),
            RunError::Output(m) => f.write_str(m),
            RunError::Image(m) => write!(f, "firmware image: {m}"),
        }
    }
}

impl std::error::Error for RunError {}
