"""The smoke regression of ``make test``: ``experiments/smoke.yaml`` run afresh against the
committed ``baselines/smoke.json``, and the regression's verdicts on real runs: a parameter
nudged by 1-2 % is caught and named, a nudge of 1e-9 passes, an impossible force makes every
run unstable (status changes), a group left out is missing, and ``baseline update`` then
``regress --all`` round-trips exactly.

The variants are compared with a baseline made in the test from the fresh smoke run, so they
test the regression whether or not the committed baseline is current. Each run is the
five-case smoke study (0.45 s simulated each, about a second per study)."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest
import yaml
from typer.testing import CliRunner

from ehbench.cli import app
from ehbench.sim.metrics import ALL_METRIC_KEYS

ROOT = Path(__file__).resolve().parents[1]
SMOKE = ROOT / "experiments" / "smoke.yaml"
COMMITTED = ROOT / "baselines" / "smoke.json"
EXE = Path(sys.executable).with_name("ehbench")
CV1 = 2.80  # the paper preset's rig.valve.Cv1 [cm^3/(s mA MPa^0.5)], Table A.1


def _cli(*args: object):
    return CliRunner().invoke(app, [str(a) for a in args])


def _run(out: Path, *sets: str, spec: Path = SMOKE) -> Path:
    args = ["run", spec, "-o", out, "-j", "1", "--force"]
    for s in sets:
        args += ["--set", s]
    result = _cli(*args)
    assert result.exit_code == 0, result.output
    return out


def _regress(results: Path, baseline: Path, *flags: str) -> tuple[int, dict]:
    result = _cli("regress", results, "--baseline", baseline, "--json", *flags)
    assert result.exit_code in (0, 1), result.output
    return result.exit_code, json.loads(result.stdout)


@pytest.fixture(scope="module")
def smoke(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """The smoke study run afresh by the console script, as ``make test`` users run it."""
    out = tmp_path_factory.mktemp("smoke") / "smoke.h5"
    done = subprocess.run([str(EXE), "run", str(SMOKE), "-o", str(out), "--force"],
                          capture_output=True, text=True, timeout=300)  # fmt: skip
    assert done.returncode == 0, done.stderr
    return out


@pytest.fixture(scope="module")
def fresh(smoke: Path, tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A baseline made by ``ehbench baseline update`` from the fresh smoke run."""
    path = tmp_path_factory.mktemp("baseline") / "smoke.json"
    result = _cli("baseline", "update", smoke, "--baseline", path)
    assert result.exit_code == 0, result.output
    assert f"new baseline: 5 runs, {len(ALL_METRIC_KEYS)} metrics each" in result.stdout
    return path


def test_smoke_study_matches_the_committed_baseline(smoke: Path) -> None:
    """The regression of ``make test``; on a failure the table names run and metric.
    After an intended change of the results: ``ehbench run experiments/smoke.yaml -o
    results/smoke.h5 && ehbench baseline update results/smoke.h5 --baseline
    baselines/smoke.json`` (docs/regression.md)."""
    done = subprocess.run([str(EXE), "regress", str(smoke), "--baseline", str(COMMITTED)],
                          capture_output=True, text=True, timeout=120)  # fmt: skip
    assert done.returncode == 0, done.stdout + done.stderr
    assert ": PASS" in done.stdout
    assert "matching: 5 runs by run id, 0 by (study, label)" in done.stdout


def test_update_then_regress_round_trips_exactly(smoke: Path, fresh: Path) -> None:
    code, doc = _regress(smoke, fresh, "--all")
    assert code == 0 and doc["passed"]
    metric_rows = [r for r in doc["rows"] if r["metric"] in ALL_METRIC_KEYS]
    assert len(metric_rows) == 5 * len(ALL_METRIC_KEYS)
    for r in metric_rows:
        assert r["baseline"] == r["new"], r  # bit for bit ("NaN" == "NaN" for NaN pairs)
        assert r["diff"] in (0.0, None) and r["rel_diff"] in (0.0, None), r
    assert doc["counts"]["by_run_id"] == 5
    again = fresh.with_name("again.json")
    _cli("baseline", "update", smoke, "--baseline", again)
    strip = [line for line in fresh.read_text().splitlines() if '"updated"' not in line
             and '"results"' not in line]  # fmt: skip
    assert [line for line in again.read_text().splitlines() if '"updated"' not in line
            and '"results"' not in line] == strip  # fmt: skip


@pytest.mark.parametrize("nudge", [f"rig.valve.Cv1={CV1 * 1.01} cm^3/(s*mA*MPa^0.5)",
                                   "controller.k_o=765"])  # fmt: skip
def test_a_parameter_nudged_by_percent_is_caught_and_named(
    fresh: Path, tmp_path: Path, nudge: str
) -> None:
    """Cv1 of the rig +1 % (every case rehashed: matched by label), k_o +2 % (the beta_e
    group's cases; the ko group sets k_o itself and must still pass, matched by run id)."""
    code, doc = _regress(_run(tmp_path / "n.h5", nudge), fresh)
    assert code == 1 and not doc["passed"]
    failed = {(r["label"], r["metric"]) for r in doc["rows"] if r["failed"]}
    metrics = {m for _, m in failed}
    assert {"rise_time_s", "iae_Ns", "rms_error_N"} <= metrics, metrics
    if nudge.startswith("controller.k_o"):
        assert {lbl for lbl, _ in failed} == {"beta_e: beta_e=x0.75", "beta_e: beta_e=x1.25"}
        assert doc["counts"]["by_run_id"] == 3 and doc["counts"]["by_label"] == 2
    else:
        assert doc["counts"]["by_label"] == 5
    text = _cli("regress", tmp_path / "n.h5", "--baseline", fresh).stdout
    assert "FAIL" in text and "rise_time_s" in text and "case changed" in text


def test_a_nudge_inside_the_tolerance_passes(fresh: Path, tmp_path: Path) -> None:
    """Cv1 x (1 + 1e-9): every case rehashed, metrics move by < 1e-6 relative."""
    out = _run(tmp_path / "tiny.h5", f"rig.valve.Cv1={CV1 * (1 + 1e-9)!r} cm^3/(s*mA*MPa^0.5)")
    code, doc = _regress(out, fresh, "--all")
    assert code == 0 and doc["passed"]
    assert doc["counts"]["by_label"] == 5
    moved = [r for r in doc["rows"] if r["metric"] in ALL_METRIC_KEYS and r["diff"]]
    assert moved, "the nudge moved nothing: the test would not test the band"
    assert all(abs(r["diff"]) <= r["band"] for r in moved)


def test_status_change_is_flagged(fresh: Path, tmp_path: Path) -> None:
    """No specimen spring (K_s = 0): nothing holds the piston against the pulse, every run
    ends at an end stop: ok -> unstable on all five. (A 60 kN command used to do it through
    a return port in tension; the hose model's cavitation floor now keeps that run ok and
    saturated, which is the physical outcome.)"""
    code, doc = _regress(_run(tmp_path / "u.h5", "rig.specimen.K_s=0"), fresh)
    assert code == 1
    status = [r for r in doc["rows"] if r["metric"] == "status"]
    assert len(status) == 5 and all(r["failed"] for r in status)
    assert all(r["note"] == "status changed (ok -> unstable)" for r in status)
    assert doc["counts"]["status_changed"] == 5


def _without_group(tmp_path: Path, group: str) -> Path:
    doc = yaml.safe_load(SMOKE.read_text())
    del doc["groups"][group]
    path = tmp_path / "smoke_part.yaml"
    path.write_text(yaml.safe_dump(doc))
    return path


def test_missing_runs_fail_and_new_runs_are_listed(smoke: Path, fresh: Path,
                                                   tmp_path: Path) -> None:  # fmt: skip
    part = _run(tmp_path / "part.h5", spec=_without_group(tmp_path, "beta_e"))
    code, doc = _regress(part, fresh)
    assert code == 1
    missing = [r for r in doc["rows"] if r["metric"] == "run"]
    assert [r["label"] for r in missing] == ["beta_e: beta_e=x0.75", "beta_e: beta_e=x1.25"]
    assert all(r["failed"] and r["new"] == "missing" for r in missing)
    # the other way round: a baseline without the group, the full study new
    small = tmp_path / "small.json"
    _cli("baseline", "update", part, "--baseline", small)
    code, doc = _regress(smoke, small)
    assert code == 0 and doc["counts"]["new"] == 2
    assert [r["note"] for r in doc["rows"]] == ["new run, not in the baseline (not a failure)"] * 2
    # and the update says so
    result = _cli("baseline", "update", smoke, "--baseline", small)
    assert result.stdout.count("\n  added ") == 2, result.stdout
