"""``ehbench simulate``: the JSON summary, the trajectory files, the text summary and an
unstable run, through typer's CliRunner."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

from ehbench.cli import app
from ehbench.sim.metrics import ALL_METRIC_KEYS
from ehbench.sim.simulate import CHANNELS

NOMINAL = Path(__file__).resolve().parents[1] / "experiments" / "nominal.yaml"
ISSUE_KEYS = ("overshoot_pct", "rise_time_s", "settling_time_s", "steady_state_error_N",
              "peak_current_mA", "max_travel_mm", "iae_Ns", "rms_error_N")  # fmt: skip


def _run(*args: str):
    result = CliRunner().invoke(app, ["simulate", str(NOMINAL), *args])
    assert result.exit_code == 0, result.output
    return result


def test_json_has_status_and_every_metric(nominal_run):
    result = _run("--json")
    doc = json.loads(result.stdout)
    assert set(doc) == {"status", "metrics"}
    assert doc["status"] == "ok"
    metrics = doc["metrics"]
    for key in ISSUE_KEYS:
        assert key in metrics and key + "_down" in metrics
    assert set(metrics) == set(ALL_METRIC_KEYS)
    _, expected = nominal_run  # the library call the CLI wraps, same case
    for key in ISSUE_KEYS + tuple(k + "_down" for k in ISSUE_KEYS):
        assert isinstance(metrics[key], float) and math.isfinite(metrics[key]), key
        assert metrics[key] == pytest.approx(expected[key], rel=1e-12, abs=1e-12), key
    # plausible values of the nominal run: a 3 kN step, F / K_s = 0.32 mm of travel on the
    # 9.39 MN/m pad, a few mA
    assert 0.02 < metrics["rise_time_s"] < 0.06
    assert 0.2 < metrics["max_travel_mm"] < 1.5
    assert 0.5 < metrics["peak_current_mA"] < 50


@pytest.mark.parametrize("suffix", [".npz", ".csv"])
def test_out_writes_a_readable_trajectory(tmp_path, suffix, nominal_run):
    out = tmp_path / "sub" / f"run{suffix}"
    _run("--out", str(out), "--set", "sim.duration=0.2 s")
    assert out.is_file()
    n = 201  # 0.2 s at 1 kHz, both ends
    traj = nominal_run[0]
    if suffix == ".npz":
        with np.load(out) as data:
            assert str(data["status"]) == "ok"
            assert set(CHANNELS) <= set(data.files)
            cols = {c: data[c] for c in CHANNELS}
    else:
        header = out.read_text().splitlines()[0]
        assert header.split(",") == list(CHANNELS)
        table = np.loadtxt(out, delimiter=",", skiprows=1)
        cols = {c: table[:, j] for j, c in enumerate(CHANNELS)}
    assert cols["t"].shape == (n,)
    assert cols["t"][-1] == pytest.approx(0.2)
    # the first 0.2 s equal the nominal 1 s run's (csv: printed with 18 significant digits)
    np.testing.assert_allclose(cols["F"], traj["F"][:n], rtol=1e-12, atol=1e-9)
    np.testing.assert_allclose(cols["x_p"], traj["x_p"][:n], rtol=1e-12, atol=1e-15)


def test_text_summary_lists_status_and_metrics():
    result = _run("--set", "sim.duration=0.3 s")
    lines = result.stdout.splitlines()
    assert lines[0].startswith("status: ok  (301/301 samples)")
    names = {ln.split()[0] for ln in lines[1:]}
    assert set(ALL_METRIC_KEYS) <= names


def test_unstable_run_is_reported_in_json_not_raised():
    # k_o Ts = 20 with a 160 Hz spool leaves the pressure range; exit code 0: a result
    result = _run("--json", "--set", "controller.k_o=20000", "--set", "rig.valve.f_n=160")
    doc = json.loads(result.stdout)
    assert doc["status"].startswith("unstable: ")
    assert set(doc["metrics"]) == set(ALL_METRIC_KEYS)
    assert doc["metrics"]["overshoot_pct"] is None  # NaN becomes JSON null
