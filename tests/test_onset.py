"""The onset gain (docs/onset.md): the bracket-and-bisect search on synthetic monotone
criteria (no simulation), k_onset of the real rig with its bracket ends re-simulated, the
``/onset`` group of a results file (round trip, lock, old files) and ``ehbench onset``."""

from __future__ import annotations

import dataclasses
import json
import math
import shutil
from pathlib import Path

import pytest
from typer.testing import CliRunner

from ehbench import store
from ehbench.cli import app
from ehbench.tune import onset
from ehbench.tune.onset import OnsetError, bracket_and_bisect

ROOT = Path(__file__).resolve().parents[1]
OLD = ROOT / "tests" / "data" / "smoke-v1.h5"

SPEC = """\
name: {name}
rig: {{preset: paper}}
controller:
  kind: {kind}
  k_o: 750 1/s
reference: {{kind: pulse, F0: 0 N, F1: 3 kN, t_on: 0.05 s, t_off: 0.2 s, T: 0.02 s}}
sim: {{Ts: 1 ms, duration: 0.3 s, substeps: 10}}
groups:
  {group}:
    vary: {{controller.k_o: [500, 750]}}
"""


def _spec(tmp_path: Path, name="t", group="ko", kind="nlc") -> Path:
    path = tmp_path / f"{name}.yaml"
    path.write_text(SPEC.format(name=name, group=group, kind=kind))
    return path


def _invoke(*args):
    return CliRunner().invoke(app, [str(a) for a in args])


def _one_line_error(result, start: str) -> None:
    assert result.exit_code == 2, result.output
    lines = result.stderr.splitlines()
    assert len(lines) == 1 and lines[0].startswith("ehbench: error: " + start), result.stderr


def _counting(threshold: float):
    calls: list[float] = []

    def meets(k: float) -> bool:
        calls.append(k)
        return k >= threshold

    return meets, calls


def _bisections(ratio: float, tol: float = 0.01) -> int:
    """Geometric bisections that bring a bracket of this ratio to a relative width <= tol."""
    return math.ceil(math.log2(math.log(ratio) / math.log1p(tol)))


# --- the search, on synthetic criteria ------------------------------------------------------


@pytest.mark.parametrize("threshold", [751.0, 1000.0, 1388.0, 1500.0, 2345.6, 9000.0])
def test_bisection_finds_the_threshold_within_1_percent(threshold):
    meets, calls = _counting(threshold)
    b = bracket_and_bisect(meets)
    assert b.k_lo < threshold <= b.k_hi  # the bracket holds the threshold
    assert b.k_hi / b.k_lo - 1 <= 0.01
    assert abs(b.k_onset / threshold - 1) <= 0.01
    assert math.isclose(b.k_onset, math.sqrt(b.k_lo * b.k_hi))
    doublings = math.ceil(math.log2(threshold / 750.0))  # 750 -> 1500 -> ... until >= threshold
    assert b.n_evals == len(calls) == len(set(calls)) == 1 + doublings + _bisections(2.0)
    assert not b.downward and b.note == ""


def test_an_onset_between_750_and_1500_takes_9_runs():
    meets, calls = _counting(1388.0)
    assert bracket_and_bisect(meets).n_evals == 9 == len(calls)


def test_the_search_goes_down_when_750_already_meets_the_criterion():
    meets, calls = _counting(300.0)
    b = bracket_and_bisect(meets)
    assert b.downward and "downward" in b.note
    assert b.k_lo < 300.0 <= b.k_hi and b.k_hi / b.k_lo - 1 <= 0.01
    assert calls[:3] == [750.0, 375.0, 187.5]  # halving until clean
    assert b.n_evals == 3 + _bisections(2.0)


def test_no_onset_below_the_limit_is_infinite():
    meets, calls = _counting(math.inf)
    b = bracket_and_bisect(meets)
    assert b.k_onset == math.inf and b.k_hi == math.inf and b.k_lo == 1e5
    assert calls[-1] == 1e5 and max(calls) == 1e5  # the last doubling clipped to 1e5
    assert "no onset below 100000 1/s" in b.note and b.n_evals == 9  # 750 x 2^0..7, 1e5


def test_a_criterion_met_everywhere_reports_no_clean_gain():
    meets, calls = _counting(0.0)
    b = bracket_and_bisect(meets)
    assert (b.k_onset, b.k_lo, b.k_hi) == (0.0, 0.0, 1.0) and b.downward
    assert calls[-1] == 1.0


def test_the_criterion_of_a_probe():
    p = onset.Probe(1000.0, 1.99, 0.0, "ok")
    assert not p.meets  # the negative control of the three conditions below
    assert dataclasses.replace(p, overshoot_pct=2.01).meets
    assert dataclasses.replace(p, oscillates=1.0).meets
    for verdict in ("limit_cycle", "saturated", "unstable"):
        assert dataclasses.replace(p, verdict=verdict).meets
    assert not dataclasses.replace(p, overshoot_pct=math.nan).meets  # NaN: the verdict decides


# --- the real rig -------------------------------------------------------------------------


def test_onset_on_the_robustness_spec_nominal_reference():
    from ehbench.study.groups import expand
    from ehbench.study.spec import load_spec

    listed = [c for c in expand(load_spec(ROOT / "experiments" / "robustness.yaml"))
              if c.study == "ko"]  # fmt: skip
    cases = [c.case for c in listed]
    template = onset.template_of(cases, "ko")
    result = onset.find_onset(template)
    b = result.bracket
    assert 750.0 <= b.k_lo < b.k_onset < b.k_hi < 1e5
    assert b.k_hi / b.k_lo - 1 <= 0.01
    assert b.n_evals == 1 + math.ceil(math.log2(b.k_hi / 750.0)) + _bisections(2.0)
    lo, hi = onset.probe(template, b.k_lo), onset.probe(template, b.k_hi)  # re-simulated
    assert not lo.meets and lo == result.lo
    assert hi.meets and hi == result.hi
    assert onset.probe(template, 750.0).verdict == "ok"  # the nominal gain is clean
    # the template's run id is that of the group's own case at k_start = 750 1/s
    assert result.template_run_id == next(c.run_id for c in listed if c.case.controller.k_o == 750)


def test_with_gain_changes_only_k_o(nominal_case):
    case = onset.with_gain(nominal_case, 1234.0)
    assert case.controller.k_o == 1234.0
    assert dataclasses.replace(case.controller, k_o=nominal_case.controller.k_o) == (
        nominal_case.controller
    )
    assert (case.rig, case.reference, case.sim) == (
        nominal_case.rig, nominal_case.reference, nominal_case.sim
    )  # fmt: skip


def test_template_of_refuses_other_controllers_and_other_varied_keys(nominal_case):
    valve = dataclasses.replace(nominal_case.rig.valve, Cv1=2.9e-9)
    other = dataclasses.replace(
        nominal_case, rig=dataclasses.replace(nominal_case.rig, valve=valve)
    )
    with pytest.raises(OnsetError, match="varies more than controller.k_o"):
        onset.template_of([nominal_case, other], "ko")
    assert onset.template_of([nominal_case, onset.with_gain(nominal_case, 500.0)], "ko")
    pid = dataclasses.replace(nominal_case, controller_kind="pid")
    with pytest.raises(OnsetError, match="NLC"):
        onset.template_of([pid], "ko")


# --- the /onset group of a results file ------------------------------------------------------


def _result(suffix: str = "", **kw) -> store.OnsetResult:
    base = dict(k_onset=1307.0, k_lo=1303.0, k_hi=1310.1, criterion=onset.CRITERION, n_runs=9,
                suffix=suffix, group=f"ko{suffix}", template_run_id="abc",
                overshoot_lo_pct=0.96, oscillates_lo=0.0, verdict_lo="ok",
                overshoot_hi_pct=0.98, oscillates_hi=0.0, verdict_hi="limit_cycle")  # fmt: skip
    return store.OnsetResult(**{**base, **kw})


def test_write_read_round_trip_keeps_the_runs(tmp_path):
    out = tmp_path / "r.h5"
    shutil.copyfile(OLD, out)
    before = [r.to_json() for r in store.read_table(out)]
    results = {"": _result(), "_alt": _result("_alt", k_onset=math.inf, k_hi=math.inf,
                                               downward=True, note="n")}  # fmt: skip
    store.write_onset(out, results)
    assert store.read_onset(out) == results
    assert [r.to_json() for r in store.read_table(out)] == before  # the runs untouched
    assert json.loads(json.dumps(results["_alt"].to_json()))["k_onset"] is None
    store.write_onset(out, {"": _result(k_onset=1.0)})  # the whole group is replaced
    assert store.read_onset(out) == {"": _result(k_onset=1.0)}
    assert not list(tmp_path.glob(".*tmp"))  # no copy left beside it


def test_an_old_file_without_onset_reads_as_empty():
    assert store.read_onset(OLD) == {}


def test_result_lines():
    lines = _result().lines()
    assert lines[0] == ("onset (nominal reference): k_onset = 1307 1/s in [1303, 1310], "
                        "k_onset/750 = 1.74, 9 runs")  # fmt: skip
    assert "verdict limit_cycle" in lines[2]
    inf = _result("_alt", k_onset=math.inf, k_lo=1e5, k_hi=math.inf).lines()[0]
    assert inf.startswith("onset (second reference): no onset below 100000 1/s")


# --- ehbench onset ----------------------------------------------------------------------------


def test_cli_onset_stores_reuses_and_forces(tmp_path, monkeypatch):
    spec, out = _spec(tmp_path), tmp_path / "r.h5"
    assert _invoke("run", spec, "-o", out, "-j", "1").exit_code == 0
    before = [r.to_json() for r in store.read_table(out)]
    printed = _invoke("onset", spec)  # without -o: prints only
    assert printed.exit_code == 0, printed.output
    assert printed.output.startswith("onset (nominal reference): k_onset = ")
    assert store.read_onset(out) == {}
    res = _invoke("onset", spec, "-o", out, "--json")
    assert res.exit_code == 0, res.output
    got = json.loads(res.output)[""]
    stored = store.read_onset(out)[""]
    assert got == stored.to_json() and stored.k_lo < stored.k_onset < stored.k_hi
    assert [r.to_json() for r in store.read_table(out)] == before

    def no_search(*_a, **_k):
        raise AssertionError("searched again")

    monkeypatch.setattr(onset, "find_onset", no_search)
    again = _invoke("onset", spec, "-o", out)
    assert again.exit_code == 0 and "stored result reused" in again.output
    assert f"unchanged: {out}:/onset" in again.output  # nothing new: the file is not rewritten
    assert isinstance(_invoke("onset", spec, "-o", out, "--force").exception, AssertionError)


def test_cli_onset_takes_the_lock(tmp_path):
    spec, out = _spec(tmp_path), tmp_path / "r.h5"
    assert _invoke("run", spec, "-o", out, "-j", "1").exit_code == 0
    with store.lock(out):
        _one_line_error(_invoke("onset", spec, "-o", out), f"{out}: in use")
    assert store.read_onset(out) == {}


def test_cli_onset_errors(tmp_path):
    _one_line_error(_invoke("onset", _spec(tmp_path, group="gain")), "spec 't': no group 'ko'")
    _one_line_error(
        _invoke("onset", _spec(tmp_path, name="p", kind="nlc_pl")),
        "group 'ko': the onset gain is defined for the NLC",
    )
    missing = tmp_path / "none.h5"
    _one_line_error(_invoke("onset", _spec(tmp_path), "-o", missing), f"{missing}: no such")
    out = tmp_path / "old.h5"
    shutil.copyfile(OLD, out)
    _one_line_error(_invoke("onset", _spec(tmp_path), "-o", out), f"{out}: made from spec")
