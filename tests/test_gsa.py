"""Sensitivity analysis through the whole pipeline (spec -> sampling -> cases -> runner ->
HDF5 -> ehbench.analysis.gsa): Sobol indices of the Ishigami function against their analytic values,
Morris effects of a linear function (exact), dropped blocks, stale analyses, the CLI and the
report's figures.

Choice: the cases are real cases of the spec and go through ``run_study`` and the store; only
``ehbench.study.runner.evaluate``, the one function the runner calls per case, is replaced by the
test (pytest's monkeypatch, as the runner tests do) with a function of the case's sampled
values. The production code has no evaluator hook or registry for this.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

from ehbench.analysis import gsa
from ehbench.cli import analyse_sampled, app
from ehbench.sim.metrics import ALL_METRIC_KEYS
from ehbench.sim.simulate import CHANNELS, Trajectory
from ehbench.store import TraceOptions, read_table
from ehbench.study import runner
from ehbench.study.runner import RunOptions, run_study
from ehbench.study.sampling import Design
from ehbench.study.spec import load_spec

BASE = """\
name: {name}
rig: {{preset: paper}}
controller:
  kind: nlc
  k_o: 750 1/s
  model: {{beta_e: 850 MPa, Cv: 2.75 cm^3/(s*mA*MPa^0.5), C_L: 0.5 cm^3/(s*MPa)}}
reference: {{kind: pulse, F0: 0 N, F1: 3 kN, t_on: 0.05 s, t_off: 0.15 s, T: 0.02 s}}
sim: {{Ts: 1 ms, duration: 0.2 s}}
"""
CV0 = 2.75e-6 / (1e-3 * 1e3)  # 2.75 cm^3/(s mA MPa^0.5) in m^3/(s A Pa^0.5), by hand
#: the three sampled keys, their bounds in SI (Cv: factors 0.5..1.5 of the model's value)
BOUNDS = {
    "controller.model.beta_e": (425e6, 1275e6),
    "controller.model.Cv": (0.5 * CV0, 1.5 * CV0),
    "controller.k_o": (250.0, 1250.0),
}
BOUNDS_YAML = """\
    bounds:
      controller.model.beta_e: [425 MPa, 1275 MPa]
      controller.model.Cv: {scale: [0.5, 1.5]}
      controller.k_o: [250 1/s, 1250 1/s]
"""
SOBOL = (
    """\
  ishigami:
    kind: sensitivity
    method: sobol
    n: NBASE
    seed: 3
    metrics: [overshoot_pct]
"""
    + BOUNDS_YAML
)
MORRIS = (
    """\
  linear:
    kind: sensitivity
    method: morris
    n: NBASE
    seed: 4
    levels: 4
    metrics: [rise_time_s]
"""
    + BOUNDS_YAML
)
A_LINEAR = (3.0, -1.0, 0.0)  #: y = sum a_j u_j, u_j the key on [0, 1] over its bounds
# Ishigami (a = 7, b = 0.1), analytic: Saltelli et al. (2008), Global Sensitivity Analysis
S1_ISHIGAMI = (0.3139, 0.4424, 0.0)
ST_ISHIGAMI = (0.5576, 0.4424, 0.2437)
TOL_SOBOL = 0.05  #: absolute, at n = 1024 base samples (about 3x the error seen over seeds)


def _unit(case) -> np.ndarray:
    """The case's three sampled values mapped to [0, 1] over their bounds."""
    vals = (case.controller.model.beta_e, case.controller.model.Cv, case.controller.k_o)
    return np.array(
        [(v - lo) / (hi - lo) for v, (lo, hi) in zip(vals, BOUNDS.values(), strict=True)]
    )


def ishigami(x: np.ndarray, a: float = 7.0, b: float = 0.1) -> float:
    return float(np.sin(x[0]) + a * np.sin(x[1]) ** 2 + b * x[2] ** 4 * np.sin(x[0]))


def fake_evaluate(case):
    """A 'run' of the case: Ishigami in overshoot_pct, the linear function in rise_time_s."""
    u = _unit(case)
    metrics = dict.fromkeys(ALL_METRIC_KEYS, math.nan)
    metrics["overshoot_pct"] = ishigami(-math.pi + 2 * math.pi * u)
    metrics["rise_time_s"] = float(np.dot(A_LINEAR, u))
    metrics["max_travel_mm"] = 1.0  # a constant
    return Trajectory(np.zeros((2, len(CHANNELS))), "ok", 2), metrics


def _run(tmp_path: Path, groups: str, monkeypatch, name="g", evaluate=fake_evaluate, sets=()):
    path = tmp_path / f"{name}.yaml"
    path.write_text(BASE.format(name=name) + "groups:\n" + groups)
    out = tmp_path / f"{name}.h5"
    monkeypatch.setattr(runner, "evaluate", evaluate)
    opts = RunOptions(n_jobs=1, traces=TraceOptions(mode="none"))
    spec = load_spec(path, list(sets))
    summary = run_study(spec, out, opts)
    if not (summary.interrupted or summary.stopped):  # the analysis step of `ehbench run`
        analyse_sampled(spec, out)
    return out, summary


@pytest.fixture(scope="module")
def results(tmp_path_factory) -> Path:
    """Both designs run through the pipeline (5120 + 40 cases, no simulation)."""
    tmp = tmp_path_factory.mktemp("gsa")
    with pytest.MonkeyPatch.context() as mp:
        out, s = _run(
            tmp, SOBOL.replace("NBASE", "1024") + MORRIS.replace("NBASE", "10"), mp, name="both"
        )
    # Morris trajectories may share points: such a case runs once and is listed twice
    assert s.n_listed == 5160 and s.counts == {"ok": s.n_unique, "unstable": 0, "error": 0}
    return out


def test_sobol_indices_of_ishigami_match_the_analytic_values(results):
    a = gsa.read(results)["ishigami"]
    assert (a.kind, a.method, a.n_rows, a.n_cases) == ("sensitivity", "sobol", 5120, 5120)
    r = a.result("overshoot_pct")
    assert (r.n_used, r.n_dropped) == (1024, 0)
    s1, st = r.values["S1"], r.values["ST"]
    assert np.all(np.abs(s1 - S1_ISHIGAMI) < TOL_SOBOL), s1
    assert np.all(np.abs(st - ST_ISHIGAMI) < TOL_SOBOL), st
    conf = np.concatenate([r.values["S1_conf"], r.values["ST_conf"]])
    assert np.all((conf > 0) & (conf < 0.15)), conf


def test_morris_effects_of_a_linear_function_are_exact(results):
    r = gsa.read(results)["linear"].result("rise_time_s")
    assert (r.n_used, r.n_dropped) == (10, 0)
    # y = sum a_j u_j: every elementary effect of key j is a_j (per full range of the key)
    np.testing.assert_allclose(r.values["mu"], A_LINEAR, atol=1e-9)
    np.testing.assert_allclose(r.values["mu_star"], np.abs(A_LINEAR), atol=1e-9)
    np.testing.assert_allclose(r.values["sigma"], 0.0, atol=1e-9)


def test_the_stored_samples_are_the_design_and_a_mismatch_is_refused(results):
    records = read_table(results)
    spec = gsa.spec_of(results)
    (sob, mor) = gsa.designs_of(spec)
    x = gsa.stored_inputs(mor, [r for r in records if r.study == "linear"])
    assert np.array_equal(x, mor.matrix())
    other = Design(**{**mor.__dict__, "seed": mor.seed + 1})
    with pytest.raises(gsa.GsaError, match="stored samples differ from the design"):
        gsa.analyse(other, records)


def test_a_failed_run_drops_its_trajectory_only(tmp_path, monkeypatch):
    seen: list[int] = []

    def failing(case):
        seen.append(1)
        if len(seen) == 6:  # a row of the second trajectory (4 rows each)
            raise RuntimeError("forced by the test")
        return fake_evaluate(case)

    out, s = _run(tmp_path, MORRIS.replace("NBASE", "5"), monkeypatch, evaluate=failing)
    assert s.counts["error"] == 1
    r = gsa.read(out)["linear"].result("rise_time_s")
    assert (r.n_used, r.n_dropped) == (4, 1)
    assert "1 of 5 trajectories dropped" in r.notes[0]
    np.testing.assert_allclose(r.values["mu_star"], np.abs(A_LINEAR), atol=1e-9)


def test_a_constant_metric_gives_nan_indices_with_a_note(results):
    (sob, _) = gsa.designs_of(gsa.spec_of(results))
    y = np.ones(sob.n_cases)
    r = gsa.sobol_indices(sob, y, "max_travel_mm")
    assert np.all(np.isnan(r.values["S1"])) and "constant" in r.notes[0]


def test_a_stale_analysis_is_skipped_then_redone(tmp_path, monkeypatch):
    """A run interrupted after the design changed keeps the old group (byte copy of the file):
    its fingerprint no longer matches and readers skip it; the completed run redoes it."""
    grid = "  fixed:\n    vary: {controller.k_o: [600, 700]}\n"
    groups = grid + MORRIS.replace("NBASE", "3")
    out, _ = _run(tmp_path, groups, monkeypatch)
    first = gsa.read(out)["linear"]
    calls: list[int] = []

    def interrupted(case):
        calls.append(1)
        if len(calls) == 3:
            raise KeyboardInterrupt
        return fake_evaluate(case)

    _, s = _run(tmp_path, groups, monkeypatch, evaluate=interrupted, sets=["groups.linear.seed=9"])
    assert s.interrupted
    assert "linear" in gsa.read(out, fresh_only=False)  # the old group is still in the file
    assert "linear" not in gsa.read(out)  # but stale
    _, s = _run(tmp_path, groups, monkeypatch, sets=["groups.linear.seed=9"])
    again = gsa.read(out)["linear"]
    assert again.fingerprint != first.fingerprint and json.loads(again.design)["seed"] == 9
    np.testing.assert_allclose(again.result("rise_time_s").values["mu"], A_LINEAR, atol=1e-9)


def test_cli_analyse_any_metric_and_its_errors(results, tmp_path):
    res = CliRunner().invoke(
        app, ["analyse", str(results), "--study", "linear", "--metric", "rise_time_s", "--json"]
    )
    assert res.exit_code == 0, res.output
    (a,) = json.loads(res.stdout)
    assert a["study"] == "linear"
    np.testing.assert_allclose(a["metrics"]["rise_time_s"]["mu_star"], np.abs(A_LINEAR), atol=1e-9)
    table = CliRunner().invoke(app, ["analyse", str(results), "--study", "ishigami"])
    assert table.exit_code == 0 and "| controller.model.beta_e | 0.3" in table.stdout
    for args, start in (
        (["--metric", "overshoot"], "--metric overshoot: not a metric"),
        (["--study", "nope"], "--study nope: not a sampled study of the file"),
    ):
        bad = CliRunner().invoke(app, ["analyse", str(results), *args])
        assert bad.exit_code == 2 and bad.stderr.startswith(f"ehbench: error: {start}"), bad.stderr
        assert len(bad.stderr.splitlines()) == 1


def test_figures_and_the_report_read_the_analyses(results, tmp_path):
    from ehbench.report.build import build_report
    from ehbench.report.gsa_figures import gsa_figures

    figs = dict(gsa_figures(results))
    assert set(figs) == {"sobol_ishigami", "morris_linear"}
    assert len([ax for ax in figs["sobol_ishigami"].axes if ax.get_visible()]) == 1
    s = build_report(results, tmp_path / "report")
    names = {p.name for p in s.files}
    assert {"sobol_ishigami.png", "morris_linear.png"} <= names
    assert not any(n.startswith("group_ishigami") for n in names)  # 5120 runs: not as transients
    assert "sobol_ishigami" in (tmp_path / "report" / "index.html").read_text()
