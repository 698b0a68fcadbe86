"""spherebot from Python: the simulator of the pendulum-driven spherical robot
of the UESMC paper (*Uncertainty Estimator-based Sliding Mode Control for a
Novel Spherical Robot with Cable Transmission Mechanism*).

Every function calls the same Rust runner as the ``spherebot`` CLI, so a
run here gives the numbers of ``spherebot simulate`` and a sweep those of
``spherebot sweep``::

    import spherebot
    run = spherebot.simulate("scenarios/paper-section-4.toml",
                             **{"controller.gains": "corrected"})
    run.trajectory["x1"]          # numpy array, as trajectory.csv's column
    run.metrics["iae_x1"]         # as metrics.json
    sw = spherebot.sweep("scenarios/sweep-example.toml", runs=100, seed=1)
    sw["iae_x1"], sw.summary["success_rate"]
    lin = spherebot.linearize("scenarios/paper-section-4.toml", "balance")
    lin.A, lin.B, lin.to_statespace()

Errors raise :class:`SpherebotError` (:class:`ScenarioError`,
:class:`RunError`) with the one-line message the CLI prints.
"""

from __future__ import annotations

import json
import os
import tempfile
import warnings
from collections.abc import Mapping
from typing import Any, Iterator, Sequence, Union

import numpy as np

from . import _native
from ._native import RunError, Scenario, ScenarioError, SpherebotError

__all__ = [
    "Scenario",
    "Run",
    "Sweep",
    "Linearization",
    "simulate",
    "sweep",
    "merge",
    "linearize",
    "lqi_gains",
    "plant_derivative",
    "SpherebotError",
    "ScenarioError",
    "RunError",
]

__version__ = _native.__version__

ScenarioLike = Union[Scenario, str, "os.PathLike[str]"]


class _Columns(Mapping):
    """A read-only mapping of column name to numpy array."""

    def __init__(self, columns: dict) -> None:
        self._columns = dict(columns)
        for v in self._columns.values():
            if isinstance(v, np.ndarray):
                v.setflags(write=False)

    def __getitem__(self, name: str) -> np.ndarray:
        return self._columns[name]

    def __iter__(self) -> Iterator[str]:
        return iter(self._columns)

    def __len__(self) -> int:
        return len(self._columns)

    def __repr__(self) -> str:
        return f"<{len(self)} columns: {', '.join(self._columns)}>"


class Run:
    """One run of a scenario, as ``spherebot simulate`` makes it.

    Attributes:
        trajectory: mapping of trajectory.csv's column names (``t``,
            ``x1``..``x8``, ``tau_x``, ``tau_y``, ``xi_x``, ``xi_y``,
            ``xi_hat_x``, ``xi_hat_y``, ``x3d``, ``x7d``, and ``px``, ``py``,
            ``heading``, ``tilt`` on the 3D plant) to read-only float64
            arrays, one element per row (one row every ``output_period``).
        metrics: the metrics as in metrics.json (without ``provenance``).
        provenance: metrics.json's ``provenance``: version, scenario name and
            SHA-256 of its text, controller, preset, overrides, seed.
        failure: None, or why the run does not count as a success (diverged,
            controller faults), in the CLI's words.
        scenario: the :class:`Scenario` that was run.
    """

    def __init__(self, scenario: Scenario, raw: dict) -> None:
        self.scenario = scenario
        self.trajectory: Mapping[str, np.ndarray] = _Columns(raw["columns"])
        self.metrics: dict = json.loads(raw["metrics"])
        self.provenance: dict = json.loads(raw["provenance"])
        self.failure: str | None = raw["failure"]
        self.diverged: bool = raw["diverged"]
        self.rows: int = raw["rows"]

    def to_pandas(self):
        """The trajectory as a pandas DataFrame (requires pandas), one column
        per trajectory.csv column."""
        import pandas as pd

        return pd.DataFrame({k: np.asarray(v) for k, v in self.trajectory.items()})

    def __repr__(self) -> str:
        state = "ok" if self.failure is None else self.failure
        return f"<Run {self.provenance['scenario']['name']!r}: {self.rows} rows, {state}>"


def _scenario(scenario: ScenarioLike, overrides: dict) -> Scenario:
    s = Scenario(scenario)
    return s.updated(**overrides) if overrides else s


def simulate(scenario: ScenarioLike, mcap: "str | os.PathLike[str] | None" = None,
             **overrides: Any) -> Run:
    """Runs ``scenario`` as ``spherebot simulate`` does.

    Args:
        scenario: a :class:`Scenario`, a path (``str`` or path object) of an
            existing scenario file, or TOML text.
        mcap: if given, also writes the run as an MCAP file there (channels
            ``/state``, ``/estimate``, ``/pose``; see docs/VIEWING.md).
        **overrides: dotted scenario keys set before the run, e.g.
            ``**{"controller.gains": "corrected", "duration": 5.0}``.

    Returns:
        a :class:`Run`. A run that diverges is a result (``run.failure``,
        and a ``RuntimeWarning``), not an exception.

    Raises:
        ScenarioError: the scenario or an override was rejected.
        RunError: the controller refuses the configuration, or the MCAP
            file cannot be written.
        KeyboardInterrupt: Ctrl-C stopped the run.
    """
    s = _scenario(scenario, overrides)
    raw = _native.simulate(s, None if mcap is None else os.fspath(mcap))
    run = Run(s, raw)
    if run.diverged:
        warnings.warn(f"{s.name}: {run.failure}", RuntimeWarning, stacklevel=2)
    return run


class Sweep(Mapping):
    """A Monte-Carlo sweep, as ``spherebot sweep`` writes it: a mapping of
    runs.csv's column names to numpy arrays (``run``, ``seed``: uint64;
    each swept key and every metric: float64 with NaN for an empty cell;
    ``success``: bool; ``failure``, ``reason``, ``diverged``: str arrays),
    and ``summary``, summary.json as a dict.

    A sweep pickles (its runs.csv and summary.json), so shards run by Dask
    or Ray can be sent back and joined with :func:`merge`.
    """

    def __init__(self, runs_csv: bytes, summary: str) -> None:
        self._runs_csv = bytes(runs_csv)
        self._summary_text = summary
        self.summary: dict = json.loads(summary)
        columns = _native.runs_columns(self._runs_csv)
        self._columns = _Columns(
            {k: v if isinstance(v, np.ndarray) else np.array(v, dtype=str)
             for k, v in columns.items()}
        )

    def __getitem__(self, name: str) -> np.ndarray:
        return self._columns[name]

    def __iter__(self) -> Iterator[str]:
        return iter(self._columns)

    def __len__(self) -> int:
        return len(self._columns)

    @property
    def runs_csv(self) -> bytes:
        """runs.csv, byte for byte as ``spherebot sweep`` writes it."""
        return self._runs_csv

    def save(self, directory: "str | os.PathLike[str]") -> None:
        """Writes runs.csv and summary.json into ``directory`` (created if
        missing), both put in place together, as ``spherebot sweep`` does
        (no figures: ``spherebot sweep-merge`` or matplotlib draw them)."""
        _native.write_sweep(os.fspath(directory), self._runs_csv, self._summary_text)

    def to_pandas(self):
        """runs.csv as a pandas DataFrame (requires pandas)."""
        import pandas as pd

        return pd.DataFrame({k: np.asarray(v) for k, v in self._columns.items()})

    def __reduce__(self):
        return (Sweep, (self._runs_csv, self._summary_text))

    def __repr__(self) -> str:
        s = self.summary
        return (f"<Sweep {s['scenario']!r}: {s['completed']} of {s['requested']} runs, "
                f"{s['succeeded']} succeeded>")


def sweep(scenario: ScenarioLike, runs: int, seed: int = 1,
          shard: "tuple[int, int] | None" = None, *, engine: str = "batch",
          **overrides: Any) -> Sweep:
    """Runs the Monte-Carlo sweep of ``scenario``'s ``[sweep]`` table as
    ``spherebot sweep`` does: run i draws its keys from (seed, i), whatever
    the threads; every core, without the GIL.

    Args:
        scenario: a :class:`Scenario`, a path of a scenario file with a
            ``[sweep]`` table, or TOML text.
        runs: the runs of the whole sweep (``--runs``), at least 1.
        seed: ``--seed``.
        shard: ``(k, n)``: only the runs i with i mod n = k - 1 (``--shard
            k/n``); :func:`merge` of the n shards is the whole sweep.
        engine: ``"batch"`` (runs stepped together in SIMD lanes, the
            default, as ``--engine batch``) or ``"scalar"``; runs the batch
            engine does not cover go on the scalar one with one note.
        **overrides: dotted keys fixed in every run (as ``--controller`` /
            ``--gains``), e.g. ``**{"controller.kind": "pid"}``; a swept key
            cannot be fixed.

    Raises:
        ScenarioError: the scenario, its ``[sweep]`` table, ``runs`` or
            ``shard`` was rejected.
        KeyboardInterrupt: Ctrl-C: no new run starts; raised once the runs
            in progress end.
    """
    s = Scenario(scenario)
    csv, summary = _native.sweep(s, int(runs), int(seed),
                                 None if shard is None else (int(shard[0]), int(shard[1])),
                                 overrides or None, str(engine))
    return Sweep(csv, summary)


def merge(shards: "Sequence[Sweep | str | os.PathLike[str]]",
          out: "str | os.PathLike[str] | None" = None) -> Sweep:
    """Joins the shards of one sweep as ``spherebot sweep-merge`` does: the
    result is the unsharded sweep, runs.csv and summary.json byte for byte.

    Args:
        shards: :class:`Sweep` objects from ``sweep(..., shard=(k, n))``, or
            folders written by ``spherebot sweep --shard`` or
            :meth:`Sweep.save`, in any order.
        out: if given, the folder the merged runs.csv and summary.json are
            written into.
    """
    with tempfile.TemporaryDirectory(prefix="spherebot-merge-") as tmp:
        dirs = []
        for i, shard in enumerate(shards):
            if isinstance(shard, Sweep):
                d = os.path.join(tmp, f"shard-{i}")
                shard.save(d)
                dirs.append(d)
            else:
                dirs.append(os.fspath(shard))
        target = os.fspath(out) if out is not None else os.path.join(tmp, "merged")
        csv, summary = _native.merge(dirs, target)
    return Sweep(csv, summary)


class Linearization:
    """The linearised plant subsystem about an equilibrium.

    Attributes:
        A: 4×4 state matrix on (p, ṗ, q, q̇): (x1, x2, x3, x4) for the
            balance channel Σ_X, (x5, x6, x7, x8) for the velocity channel Σ_Y.
        B: 4×1 input matrix of the channel's torque (τx or τy).
        channel: ``"balance"`` or ``"velocity"``.
        equilibrium: the pendulum angles (ζ*, γ*) of the equilibrium, rad.
        disturbance: (Ξx, Ξy) it is the equilibrium for, N·m; τ = Ξ there.
        states: the names of the states.
    """

    def __init__(self, channel: str, raw: dict) -> None:
        self.channel = channel
        self.A: np.ndarray = raw["A"]
        self.B: np.ndarray = raw["B"]
        self.equilibrium: np.ndarray = raw["equilibrium"]
        self.disturbance: np.ndarray = raw["disturbance"]
        self.states = ["x1", "x2", "x3", "x4"] if channel == "balance" else ["x5", "x6", "x7", "x8"]
        self.input = "tau_x" if channel == "balance" else "tau_y"

    def to_statespace(self):
        """A python-control ``StateSpace`` (requires the ``control``
        package) with C = I (every state measured) and D = 0."""
        import control

        return control.ss(self.A, self.B, np.eye(4), np.zeros((4, 1)),
                          states=self.states, inputs=[self.input], outputs=self.states)

    def __repr__(self) -> str:
        return f"<Linearization {self.channel}: A {self.A.shape}, B {self.B.shape}>"


def linearize(scenario: ScenarioLike, channel: str = "balance",
              disturbance: "Sequence[float] | None" = None, **overrides: Any) -> Linearization:
    """The plant's subsystem ``channel`` linearised about the scenario's
    equilibrium.

    The equilibrium is the one the LQI baseline is designed at: for the
    disturbance Ξ (default: the scenario's ``[disturbance]`` at t = 0), the
    pendulum angles with sin q·mp·g·l = Ξ at the projected lengths l2, l1
    of (14), τ = Ξ, the shells rolling steadily. The lengths are held at
    their equilibrium values (the planar model (6) / (12) of one channel;
    the coupled plant differs only in the q column, by the factor
    1 + s²/(1 − s²), s = sin ζ*·sin γ*).

    Args:
        scenario: a :class:`Scenario`, a path or TOML text (its ``[robot]``).
        channel: ``"balance"`` (x1..x4, τx) or ``"velocity"`` (x5..x8, τy).
        disturbance: (Ξx, Ξy), N·m, instead of the scenario's at t = 0.
        **overrides: dotted scenario keys set first.
    """
    s = _scenario(scenario, overrides)
    raw = _native.linearize(s, channel, None if disturbance is None else
                            (float(disturbance[0]), float(disturbance[1])))
    return Linearization(channel, raw)


def lqi_gains(scenario: ScenarioLike, **overrides: Any) -> dict:
    """The gains the scenario's ``lqi`` controller is designed with (from its
    controller model, control period and ``[controller.lqi]``): per channel
    (``"balance"``, ``"velocity"``) a dict with ``gain`` (K on
    (e, ė, q − q*, q̇, ι), τ = τ* − K·z), ``pendulum_angle`` (q*) and
    ``torque`` (τ*)."""
    return _native.lqi_gains(_scenario(scenario, overrides))


def plant_derivative(scenario: ScenarioLike, x: Sequence[float], torque: Sequence[float],
                     disturbance: Sequence[float]) -> np.ndarray:
    """ẋ of the scenario's decoupled plant (6) + (12) at state ``x``
    (x1..x8) under torques (τx, τy) and disturbance (Ξx, Ξy): the
    right-hand side the simulator integrates."""
    return _native.plant_derivative(Scenario(scenario), [float(v) for v in x],
                                    [float(v) for v in torque],
                                    [float(v) for v in disturbance])
