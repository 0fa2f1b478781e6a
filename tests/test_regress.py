"""ehbench.analysis.regress and ehbench.analysis.history on synthetic runs: bands, NaN,
status, missing and new runs, label matching, tolerance overrides, the baseline file (exact
round trip, malformed files with their key paths), and the history with its trend figure.
No simulation."""

from __future__ import annotations

import json
import math
import random
import struct
from pathlib import Path

import pytest
from typer.testing import CliRunner

from ehbench.analysis import regress as rg
from ehbench.analysis.history import (
    HistoryError,
    append_history,
    history_entry,
    history_figure,
    read_history,
    trend_figure,
)
from ehbench.cli import app
from ehbench.sim.metrics import ALL_METRIC_KEYS, METRIC_KEYS

KEYS = ("overshoot_pct", "rise_time_s")
TOL = {"overshoot_pct": rg.Tolerance(abs=0.1, rel=0.01), "rise_time_s": rg.Tolerance(1e-3, 0)}


def run(rid: str, study: str = "s", label: str | None = None, status: str = "ok",
        overshoot: float = 5.0, rise: float = 0.03) -> rg.Run:  # fmt: skip
    """A run with the two KEYS metrics."""
    listing = (study, label if label is not None else f"{study}: {rid}")
    return rg.Run(rid, (listing,), "nlc", status, {"overshoot_pct": overshoot, "rise_time_s": rise})


def base(*runs: rg.Run, studies=None, per_run=None) -> rg.Baseline:
    return rg.Baseline("t", KEYS, rg.Tolerances(TOL, studies or {}, per_run or {}), runs)


def failing(cmp: rg.Comparison) -> list[tuple[str, str]]:
    return [(r.run_id, r.metric) for r in cmp.failures]


# --- bands and values ---------------------------------------------------------------------


@pytest.mark.parametrize(
    ("b", "new", "fails"),
    [
        (5.0, 5.0 + 0.05, False),  # band = max(0.1, 0.05) = 0.1: inside
        (5.0, 5.0 - 0.0999, False),
        (5.0, 5.0 + 0.1001, True),  # just outside the absolute band
        (50.0, 50.0 + 0.49, False),  # band = max(0.1, 0.5) = 0.5: the relative band rules
        (50.0, 50.0 + 0.51, True),
        (-50.0, -50.0 - 0.49, False),  # |baseline|
        (0.0, 0.09, False),
        (0.0, -0.11, True),
    ],
)
def test_band_is_max_of_abs_and_rel(b: float, new: float, fails: bool) -> None:
    cmp = rg.compare(base(run("r", overshoot=b)), [run("r", overshoot=new)])
    assert (("r", "overshoot_pct") in failing(cmp)) is fails
    row = next(r for r in cmp.rows if r.metric == "overshoot_pct")
    assert row.band == max(0.1, 0.01 * abs(b))
    assert row.diff == new - b


def test_nan_against_nan_passes_nan_against_a_number_fails() -> None:
    nan = math.nan
    old = base(run("a", overshoot=nan), run("b", overshoot=nan), run("c"))
    cmp = rg.compare(
        old, [run("a", overshoot=nan), run("b", overshoot=1.0), run("c", overshoot=nan)]
    )
    assert failing(cmp) == [("b", "overshoot_pct"), ("c", "overshoot_pct")]
    notes = {r.run_id: r.note for r in cmp.failures}
    assert notes == {"b": "NaN vs a number", "c": "a number vs NaN"}
    assert rg.compare_values(math.inf, math.inf, rg.Tolerance())[0] is False
    assert rg.compare_values(math.inf, -math.inf, rg.Tolerance())[0] is True


def test_status_change_between_classes_is_a_regression() -> None:
    cmp = rg.compare(
        base(run("a"), run("b", status="unstable: piston at an end stop"), run("c")),
        [run("a", status="unstable: non-finite state"),
         run("b", status="unstable: pressure outside [0, 1.5 p_S]"), run("c", status="error")],
    )  # fmt: skip
    assert failing(cmp) == [("a", "status"), ("c", "status")]  # unstable -> unstable passes
    assert cmp.failures[0].note == "status changed (ok -> unstable)"
    assert cmp.counts()["status_changed"] == 2


def test_missing_run_fails_new_run_is_listed_and_passes() -> None:
    cmp = rg.compare(base(run("a"), run("gone")), [run("a")])
    assert failing(cmp) == [("gone", "run")]
    assert cmp.failures[0].note == "run missing from the new results"
    cmp = rg.compare(base(run("a")), [run("a"), run("extra")])
    assert cmp.passed
    shown = cmp.shown(show_all=False)
    assert [(r.run_id, r.metric, r.new) for r in shown] == [("extra", "run", "new")]
    assert cmp.counts()["new"] == 1


def test_rehashed_run_is_matched_by_study_and_label_and_compared() -> None:
    b = base(run("old1", "ko", "ko: k_o=500"), run("old2", "ko", "ko: k_o=750"))
    new = [run("new2", "ko", "ko: k_o=750", overshoot=9.0), run("new1", "ko", "ko: k_o=500")]
    cmp = rg.compare(b, new)
    assert [(p.base.run_id, p.new.run_id, p.matched_by) for p in cmp.pairs] == [
        ("old1", "new1", rg.BY_LABEL), ("old2", "new2", rg.BY_LABEL)]  # fmt: skip
    assert failing(cmp) == [("new2", "overshoot_pct")]
    changed = [r.note for r in cmp.rows if r.metric == "run"]
    assert changed == [f"case changed: run id old{j} -> new{j}, matched by (study, label)"
                       for j in (1, 2)]  # fmt: skip
    assert cmp.counts()["by_label"] == 2 and cmp.counts()["by_run_id"] == 0


def test_run_id_match_takes_precedence_over_labels() -> None:
    b = base(run("a", "s", "x"), run("b", "s", "y"))
    cmp = rg.compare(b, [run("b", "s", "x"), run("a", "s", "y")])  # labels swapped
    assert all(p.matched_by == rg.BY_ID and p.base.run_id == p.new.run_id for p in cmp.pairs)


def test_a_shared_case_that_splits_is_compared_on_both_sides() -> None:
    """The nominal case listed in two groups; the base k_o changes, so the 'comparison'
    listing becomes a new case while the ko group's k_o=750 keeps the old run id."""
    nom = rg.Run("nom", (("comparison", "nlc"), ("ko", "k_o=750")), "nlc", "ok",
                 {"overshoot_pct": 5.0, "rise_time_s": 0.03})  # fmt: skip
    new = [rg.Run("nom2", (("comparison", "nlc"),), "nlc", "ok",
                  {"overshoot_pct": 6.0, "rise_time_s": 0.03}),
           rg.Run("nom", (("ko", "k_o=750"),), "nlc", "ok", dict(nom.metrics))]  # fmt: skip
    cmp = rg.compare(base(nom), new)
    assert [(p.new.run_id, p.matched_by, p.listings) for p in cmp.pairs] == [
        ("nom", rg.BY_ID, (("ko", "k_o=750"),)),
        ("nom2", rg.BY_LABEL, (("comparison", "nlc"),))]  # fmt: skip
    assert [(r.run_id, r.label, r.metric) for r in cmp.failures] == [
        ("nom2", "nlc", "overshoot_pct")]  # fmt: skip
    assert cmp.counts()["new"] == 0 and cmp.counts()["missing"] == 0


def test_unmatched_labels_give_missing_and_new() -> None:
    cmp = rg.compare(base(run("a", "s", "x")), [run("b", "s", "other")])
    assert failing(cmp) == [("a", "run")]
    assert [r.note for r in cmp.rows if r.run_id == "b"] == [
        "new run, not in the baseline (not a failure)"]  # fmt: skip


# --- tolerance overrides ------------------------------------------------------------------


def test_overrides_study_then_run_then_wildcard() -> None:
    r1, r2 = run("r1", "loose"), run("r2", "loose")
    studies = {"loose": {"overshoot_pct": {"abs": 2.0}}}
    per_run = {"r2": {"*": {"abs": 0.0, "rel": 0.0}}}
    b = base(r1, r2, studies=studies, per_run=per_run)
    cmp = rg.compare(b, [run("r1", "loose", overshoot=6.5), run("r2", "loose", overshoot=5.01)])
    assert failing(cmp) == [("r2", "overshoot_pct")]  # run override (exact) beats the study
    tol = rg.tolerance_for(b.tolerances, "overshoot_pct", r1, None)
    assert tol == rg.Tolerance(abs=2.0, rel=0.01)  # fields not overridden come from default
    assert rg.tolerance_for(b.tolerances, "rise_time_s", r1, None) == TOL["rise_time_s"]


def test_run_override_by_label_and_tightest_of_several_studies() -> None:
    shared = rg.Run("n", (("a", "nominal"), ("b", "nominal b")), "nlc", "ok",
                    {"overshoot_pct": 5.0, "rise_time_s": 0.03})  # fmt: skip
    tols = rg.Tolerances(TOL, {"a": {"overshoot_pct": {"abs": 3.0}},
                               "b": {"overshoot_pct": {"abs": 0.5}}})  # fmt: skip
    assert rg.tolerance_for(tols, "overshoot_pct", shared, None).abs == 0.5
    tols = rg.Tolerances(TOL, {}, {"nominal b": {"overshoot_pct": {"rel": 0.5}}})
    assert rg.tolerance_for(tols, "overshoot_pct", shared, None).band(5.0) == 2.5


def test_every_metric_has_a_default_tolerance() -> None:
    assert set(rg.DEFAULT_ABS) == set(METRIC_KEYS)
    tols = rg.default_tolerances()
    assert list(tols.default) == list(ALL_METRIC_KEYS)
    assert tols.default["chatter_rate_hz_down"] == rg.Tolerance(0.0, rg.DEFAULT_REL)


def test_default_tolerances_catch_one_percent_and_pass_rounding() -> None:
    """rel 1e-6: a 1 % change of any nonzero metric fails; 1000 ulp passes."""
    tols = rg.default_tolerances()
    for key, value in (("rise_time_s", 0.0367), ("overshoot_pct", 0.06),
                       ("steady_state_error_N", -0.96), ("peak_current_mA", 2.46),
                       ("chatter_rate_hz", 19.19)):  # fmt: skip
        tol = tols.default[key]
        assert rg.compare_values(value, value * 1.01, tol)[0], key
        assert not rg.compare_values(value, value + 1000 * math.ulp(value), tol)[0], key


# --- the baseline file --------------------------------------------------------------------


def _random_floats(n: int, seed: int = 4) -> list[float]:
    rnd = random.Random(seed)
    out = []
    while len(out) < n:
        v = struct.unpack("<d", rnd.getrandbits(64).to_bytes(8, "little"))[0]
        if math.isfinite(v):
            out.append(v)
    return out + [0.0, -0.0, 5e-324, 1.7976931348623157e308, 0.1 + 0.2]


def test_baseline_file_round_trips_every_float_bit_for_bit(tmp_path: Path) -> None:
    values = _random_floats(200)
    runs = tuple(rg.Run(f"r{j}", (("s", f"s: {j}"),), "nlc", "ok",
                        {"overshoot_pct": v, "rise_time_s": [math.nan, math.inf, -math.inf][j % 3]})
                 for j, v in enumerate(values))  # fmt: skip
    path = tmp_path / "b.json"
    rg.write_baseline(path, base(*runs))
    text = path.read_text()
    assert "NaN" in text and "Infinity" in text
    json.loads(text, parse_constant=lambda c: pytest.fail(f"bare {c} in the file"))
    back = rg.load_baseline(path)
    for a, b in zip(runs, back.runs, strict=True):
        assert struct.pack("<d", a.metrics["overshoot_pct"]) == struct.pack(
            "<d", b.metrics["overshoot_pct"])  # fmt: skip
        x, y = a.metrics["rise_time_s"], b.metrics["rise_time_s"]
        assert (math.isnan(x) and math.isnan(y)) or x == y
    assert rg.baseline_to_json(back) == text
    assert rg.compare(back, runs).passed


def _doc(tmp_path: Path) -> dict:
    path = tmp_path / "ok.json"
    rg.write_baseline(path, base(run("r1")))
    return json.loads(path.read_text())


BAD = [
    (lambda d: d.update(format="other"), "not an ehbench baseline"),
    (lambda d: d.update(format_version=99), "format_version: 99 is newer"),
    (lambda d: d.pop("runs"), "runs: missing"),
    (
        lambda d: d["tolerances"]["default"].pop("rise_time_s"),
        "tolerances.default.rise_time_s: missing",
    ),  # fmt: skip
    (
        lambda d: d["tolerances"]["default"]["rise_time_s"].update(abs=-1),
        "tolerances.default.rise_time_s.abs: -1.0 is not a finite number >= 0",
    ),
    (
        lambda d: d["tolerances"]["default"]["rise_time_s"].update(tol=1),
        "tolerances.default.rise_time_s.tol: unknown key",
    ),
    (
        lambda d: d["tolerances"].update(studies={"ko": {"overshot_pct": {"abs": 1}}}),
        "tolerances.studies.ko.overshot_pct: not a metric of this baseline",
    ),
    (lambda d: d["tolerances"].update(extra={}), "tolerances.extra: unknown key"),
    (
        lambda d: d["runs"]["r1"]["metrics"].update(rise_time_s="fast"),
        'runs.r1.metrics.rise_time_s: expected a number, "NaN"',
    ),
    (
        lambda d: d["runs"]["r1"]["metrics"].update(iae_Ns=1.0),
        "runs.r1.metrics.iae_Ns: not in metric_keys",
    ),
    (lambda d: d["runs"]["r1"].update(listings=["s"]), "runs.r1.listings: expected a list of"),
    (lambda d: d["runs"]["r1"].pop("status"), "runs.r1.status: missing"),
]


@pytest.mark.parametrize(("mutate", "message"), BAD)
def test_malformed_baseline_names_the_key_path(tmp_path: Path, mutate, message: str) -> None:
    doc = _doc(tmp_path)
    mutate(doc)
    path = tmp_path / "bad.json"
    path.write_text(json.dumps(doc))
    with pytest.raises(rg.BaselineError) as exc:
        rg.load_baseline(path)
    assert str(exc.value).startswith(f"{path}: ")
    assert message in str(exc.value)


def test_not_json_and_missing_file(tmp_path: Path) -> None:
    (tmp_path / "x.json").write_text("{nope")
    with pytest.raises(rg.BaselineError, match=r"x.json: not valid JSON \(line 1"):
        rg.load_baseline(tmp_path / "x.json")
    with pytest.raises(rg.BaselineError, match="no such baseline file"):
        rg.load_baseline(tmp_path / "none.json")


def test_update_keeps_tolerances_and_says_what_changed() -> None:
    old = base(run("a"), run("b"), run("c", "ko", "ko: 1"), studies={"s": {"*": {"rel": 0.5}}})
    runs = (run("a"), run("b", overshoot=6.0), run("c2", "ko", "ko: 1"), run("d"))
    new = rg.updated(old, runs, "t", KEYS, {})
    assert new.tolerances.studies == {"s": {"*": {"rel": 0.5}}}
    assert new.tolerances.default == TOL
    lines = rg.describe_update(old, new)
    assert "moved b s: b overshoot_pct: 5 -> 6 (within tolerance)" in lines
    assert "case changed: c2 ko: 1" in lines
    assert "added d s: d" in lines
    assert not any(line.startswith("moved a") for line in lines)
    assert rg.describe_update(new, new) == ["no change"]


# --- output ---------------------------------------------------------------------------------


def test_outputs_show_failures_only_unless_all() -> None:
    cmp = rg.compare(base(run("a"), run("b")), [run("a"), run("b", overshoot=7.0)])
    text = rg.format_text(cmp, "new.h5", "b.json")
    assert "FAIL: 1 regression\n" in text and "overshoot_pct" in text
    assert "rise_time_s" not in text
    assert text.count("\n") == 3 + 1 + 2  # summary, blank, header and one row
    assert "rise_time_s" in rg.format_text(cmp, "new.h5", "b.json", show_all=True)
    md = rg.format_md(cmp, "new.h5", "b.json")
    assert "| b s: b | overshoot_pct | 5 | 7 | 2 | 0.4 | 0.1 | FAIL |" in md
    doc = json.loads(rg.format_json(cmp, "new.h5", "b.json", show_all=True))
    assert doc["passed"] is False and len(doc["rows"]) == 2 * 3
    assert doc["counts"]["metrics_failed"] == 1


def _cli(*args: str):
    return CliRunner().invoke(app, [str(a) for a in args])


def test_cli_bad_usage_exits_2_with_one_line(tmp_path: Path) -> None:
    path = tmp_path / "b.json"
    rg.write_baseline(path, base(run("a")))
    cases = [
        (("regress", tmp_path / "none.h5", "--baseline", path), "none.h5: no such results file"),
        (
            ("regress", tmp_path / "none.h5", "--baseline", tmp_path / "x.json"),
            "x.json: no such baseline file",
        ),
        (("regress", "r.h5", "--baseline", path, "--md", "--json"), "--md and --json"),
        (("regress", "r.h5", "--baseline", path, "--trend", "t.png"), "--trend: needs --history"),
        (("baseline", "update", tmp_path / "none.h5", "--baseline", path), "none.h5: no such"),
    ]
    for args, start in cases:
        result = _cli(*args)
        assert result.exit_code == 2, (args, result.output)
        lines = result.stderr.splitlines()
        assert len(lines) == 1 and start in lines[0], (args, result.stderr)
    assert _cli("regress", "r.h5").exit_code == 2  # --baseline is required


# --- history ------------------------------------------------------------------------------


def _entry(day: int, passed: bool, overshoot: float) -> dict:
    runs = [run("n", overshoot=overshoot), run("x", status="unstable: non-finite state")]
    b = base(run("n", overshoot=5.0 if passed else 0.0), run("x", status="unstable: y"))
    entry = history_entry(runs, {"git_commit": "abc", "spec_name": "t"}, rg.compare(b, runs),
                          {"holds": 12, "does not hold": 1, "undecided": 0},
                          f"2026-01-{day:02d}T03:00:00Z")  # fmt: skip
    entry["nominal"] = {"run_id": "n", "label": "n", "status": "ok",
                        "metrics": {"overshoot_pct": overshoot, "rise_time_s": "NaN"}}  # fmt: skip
    return entry


def test_history_lines_and_trend_figure(tmp_path: Path) -> None:
    path = tmp_path / "h" / "history.jsonl"
    assert history_figure(path) is None
    for day, passed in ((1, True), (2, True), (3, False)):
        append_history(path, _entry(day, passed, 5.0))
    entries = read_history(path)
    assert [e["regression"]["passed"] for e in entries] == [True, True, False]
    assert entries[0]["runs"] == {"ok": 1, "unstable": 1, "error": 0}
    assert entries[0]["git_commit"] == "abc" and entries[0]["claims"]["holds"] == 12
    assert entries[2]["regression"]["failures"] == 1
    fig = history_figure(path)
    assert len(fig.axes) == 7 + 1  # six metrics and the status panel, with its twin axis
    assert fig.axes[0].get_title() == "nominal NLC: overshoot"
    assert list(fig.axes[0].lines[0].get_ydata()) == [5.0, 5.0, 5.0]
    assert any(line.get_color() == "red" for line in fig.axes[0].lines)  # the failed night
    fig.savefig(tmp_path / "t.png")
    assert (tmp_path / "t.png").stat().st_size > 10_000
    # one line, all NaN: still draws every panel, with the NaN kept (not dropped or zeroed);
    # a NaN overshoot against the baseline's 5 % is a regression, so that night is crossed
    night = _entry(1, True, math.nan)
    assert night["regression"]["passed"] is False
    one = trend_figure([night])
    assert len(one.axes) == 7 + 1
    assert one.axes[0].get_title() == "nominal NLC: overshoot"
    (y,) = one.axes[0].lines[0].get_ydata()
    assert math.isnan(y)
    assert any(line.get_color() == "red" for line in one.axes[0].lines)
    assert one.get_suptitle() == "nightly history: 1 runs, 2026-01-01T03:00:00Z"


def test_history_bad_line_names_it(tmp_path: Path) -> None:
    path = tmp_path / "history.jsonl"
    append_history(path, _entry(1, True, 5.0))
    with open(path, "a") as fh:
        fh.write("{truncated\n")
    with pytest.raises(HistoryError, match=r"history.jsonl:2: not a JSON line"):
        read_history(path)


def test_report_history_item_embeds_the_trend(tmp_path: Path) -> None:
    """The report adds the trend figure when given a history with lines, nothing otherwise."""
    from ehbench.report.build import history_item

    path = tmp_path / "history.jsonl"
    assert history_item(path, tmp_path) is None  # no file
    assert history_item(None, tmp_path) is None
    for day in (1, 2):
        append_history(path, _entry(day, True, 5.0))
    drawn = history_item(path, tmp_path)
    assert drawn is not None and drawn.item.title == "Nightly metrics history"
    assert {p.name for p in drawn.files} == {"trend.png", "trend.svg"}
    assert all(p.stat().st_size > 5_000 for p in drawn.files)


# --- a baseline of another spec (issue 15) ---------------------------------------------------

GOOD_H5 = Path(__file__).resolve().parent / "bad_inputs" / "good.h5"  # spec 'tiny', 2 runs


def test_regress_against_a_baseline_of_another_spec_exits_2_naming_both(tmp_path: Path) -> None:
    runs, prov = rg.read_runs(GOOD_H5)
    keys = list(prov["metric_keys"])
    other, same = tmp_path / "smoke.json", tmp_path / "tiny.json"
    rg.write_baseline(other, rg.updated(None, runs, "smoke", keys, {}))
    rg.write_baseline(same, rg.updated(None, runs, "tiny", keys, {}))
    result = _cli("regress", GOOD_H5, "--baseline", other)
    assert result.exit_code == 2, result.output
    assert result.stderr.splitlines() == [
        f"ehbench: error: baseline {other} is of spec 'smoke', the results {GOOD_H5} of spec 'tiny'"
    ]
    before = other.read_text()
    update = _cli("baseline", "update", GOOD_H5, "--baseline", other)
    assert update.exit_code == 2 and "is of spec 'smoke'" in update.stderr
    assert other.read_text() == before  # not replaced
    control = _cli("regress", GOOD_H5, "--baseline", same)  # same spec, same runs: passes
    assert control.exit_code == 0, control.output
