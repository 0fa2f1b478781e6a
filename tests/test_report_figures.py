"""The transient figures' error panel and plateau inset, the marking and clipping of runs
whose verdict is not ok, and the navigation and labels of the second reference."""

from __future__ import annotations

import re
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest

from ehbench.report import figures as fg
from ehbench.report import metric_figures as mf
from ehbench.report.cases import set_heading, verdict_counts, verdict_of
from ehbench.report.drawing import clip_notes
from ehbench.report.html import FigureItem, nested

STEP = 3e3  # [N]
T_ON, T_OFF = 0.1, 0.6  # [s]


def _windows() -> list[fg.Window]:
    return [
        fg.Window("apply", 0.05, 0.3, T_ON, 0.0, STEP),
        fg.Window("remove", 0.55, 0.8, T_OFF, STEP, 0.0),
    ]


def _trace(label: str, lag: float = 0.0, offset: float = 0.0, **kw) -> fg.Trace:
    """A smooth pulse F_d and a force that lags it by ``lag`` [s] and settles ``offset`` [N]
    above it; settled levels as the report computes them (target + offset)."""
    t = np.arange(1000) * 1e-3
    F_d = STEP * 0.5 * (np.tanh((t - T_ON) / 0.02) - np.tanh((t - T_OFF) / 0.02))
    F = STEP * 0.5 * (np.tanh((t - T_ON - lag) / 0.02) - np.tanh((t - T_OFF - lag) / 0.02))
    F = F + offset * (F_d / STEP)
    ch = {"F": F, "F_d": F_d, "i": 1e-6 * np.gradient(F), "x_p": F / 3e6}
    return fg.Trace(label, "#123456", t, ch, settled=(STEP + offset, 0.0), **kw)


def _main(fig) -> list:
    return [ax for ax in fig.axes if ax.get_label() in fg.PANELS]


def _insets(fig) -> list:
    return [c for ax in fig.axes for c in ax.child_axes if c.get_label() == "inset"]


def test_panels_error_equals_fd_minus_f_and_inset_on_the_settled_level():
    traces = [_trace("a", lag=0.002, offset=12.0), _trace("b", lag=0.004, offset=-4.0)]
    fig = fg.transient_figure("T", traces, _windows(), ("force", "error", "current"))
    main = _main(fig)
    # row-major: (force apply, force remove), (error ...), (current ...)
    assert [ax.get_label() for ax in main] == [
        "force",
        "force",
        "error",
        "error",
        "current",
        "current",
    ]
    assert len(_insets(fig)) == 2  # one per window, in the force panels
    assert "F_d - F [N]" in main[2].get_ylabel()
    for ax, w in ((main[2], _windows()[0]), (main[3], _windows()[1])):
        lines = [ln for ln in ax.get_lines() if not ln.get_label().startswith("_")]
        assert [ln.get_label() for ln in lines] == ["a", "b"]
        for ln, tr in zip(lines, traces, strict=True):
            m = (tr.t >= w.start) & (tr.t <= w.stop)
            expected = tr.channels["F_d"][m] - tr.channels["F"][m]
            assert np.array_equal(ln.get_xdata(), tr.t[m])
            assert np.array_equal(ln.get_ydata(), expected)  # exact: the same subtraction
    # the inset: median settled level of the clean runs +- 3 % of the step [kN]
    half = 1e-3 * fg.INSET_FRACTION * STEP
    for inset, centre in zip(_insets(fig), (1e-3 * (STEP + 4.0), 0.0), strict=True):
        lo, hi = inset.get_ylim()
        assert lo == pytest.approx(centre - half, abs=1e-12)
        assert hi == pytest.approx(centre + half, abs=1e-12)
        assert inset.get_xlim()[0] in (T_ON, T_OFF)
    # a 12 N offset (0.4 % of the step) is an eighth of the inset's height: visible there,
    # and below one pixel row of the 3 kN force axis
    assert 12.0 / (2 * fg.INSET_FRACTION * STEP) > 0.05


def test_inset_falls_back_on_the_target_without_settled_levels():
    tr = _trace("a")
    tr = fg.Trace(tr.label, tr.colour, tr.t, tr.channels)  # settled unknown
    fig = fg.transient_figure("T", [tr], _windows(), ("force",))
    lo, hi = _insets(fig)[0].get_ylim()
    assert 0.5 * (lo + hi) == pytest.approx(STEP * 1e-3)
    no_plateau = fg.transient_figure("T", [tr], [fg.Window("w", 0.0, 0.3)], ("force",))
    assert not _insets(no_plateau)


def _wild(verdict: str) -> fg.Trace:
    tr = _trace("k_o = 2000", verdict=verdict)
    F = tr.channels["F"] + 8e3 * np.sin(2 * np.pi * 150 * tr.t) * (tr.t > 0.12)
    return fg.Trace(tr.label, "#abcdef", tr.t, {**tr.channels, "F": F}, verdict=verdict,
                    settled=(np.nan, np.nan))  # fmt: skip


def test_non_ok_runs_marked_in_the_legend_and_left_out_of_the_limits():
    ok = [_trace("k_o = 750", lag=0.002), _trace("k_o = 250", lag=0.006)]
    fig = fg.transient_figure("T", [*ok, _wild("limit_cycle")], _windows(), ("force", "error"))
    labels = [t.get_text() for t in fig.legends[0].get_texts()]
    assert "k_o = 2000 [limit_cycle]" in labels and "k_o = 750" in labels
    force = _main(fig)[0]
    lo, hi = force.get_ylim()
    ok_F = np.concatenate([1e-3 * tr.channels["F"][(tr.t >= 0.05) & (tr.t <= 0.3)] for tr in ok])
    assert lo <= ok_F.min() and ok_F.max() <= hi  # the ok runs are inside
    assert hi < 5.0 and lo > -2.0  # the wild one (+-8 kN) is not
    off = fg.lines_off_axes(fig)
    assert list(off) == ["k_o = 2000 [limit_cycle]"] and off["k_o = 2000 [limit_cycle]"][:2] == [
        "force",
        "error",
    ]
    notes = clip_notes(fig)
    assert len(notes) == 1 and "[limit_cycle]" in notes[0] and "force" in notes[0]
    # negative control: the same trace with verdict ok sets the limits and is not noted
    fig_ok = fg.transient_figure("T", [*ok, _wild("ok")], _windows(), ("force", "error"))
    lo2, hi2 = _main(fig_ok)[0].get_ylim()
    assert hi2 > 10.0 and lo2 < -4.0 and not fg.lines_off_axes(fig_ok)


def test_a_file_without_verdicts_keeps_the_clipping_around_the_reference():
    wild = _wild("n/a")
    fig = fg.transient_figure("T", [_trace("a", verdict="n/a"), wild], _windows(), ("force",))
    hi = _main(fig)[0].get_ylim()[1]
    # cut at CLIP_SPANS spans of the reference (plus the 8 % padding), not at 11 kN
    assert hi < 1e-3 * STEP * (1 + fg.CLIP_SPANS) * 1.2
    labels = [t.get_text() for t in fig.legends[0].get_texts()]
    assert "k_o = 2000" in labels  # n/a is not written into the legend


def test_verdict_helper_before_and_after_the_store_has_verdicts():
    old = SimpleNamespace(run_id="a", status="ok")
    assert verdict_of(old) == "n/a"
    assert verdict_of(SimpleNamespace(run_id="b", status="unstable: x")) == "unstable"
    assert verdict_of(SimpleNamespace(run_id="c", status="error")) == "error"
    recs = [
        SimpleNamespace(run_id=str(k), status="ok", verdict=v)
        for k, v in enumerate(["saturated", "ok", "limit_cycle", "ok", "ok"])
    ]
    recs.append(recs[0])  # a run listed twice is counted once
    assert verdict_counts(recs) == {"ok": 3, "limit_cycle": 1, "saturated": 1}


def test_sensitivity_page_crosses_out_non_ok_points_and_limits_to_the_clean():
    x = np.array([-50.0, -25.0, 0.0, 25.0])
    y = {(r.key, d): np.array([1.0, 1.2, 1.1, 1.3]) for r in mf.SENSITIVITY_ROWS
         for d in ("apply", "remove")}  # fmt: skip
    y[("overshoot_pct", "apply")] = np.array([144.0, 0.3, 0.2, 0.1])
    verdicts = ("limit_cycle", "ok", "ok", "ok")
    fig = mf.sensitivity_figure("S", [mf.Curve("beta_e", "b", x, y, verdicts)])
    lo, hi = fig.axes[0].get_ylim()
    assert hi < 5.0 and lo <= 0.1  # limits from the clean points
    crossed = [ln for ln in fig.axes[0].get_lines() if ln.get_marker() == "x"]
    assert len(crossed) == 1 and list(crossed[0].get_xdata()) == [-50.0]
    assert any("not ok" in t.get_text() for t in fig.legends[0].get_texts())


def test_set_heading_names_the_stored_reference():
    case = {"reference": {"kind": "pulse", "F0": 0.0, "F1": 4000.0, "t_on": 0.1,
                          "t_off": 0.5, "T": 0.015}}  # fmt: skip
    assert set_heading("_alt", case) == "second reference: F1 = 4 kN, T = 0.015 s"
    assert set_heading("_alt@Ks_3MN", case).startswith("second reference: F1 = 4 kN")
    assert set_heading("", case) == "" and set_heading("@x", case) == ""


def test_navigation_nests_the_second_reference_without_duplicates():
    items = [
        FigureItem("fig5_ko", "Fig 5 - k_o", "", b""),
        FigureItem("sensitivity", "Sensitivity", "", b""),
        FigureItem("fig5_ko_alt", "Fig 5 - k_o (2nd)", "", b"", (), (), "_alt", "fig5_ko", "2nd"),
        FigureItem("sensitivity_alt", "S (2nd)", "", b"", (), (), "_alt", "sensitivity", "2nd"),
        FigureItem("fig5_ko@v", "Fig 5 (v)", "", b"", (), (), "@v"),
    ]
    tree = nested(items)
    assert [(f.name, [s.name for s in subs]) for f, subs in tree] == [
        ("fig5_ko", ["fig5_ko_alt"]),
        ("sensitivity", ["sensitivity_alt"]),
    ]


TWO_REFS = """\
name: tworefs
rig: {preset: paper}
controller:
  kind: nlc
  k_o: 750 1/s
reference: {kind: pulse, F0: 0 N, F1: 3 kN, t_on: 0.05 s, t_off: 0.17 s, T: 0.01 s}
sim: {Ts: 1 ms, duration: 0.3 s, substeps: 10}
groups:
  ko:
    vary: {controller.k_o: [750, 1000]}
  ko_alt:
    set: {reference.F1: 4 kN, reference.T: 0.015 s}
    vary: {controller.k_o: [750, 1000]}
"""


def test_report_of_two_references_labels_and_navigation(tmp_path: Path):
    from ehbench.report.build import build_report
    from ehbench.store import TraceOptions, read_table
    from ehbench.study.runner import RunOptions, run_study
    from ehbench.study.spec import load_spec

    spec = tmp_path / "tworefs.yaml"
    spec.write_text(TWO_REFS)
    results = tmp_path / "tworefs.h5"
    run_study(load_spec(spec), results, RunOptions(1, traces=TraceOptions()))
    summary = build_report(results, tmp_path / "rep")
    page = (summary.out_dir / "index.html").read_text()
    toc = re.search(r'<ul class="toc">(.*?)</ul></li></ul>', page, re.S).group(1)
    anchors = re.findall(r'href="#([^"]+)"', toc)
    assert len(anchors) == len(set(anchors))  # each figure once
    assert anchors.index("fig5_ko") < anchors.index("fig5_ko_alt")
    heading = "second reference: F1 = 4 kN, T = 0.015 s"  # from the stored case
    assert f'href="#fig5_ko_alt">{heading}</a>' in toc
    assert f"Fig 5 - tuning the nominal NLC with k_o ({heading})" in page
    assert re.search(rf'<h3 id="set_alt">[^<]*\({re.escape(heading)}\)', page)
    counts = ", ".join(f"{k} {v}" for k, v in verdict_counts(read_table(results)).items())
    assert f"verdicts: {counts}" in page
