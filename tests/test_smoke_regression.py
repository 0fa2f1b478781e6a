"""The smoke regression of ``make test``: ``experiments/smoke.yaml`` run afresh against the
committed ``baselines/smoke.json``, and the regression's verdicts on real runs: a parameter
nudged by 1-2 % is caught and named, a nudge of 1e-9 passes, an impossible force makes every
run unstable (status changes), a group left out is missing, and ``baseline update`` then
``regress --all`` round-trips exactly.

The variants are compared with a baseline made in the test from the fresh smoke run, so they
test the regression whether or not the committed baseline is current. Each run is the
five-case smoke study (0.45 s simulated each, about a second per study)."""

from __future__ import annotations

import dataclasses
import json
import math
import subprocess
import sys
from pathlib import Path

import pytest
import yaml
from scipy.integrate import quad
from scipy.optimize import brentq
from typer.testing import CliRunner

from ehbench.cli import app
from ehbench.rig.presets import ideal, paper
from ehbench.sim.evaluate import evaluate
from ehbench.sim.metrics import ALL_METRIC_KEYS
from ehbench.study.spec import load_spec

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


# --- the analytic anchor of the smoke runs: the ideal rig under the NLC tracks exactly -------
# With the ideal rig (preset ideal: matched ports, no spool lag, constant supply, exact
# velocity), a controller model equal to the rig and the feed-forward ff = 1, Eqs (15)-(22)
# give de/dt = -k_o e from e(0) = 0: the force *is* the reference, so its 10-90 % rise time is
# the reference's own 2 atanh(0.8) T (43.94 ms). Sampled at 0.1 ms the residual is O(Ts):
# observed rise -7e-4 relative (tolerance 1 %: 14x) and a lag of 3.9e-6 s = 0.039 Ts
# (tolerance 0.5 Ts: 13x). Without the feed-forward (ff = 0) de/dt = -k_o e - dF_d/dt, so the
# force is F_d through 1/(1 + s/k_o) and its 50 % crossing lags by the tau_50 of that filter on
# the tanh step, computed below by quadrature (1.3295 ms at k_o = 750 1/s, T = 20 ms);
# observed lag(ff=0) - lag(ff=1) agrees to 3e-5 relative (tolerance 1e-3: 30x).
ANCHOR_TS = 1e-4  # [s]
RISE_TOL = 0.01
LAG_TOL = 0.5 * ANCHOR_TS  # [s]
TAU50_TOL = 1e-3


def _anchor_case(matched_model, rig=None, ff: float = 1.0):
    base = load_spec(SMOKE).base
    rig = ideal() if rig is None else rig
    ctl = dataclasses.replace(base.controller, model=matched_model(rig), ff=ff)
    sim = dataclasses.replace(base.sim, Ts=ANCHOR_TS, substeps=2)
    return dataclasses.replace(base, rig=rig, controller=ctl, sim=sim)


def _tau50(k_o: float, T: float) -> float:
    """Time [s] by which 1/(1 + s/k_o) delays the 50 % crossing of (1 + tanh(t/T))/2."""

    def y(t: float) -> float:
        def f(tau: float) -> float:
            return k_o * math.exp(-k_o * tau) * 0.5 * (1.0 + math.tanh((t - tau) / T))

        return quad(f, 0.0, 60.0 / k_o, limit=200)[0]

    return brentq(lambda t: y(t) - 0.5, 0.0, 10.0 / k_o, xtol=1e-12)


def test_ideal_nlc_rise_time_is_the_reference_rise_time(matched_model) -> None:
    case = _anchor_case(matched_model)
    traj, m = evaluate(case)
    assert traj.ok
    rise = 2.0 * math.atanh(0.8) * case.reference.T
    for sfx in ("", "_down"):
        assert m["rise_time_s" + sfx] == pytest.approx(rise, rel=RISE_TOL), sfx
        assert abs(m["lag_s" + sfx]) < LAG_TOL, sfx
    # the negative control: the paper rig (spool lag, hoses, unmatched ports) misses by ~9 %
    paper_case = _anchor_case(matched_model, rig=paper())
    _, mp = evaluate(paper_case)
    assert abs(mp["rise_time_s"] - rise) > RISE_TOL * rise


def test_ideal_nlc_without_feed_forward_lags_by_the_first_order_filter(matched_model) -> None:
    with_ff = evaluate(_anchor_case(matched_model))[1]
    case = _anchor_case(matched_model, ff=0.0)
    traj, m = evaluate(case)
    assert traj.ok
    tau = _tau50(case.controller.k_o, case.reference.T)
    for sfx in ("", "_down"):
        lag = m["lag_s" + sfx] - with_ff["lag_s" + sfx]
        assert lag == pytest.approx(tau, rel=TAU50_TOL), sfx
        # the negative control: the plain 1/k_o misses tau_50 by 0.3 %
        assert abs(1.0 / case.controller.k_o - tau) > TAU50_TOL * tau


def test_committed_baseline_reference_rise_is_the_analytic_one() -> None:
    """The golden file's ref_rise_time_s is 2 atanh(0.8) T up to the interpolation on the 1 ms
    grid (observed 4.8e-5 relative; tolerance 5e-4: 10x), and the paper rig's NLC rises
    faster than the reference in every run (7 to 14 % observed), unlike the ideal anchor."""
    runs = json.loads(COMMITTED.read_text())["runs"]
    T = yaml.safe_load(SMOKE.read_text())["reference"]["T"]
    assert T == "0.02 s"
    rise = 2.0 * math.atanh(0.8) * 0.02
    assert len(runs) == 5
    for rid, run in runs.items():
        m = run["metrics"]
        for sfx in ("", "_down"):
            assert m["ref_rise_time_s" + sfx] == pytest.approx(rise, rel=5e-4), rid
        assert m["rise_time_s"] < (1.0 - RISE_TOL) * rise, rid
