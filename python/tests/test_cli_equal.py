"""Python's results are the CLI's: the same runner, the same numbers."""

from __future__ import annotations

import csv
import json
import pickle
import warnings

import numpy as np
import pytest

import spherebot
from conftest import SCENARIOS, short_scenario


def read_csv(path):
    with open(path, newline="") as f:
        rows = list(csv.reader(f))
    header, body = rows[0], rows[1:]
    return {name: np.array([float(r[i]) for r in body]) for i, name in enumerate(header)}


@pytest.mark.parametrize("base,extra", [
    ("paper-section-4.toml", {}),
    ("paper-section-4.toml", {"controller.kind": "pid"}),
    ("robustness.toml", {"controller.kind": "lqi"}),
    ("plant3d-section-4.toml", {}),
    ("guidance-line.toml", {}),
])
def test_simulate_equals_the_cli(tmp_path, cli, base, extra):
    path = short_scenario(tmp_path, base, "s.toml", duration=2.0, **extra)
    out = tmp_path / "out"
    r = cli("simulate", "--scenario", path, "--out", out, check=False)
    assert r.returncode in (0, 2), r.stderr  # 2: diverged, the files still written
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        run = spherebot.simulate(path)
    assert run.diverged == (r.returncode == 2)
    if run.diverged:
        assert r.stderr.strip().endswith(run.failure.split(": ", 1)[1])
    want = read_csv(out / "trajectory.csv")
    assert list(run.trajectory) == list(want)
    for name, column in want.items():
        got = run.trajectory[name]
        assert got.shape == column.shape
        # The CSV holds every number at full precision: 1e-12 is rounding.
        np.testing.assert_allclose(got, column, rtol=0, atol=1e-12, err_msg=name)
    metrics = json.loads((out / "metrics.json").read_text())
    provenance = metrics.pop("provenance")
    assert run.metrics == metrics
    assert run.provenance == provenance


GUIDANCE_COLUMNS = ["lean_setpoint", "velocity_setpoint", "px_est", "py_est", "heading_est",
                    "cross_track", "progress", "heading_error"]


def test_a_guided_run_has_the_guidance_columns():
    """The columns trajectory.csv adds for [guidance], after the pose: the
    start is 0.3 m right of the line y = 0.3 (cross-track -0.3), heading
    along it, and the law's shell rate is the ramped path speed over R."""
    run = spherebot.simulate(SCENARIOS / "guidance-line.toml", duration=1.0)
    names = list(run.trajectory)
    assert names[-len(GUIDANCE_COLUMNS) - 4:] == ["px", "py", "heading", "tilt"] + GUIDANCE_COLUMNS
    tr = run.trajectory
    assert tr["cross_track"].shape == tr["t"].shape == (101,)
    np.testing.assert_allclose(tr["cross_track"][0], -0.3, atol=1e-9)
    np.testing.assert_allclose(tr["progress"][0], 0.0, atol=1e-9)
    np.testing.assert_allclose(tr["heading_error"][0], 0.0, atol=1e-9)
    np.testing.assert_allclose(tr["px_est"][0], 0.0, atol=1e-9)
    # The setpoint columns are the law's x1d and θ̇d; θ̇d ramps up from rest
    # at 0.25 m/s² to no more than 0.5 m/s, R = 0.175 m.
    v = tr["velocity_setpoint"] * 0.175
    assert np.all(np.diff(v) >= -1e-12) and v[-1] <= 0.5 + 1e-9 and v[-1] > 0.0
    assert np.all(np.isfinite(tr["lean_setpoint"]))
    # A run without [guidance] has none of them.
    plain = spherebot.simulate(SCENARIOS / "plant3d-section-4.toml", duration=0.1)
    assert not set(GUIDANCE_COLUMNS) & set(plain.trajectory)


def test_overrides_are_the_cli_options(tmp_path, cli):
    path = short_scenario(tmp_path, "paper-section-4.toml", "s.toml", duration=1.0)
    out = tmp_path / "out"
    cli("simulate", "--scenario", path, "--out", out, "--controller", "nnsmc", "--gains",
        "corrected")
    run = spherebot.simulate(path, **{"controller.kind": "nnsmc",
                                      "controller.gains": "corrected"})
    metrics = json.loads((out / "metrics.json").read_text())
    provenance = metrics.pop("provenance")
    assert run.metrics == metrics
    # The edited document is another text: its hash differs, nothing else.
    assert provenance["scenario"]["sha256"] != run.provenance["scenario"]["sha256"]
    provenance["scenario"].pop("sha256")
    run.provenance["scenario"].pop("sha256")
    assert run.provenance == provenance


def test_trajectory_is_columns_and_pandas(tmp_path):
    run = spherebot.simulate(SCENARIOS / "paper-section-4.toml", duration=0.5)
    assert run.rows == 51 and run.failure is None
    assert run.trajectory["t"][-1] == 0.5
    with pytest.raises(ValueError):
        run.trajectory["x1"][0] = 1.0  # read-only
    df = run.to_pandas()
    assert list(df.columns) == list(run.trajectory)
    assert len(df) == 51


def test_errors_are_the_cli_line(tmp_path, cli):
    bad = tmp_path / "bad.toml"
    bad.write_text('name = "bad"\n[robot]\nshell_mass = -3.0\n')
    r = cli("check", "--scenario", bad, check=False)
    assert r.returncode == 1
    line = r.stderr.strip()
    assert line.startswith("error: ")
    with pytest.raises(spherebot.ScenarioError) as e:
        spherebot.simulate(bad)
    assert str(e.value) == line[len("error: "):]
    with pytest.raises(spherebot.ScenarioError, match=r"^robot.shell_mass: must be positive"):
        spherebot.simulate(SCENARIOS / "paper-section-4.toml", **{"robot.shell_mass": -1.0})
    with pytest.raises(spherebot.ScenarioError, match="unknown key"):
        spherebot.Scenario("[robot]\nshell_mas = 1.0\n")
    with pytest.raises(spherebot.SpherebotError, match="cannot read"):
        spherebot.Scenario.load(tmp_path / "missing.toml")
    with pytest.raises(spherebot.ScenarioError, match="missing.toml: cannot read"):
        spherebot.simulate(str(tmp_path / "missing.toml"))


def test_scenario_set_check_and_pickle():
    s = spherebot.Scenario(SCENARIOS / "paper-section-4.toml")
    s.set("duration", 3)
    s.set("controller.gains", "corrected")
    resolved = s.check()
    assert "duration = 3.0" in resolved and 'gains = "corrected"' in resolved
    before = s.toml
    with pytest.raises(spherebot.ScenarioError):
        s.set("step", -1.0)
    assert s.toml == before  # a rejected value changes nothing
    t = pickle.loads(pickle.dumps(s))
    assert t.check() == resolved and t.toml == s.toml


def test_sweep_equals_the_cli(tmp_path, cli):
    path = short_scenario(tmp_path, "sweep-example.toml", "sw.toml", duration=0.5)
    out = tmp_path / "out"
    cli("sweep", "--scenario", path, "--runs", 12, "--seed", 7, "--out", out)
    sw = spherebot.sweep(path, runs=12, seed=7)
    assert sw.runs_csv == (out / "runs.csv").read_bytes()
    assert sw.summary == json.loads((out / "summary.json").read_text())
    assert list(sw) == next(csv.reader(open(out / "runs.csv")))
    assert sw["run"].dtype == np.uint64 and list(sw["run"]) == list(range(12))
    assert sw["success"].dtype == bool
    assert sw["iae_x1"].dtype == np.float64 and sw["iae_x1"].shape == (12,)
    # The scalar engine, as --engine scalar.
    cli("sweep", "--scenario", path, "--runs", 12, "--seed", 7, "--engine", "scalar",
        "--out", tmp_path / "scalar")
    scalar = spherebot.sweep(path, runs=12, seed=7, engine="scalar")
    assert scalar.runs_csv == (tmp_path / "scalar" / "runs.csv").read_bytes()
    with pytest.raises(spherebot.ScenarioError, match="engine"):
        spherebot.sweep(path, runs=2, engine="gpu")


def test_shards_merge_into_the_whole_sweep(tmp_path, cli):
    path = short_scenario(tmp_path, "sweep-example.toml", "sw.toml", duration=0.3)
    whole = spherebot.sweep(path, runs=10, seed=3)
    shards = [spherebot.sweep(path, runs=10, seed=3, shard=(k, 3)) for k in (3, 1, 2)]
    # Shards travel (Dask, Ray) as pickles.
    shards = [pickle.loads(pickle.dumps(s)) for s in shards]
    merged = spherebot.merge(shards, out=tmp_path / "merged")
    assert merged.runs_csv == whole.runs_csv
    assert merged.summary == whole.summary
    # The CLI merges the folders Python wrote, and Python the CLI's shards.
    for k, s in enumerate(shards):
        s.save(tmp_path / f"py-{k}")
    cli("sweep-merge", *[tmp_path / f"py-{k}" for k in range(3)], "--out", tmp_path / "cli")
    assert (tmp_path / "cli" / "runs.csv").read_bytes() == whole.runs_csv
    for k in (1, 2, 3):
        cli("sweep", "--scenario", path, "--runs", 10, "--seed", 3, "--shard", f"{k}/3",
            "--out", tmp_path / f"cli-{k}")
    again = spherebot.merge([tmp_path / f"cli-{k}" for k in (1, 2, 3)])
    assert again.runs_csv == whole.runs_csv
    with pytest.raises(spherebot.SpherebotError, match="shards missing: 1/3"):  # shards are 3, 1, 2
        spherebot.merge(shards[:1] + shards[2:])


def test_sweep_arguments_are_checked():
    path = SCENARIOS / "sweep-example.toml"
    with pytest.raises(spherebot.ScenarioError, match="runs: must be at least 1"):
        spherebot.sweep(path, runs=0)
    with pytest.raises(spherebot.ScenarioError, match="shard: must be K/N"):
        spherebot.sweep(path, runs=5, shard=(4, 3))
    # A shard with no runs is empty but valid (a job array's merge runs), as the CLI's.
    empty = spherebot.sweep(path, runs=2, shard=(3, 3))
    assert len(empty.runs_csv.splitlines()) == 1
    with pytest.raises(spherebot.ScenarioError, match="is swept"):
        spherebot.sweep(path, runs=2, **{"robot.shell_mass": 3.0})
