"""Type stubs of the extension module `spherebot._native` (Rust, PyO3).

The package `spherebot` wraps these functions in result objects; use it
rather than this module.
"""

import os
from typing import Any, Mapping, Optional, Sequence, Tuple, Union

import numpy as np
import numpy.typing as npt

__version__: str

class SpherebotError(Exception):
    """Any error of spherebot: the one line the CLI prints after `error: `."""

class ScenarioError(SpherebotError):
    """A scenario, sweep table, TOML text or override was rejected; the
    message names the key."""

class RunError(SpherebotError):
    """A run could not be done: the controller refuses its configuration,
    or a file could not be written."""

_Source = Union["Scenario", str, "os.PathLike[str]"]

class Scenario:
    """A scenario: a TOML document (a file or text); the keys it leaves out
    take the values of the paper's section 4. `Scenario(x)` takes a
    Scenario (copied), a path or str naming an existing file, or TOML text."""

    def __init__(self, source: _Source) -> None: ...
    @staticmethod
    def load(path: Union[str, "os.PathLike[str]"]) -> "Scenario":
        """Reads and checks a scenario file."""
    @staticmethod
    def from_toml(text: str) -> "Scenario":
        """Checks a scenario given as TOML text."""
    def set(self, key: str, value: Any) -> None:
        """Sets the dotted key (e.g. "robot.shell_mass") and checks again;
        a rejected value raises ScenarioError and changes nothing."""
    def updated(self, **overrides: Any) -> "Scenario":
        """A copy with each dotted key of `overrides` set."""
    def check(self) -> str:
        """The resolved scenario as TOML (what `spherebot check` prints)."""
    @property
    def name(self) -> str:
        """The scenario's `name`."""
    @property
    def toml(self) -> str:
        """The document's TOML text (the file's until a key is set)."""
    @property
    def path(self) -> Optional[str]:
        """The file it was read from, or None."""

def simulate(scenario: _Source, mcap: Optional[str] = None) -> dict:
    """One run, as `spherebot simulate`: a dict with `columns` (name →
    float64 array), `rows`, `metrics` and `provenance` (JSON text),
    `failure` (str or None), `diverged`, `faults`."""

def sweep(
    scenario: _Source,
    runs: int,
    seed: int = 1,
    shard: Optional[Tuple[int, int]] = None,
    overrides: Optional[Mapping[str, Any]] = None,
    engine: str = "batch",
) -> Tuple[bytes, str]:
    """A sweep, as `spherebot sweep --engine ENGINE`: (runs.csv bytes,
    summary.json text)."""

def merge(shards: Sequence[str], out: str) -> Tuple[bytes, str]:
    """`spherebot sweep-merge` of shard folders into `out`: (runs.csv
    bytes, summary.json text)."""

def write_sweep(dir: str, runs_csv: bytes, summary: str) -> None:
    """Writes runs.csv and summary.json into `dir`, together."""

def runs_columns(runs_csv: bytes) -> dict:
    """runs.csv as columns: numpy arrays, lists of str for text columns."""

def linearize(
    scenario: _Source, channel: str = "balance", disturbance: Optional[Tuple[float, float]] = None
) -> dict:
    """`A` (4×4), `B` (4×1), `equilibrium` (ζ*, γ*), `disturbance` (Ξx, Ξy)."""

def lqi_gains(scenario: _Source) -> dict:
    """Per channel: `gain` (5,), `pendulum_angle`, `torque`."""

def plant_derivative(
    scenario: _Source, x: Sequence[float], torque: Sequence[float], disturbance: Sequence[float]
) -> npt.NDArray[np.float64]:
    """ẋ of the decoupled plant (6) + (12)."""
