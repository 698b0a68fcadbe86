//! Why a sweep file was rejected. A leaf of `sweep`: the distributions and
//! the document both report through it.

use spherebot_sim::error::one_line;

/// Why a sweep file was rejected: one line naming the swept key when the
/// problem is in `[sweep]`, e.g. `[sweep] "robot.shell_mass": uniform: lo
/// must not exceed hi (got uniform = [3.6, 2.4])`.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct SweepError {
    key: Option<String>,
    message: String,
}

impl SweepError {
    pub(super) fn key(key: &str, message: impl AsRef<str>) -> Self {
        Self {
            key: Some(key.to_string()),
            message: one_line(message.as_ref()),
        }
    }

    pub(super) fn plain(message: impl AsRef<str>) -> Self {
        Self {
            key: None,
            message: one_line(message.as_ref()),
        }
    }

    /// The swept key at fault, when there is one.
    pub fn swept_key(&self) -> Option<&str> {
        self.key.as_deref()
    }

    /// The problem, without the key.
    pub fn message(&self) -> &str {
        &self.message
    }
}

impl std::fmt::Display for SweepError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        if let Some(key) = &self.key {
            write!(f, "[sweep] {key:?}: ")?;
        }
        f.write_str(&self.message)
    }
}

impl std::error::Error for SweepError {}
