//! `spherebot.Scenario`: a scenario file or TOML text, edited by dotted key.

use crate::convert::to_toml;
use crate::errors::scenario_error;
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyString, PyTuple};
use spherebot_lab::sweep::document::set_path;
use spherebot_lab::sweep::Sweep;
use spherebot_sim::files::{read_text_at_most, INPUT_LIMIT};
use spherebot_sim::scenario::Scenario as Resolved;
use std::path::{Path, PathBuf};

/// A scenario: a TOML document (read from a file or given as text), the
/// keys it leaves out taking the values of the paper's section 4, checked
/// as `spherebot check` checks it. `Scenario(x)` accepts a `Scenario`
/// (copied), a path object or a `str` naming an existing file (read as the
/// file), or any other `str` (TOML text).
#[pyclass(module = "spherebot", from_py_object)]
#[derive(Clone)]
pub struct Scenario {
    /// The document's text: the file's bytes until a key is set, then the
    /// edited document written back.
    text: String,
    /// The file it came from, if any.
    path: Option<PathBuf>,
    /// Whether a key was set since it was read.
    edited: bool,
    /// The scenario, checked.
    pub resolved: Resolved,
}

impl Scenario {
    /// Reads and checks `path`; the error as `spherebot check` prints it.
    pub fn from_path(path: &Path) -> PyResult<Self> {
        let resolved = Resolved::from_file(path).map_err(scenario_error)?;
        let text = read_text_at_most(path, INPUT_LIMIT)
            .map_err(|e| scenario_error(format!("{}: {e}", path.display())))?;
        Ok(Self {
            text,
            path: Some(path.to_path_buf()),
            edited: false,
            resolved,
        })
    }

    /// Checks TOML text.
    pub fn from_text(text: &str) -> PyResult<Self> {
        let resolved = Resolved::from_toml_str(text).map_err(scenario_error)?;
        Ok(Self {
            text: text.to_string(),
            path: None,
            edited: false,
            resolved,
        })
    }

    /// A `Scenario`, path or string as `Scenario(x)` takes it.
    pub fn coerce(source: &Bound<'_, PyAny>) -> PyResult<Self> {
        if let Ok(s) = source.extract::<PyRef<'_, Scenario>>() {
            return Ok(s.clone());
        }
        if let Ok(s) = source.cast::<PyString>() {
            let s = s.to_str()?;
            let p = Path::new(s);
            // A multi-line string is TOML; a one-line one is a file if one
            // exists, or if it looks like a file name (then "cannot read").
            let file_name = !s.contains('=') && s.ends_with(".toml");
            if !s.contains('\n') && (p.is_file() || file_name) {
                return Self::from_path(p);
            }
            return Self::from_text(s);
        }
        match source.extract::<PathBuf>() {
            Ok(p) => Self::from_path(&p),
            Err(_) => Err(pyo3::exceptions::PyTypeError::new_err(format!(
                "scenario: expected a Scenario, a path or a str (got a {})",
                source.get_type().name()?
            ))),
        }
    }

    /// The bytes the provenance hashes: the file's, or the edited document's.
    pub fn source(&self) -> &[u8] {
        self.text.as_bytes()
    }

    /// The scenario with a `[sweep]` table, checked as `spherebot sweep`
    /// checks it (the file itself while unedited, so errors name it).
    pub fn sweep(&self) -> PyResult<Sweep> {
        match (&self.path, self.edited) {
            (Some(p), false) => Sweep::from_file(p).map_err(scenario_error),
            _ => Sweep::from_toml_str(&self.text).map_err(scenario_error),
        }
    }

    /// Sets `key` to the TOML value `value` and checks the result; on an
    /// error nothing changes.
    pub fn set_value(&mut self, key: &str, value: toml::Value) -> PyResult<()> {
        let mut doc: toml::Table = toml::from_str(&self.text).map_err(scenario_error)?;
        set_path(&mut doc, key, value).map_err(|m| scenario_error(format!("{key}: {m}")))?;
        let text = toml::to_string(&doc).map_err(|e| scenario_error(format!("{key}: {e}")))?;
        let resolved = Resolved::from_toml_str(&text).map_err(|e| match e.key() {
            Some(k) => scenario_error(format!("{k}: {}", e.message())),
            None => scenario_error(e.message()),
        })?;
        self.text = text;
        self.edited = true;
        self.resolved = resolved;
        Ok(())
    }

    /// A copy with `overrides` (dotted key → value) set in order.
    pub fn with_overrides(&self, overrides: Option<&Bound<'_, PyDict>>) -> PyResult<Self> {
        let mut s = self.clone();
        if let Some(d) = overrides {
            for (k, v) in d.iter() {
                let k: String = k.extract()?;
                let value = to_toml(&k, &v)?;
                s.set_value(&k, value)?;
            }
        }
        Ok(s)
    }
}

#[pymethods]
impl Scenario {
    #[new]
    fn new(source: &Bound<'_, PyAny>) -> PyResult<Self> {
        Self::coerce(source)
    }

    /// Reads and checks a scenario file.
    #[staticmethod]
    fn load(path: PathBuf) -> PyResult<Self> {
        Self::from_path(&path)
    }

    /// Checks a scenario given as TOML text.
    #[staticmethod]
    fn from_toml(text: &str) -> PyResult<Self> {
        Self::from_text(text)
    }

    /// Sets the dotted `key` (e.g. `"robot.shell_mass"`,
    /// `"controller.gains"`, `"disturbance.rolling_friction.2.1"`) to
    /// `value` (bool, int, float, str, or a list or dict of them) and
    /// checks the scenario again; a rejected value raises `ScenarioError`
    /// naming the key, and leaves the scenario as it was.
    fn set(&mut self, key: &str, value: &Bound<'_, PyAny>) -> PyResult<()> {
        let value = to_toml(key, value)?;
        self.set_value(key, value)
    }

    /// A copy with every `key=value` of `overrides` set (dotted keys:
    /// `s.updated(**{"controller.kind": "pid"})`).
    #[pyo3(signature = (**overrides))]
    fn updated(&self, overrides: Option<&Bound<'_, PyDict>>) -> PyResult<Self> {
        self.with_overrides(overrides)
    }

    /// The resolved scenario as TOML: every key with its value, the
    /// defaults filled in (what `spherebot check` prints).
    fn check(&self) -> String {
        self.resolved.to_toml()
    }

    /// The scenario's `name`.
    #[getter]
    fn name(&self) -> String {
        self.resolved.name.clone()
    }

    /// The document's TOML text (the file's text until a key is set).
    #[getter]
    fn toml(&self) -> String {
        self.text.clone()
    }

    /// The file it was read from, or None.
    #[getter]
    fn path(&self) -> Option<PathBuf> {
        self.path.clone()
    }

    fn __repr__(&self) -> String {
        match (&self.path, self.edited) {
            (Some(p), false) => format!("Scenario({:?}, file {})", self.resolved.name, p.display()),
            (Some(p), true) => format!(
                "Scenario({:?}, file {}, edited)",
                self.resolved.name,
                p.display()
            ),
            (None, _) => format!("Scenario({:?})", self.resolved.name),
        }
    }

    fn __reduce__<'py>(
        slf: &Bound<'py, Self>,
    ) -> PyResult<(Bound<'py, PyAny>, Bound<'py, PyTuple>)> {
        let py = slf.py();
        let this = slf.borrow();
        let restore = py.get_type::<Scenario>().getattr("_restore")?;
        let args = (this.text.clone(), this.path.clone(), this.edited).into_pyobject(py)?;
        Ok((restore, args))
    }

    /// Rebuilds a pickled scenario (its text, file and whether it was edited).
    #[staticmethod]
    fn _restore(text: &str, path: Option<PathBuf>, edited: bool) -> PyResult<Self> {
        let mut s = Self::from_text(text)?;
        s.path = path;
        s.edited = edited;
        Ok(s)
    }
}
