"""The report from a small study made here: every file written and readable, the page
self-contained with the claims table near the top, unstable and error runs shown with
their status, and the report made with the simulator unavailable."""

from __future__ import annotations

import ast
import base64
import csv
import dataclasses
import io
import os
import re
import subprocess
import sys
import textwrap
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

import ehbench.study.runner as runner
from ehbench.report import figures as fg
from ehbench.report import metric_figures as mf
from ehbench.sim.evaluate import trajectory_metrics
from ehbench.sim.simulate import Trajectory, simulate
from ehbench.store import TraceOptions
from ehbench.study.spec import load_spec

ROOT = Path(__file__).resolve().parents[1]
REPORT_PKG = ROOT / "ehbench" / "report"
UNSTABLE_KO = 1500.0  # this run is cut short and marked unstable by the test
UNSTABLE_AT = 0.12  # [s]

TINY = """\
name: tiny
description: a tiny study for the report tests (0.3 s runs)
rig:
  preset: paper
controller:
  kind: nlc
  k_o: 750 1/s
  model:
    beta_e: 850 MPa
    Cv: 2.75 cm^3/(s*mA*MPa^0.5)
    C_L: 0.5 cm^3/(s*MPa)
reference:
  kind: pulse
  F0: 0 N
  F1: 3 kN
  t_on: 0.05 s
  t_off: 0.17 s
  T: 0.01 s
sim:
  Ts: 1 ms
  duration: 0.3 s
  substeps: 10
controllers:
  pid: {}
  lsfi: {}
groups:
  comparison:
    mode: zip
    vary:
      controller.kind: [nlc, pid, lsfi]
  ko:
    vary:
      controller.k_o: [750, 1500]
  beta_e:
    vary:
      controller.model.beta_e: {scale: [0.75, 1.0]}
"""


def _evaluate_with_failures(case):
    """The real simulation, except: LSFI raises (an error run), k_o = 1500 is cut short at
    UNSTABLE_AT and marked unstable (deterministic, whatever the rig's calibration)."""
    if case.controller_kind == "lsfi":
        raise RuntimeError("forced by the test")
    traj = simulate(case)
    if case.controller_kind == "nlc" and case.controller.k_o == UNSTABLE_KO:
        n = int(UNSTABLE_AT / case.sim.Ts)
        traj = Trajectory(
            traj.data[:n], "unstable: forced by the test", traj.n_planned, traj.events
        )
    return traj, trajectory_metrics(traj)


def _run_tiny(tmp: Path, traces: TraceOptions, monkeypatch: pytest.MonkeyPatch) -> Path:
    spec_path = tmp / "tiny.yaml"
    spec_path.write_text(TINY)
    out = tmp / "tiny.h5"
    monkeypatch.setattr(runner, "evaluate", _evaluate_with_failures)
    summary = runner.run_study(load_spec(spec_path), out, runner.RunOptions(1, traces=traces))
    assert summary.counts == {"ok": 3, "unstable": 1, "error": 1}
    return out


@pytest.fixture(scope="module")
def tiny_results(tmp_path_factory: pytest.TempPathFactory) -> Path:
    with pytest.MonkeyPatch.context() as mp:
        return _run_tiny(tmp_path_factory.mktemp("tiny"), TraceOptions(), mp)


def block_simulator(mp: pytest.MonkeyPatch) -> None:
    """Make every way into the simulator raise."""
    import ehbench.sim.evaluate
    import ehbench.sim.simulate

    def boom(*_args, **_kwargs):
        raise AssertionError("the report must not simulate")

    for mod, name in (
        (ehbench.sim.simulate, "simulate"),
        (ehbench.sim.simulate, "closed_loop"),
        (ehbench.sim.evaluate, "evaluate"),
        (ehbench.sim.evaluate, "simulate"),
        (runner, "evaluate"),
        (runner, "run_case"),
        (runner, "run_study"),
    ):
        mp.setattr(mod, name, boom)


@pytest.fixture(scope="module")
def report(tiny_results: Path, tmp_path_factory: pytest.TempPathFactory):
    """The report of the tiny study, made with the simulator unavailable."""
    from ehbench.report.build import build_report

    lines: list[str] = []
    with pytest.MonkeyPatch.context() as mp:
        block_simulator(mp)
        summary = build_report(tiny_results, tmp_path_factory.mktemp("report"), lines.append)
    return summary, lines


EXPECTED_FIGURES = ("fig4_comparison", "fig5_ko", "fig6_beta_e", "sensitivity")


def test_every_figure_written_and_readable(report):
    summary, _ = report
    out = summary.out_dir
    for stem in EXPECTED_FIGURES:
        png, svg = out / f"{stem}.png", out / f"{stem}.svg"
        assert png.stat().st_size > 10_000 and svg.stat().st_size > 10_000, stem
        assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
        from matplotlib.image import imread

        img = imread(png)
        assert img.shape[0] > 300 and img.shape[1] > 500
        assert img[..., :3].std() > 0.05  # not a blank canvas
        root = ET.parse(svg).getroot()
        assert root.tag.endswith("svg")
    for name in ("metrics.md", "metrics.csv", "claims.md", "index.html"):
        assert (out / name).stat().st_size > 500, name
    assert all(p.exists() and p.stat().st_size > 0 for p in summary.files)
    # groups this study lacks get no figure, and no empty file
    assert not (out / "fig7_cv.png").exists() and not (out / "fig8_cl.png").exists()


def test_progress_line_per_item(report):
    _, lines = report
    drawing = [line for line in lines if "drawing" in line]
    assert len(drawing) == len(EXPECTED_FIGURES)
    assert any("Fig 4" in line for line in drawing) and any(
        "sensitivity" in line for line in drawing
    )


def test_index_html_self_contained(report, tiny_results):
    summary, _ = report
    page = (summary.out_dir / "index.html").read_text()
    assert not re.search(r"""(src|href)=["'](https?:)?//""", page)  # nothing fetched
    images = re.findall(r'src="data:image/png;base64,([A-Za-z0-9+/=]+)"', page)
    assert len(images) == len(EXPECTED_FIGURES)
    assert all(base64.b64decode(b)[:4] == b"\x89PNG" for b in images)
    assert page.index('id="claims"') < page.index('id="figures"') < page.index('id="metrics"')
    assert "Spec text" in page and "name: tiny" in page  # the spec, collapsed
    assert "ok 3, unstable 1, error 1" in page
    from ehbench.report.cases import verdict_counts
    from ehbench.store import read_table

    verdicts = ", ".join(f"{k} {v}" for k, v in verdict_counts(read_table(tiny_results)).items())
    assert (
        f"verdicts: {verdicts}" in page
        and sum(verdict_counts(read_table(tiny_results)).values()) == 5
    )
    assert page.count("<tr class=") >= 13  # a row per claim


def test_unstable_and_error_runs_shown(report):
    summary, _ = report
    md = (summary.out_dir / "metrics.md").read_text()
    assert "unstable: forced by the test" in md
    assert "error: RuntimeError: forced by the test" in md
    page = (summary.out_dir / "index.html").read_text()
    assert "not drawn: LSFI" in page  # the error run has no traces
    assert "drawn up to where its data stop" in page  # the unstable one is cut
    assert 'class="unstable"' in page and 'class="error"' in page


def test_metrics_csv_one_row_per_listed_case(report, tiny_results):
    from ehbench.store import read_table

    summary, _ = report
    rows = list(csv.DictReader(io.StringIO((summary.out_dir / "metrics.csv").read_text())))
    recs = read_table(tiny_results)
    assert [(r["study"], r["run_id"], r["status"]) for r in rows] == [
        (r.study, r.run_id, r.status) for r in recs
    ]
    nominal = next(r for r in rows if r["study"] == "comparison" and r["controller"] == "nlc")
    rec = next(r for r in recs if r.run_id == nominal["run_id"])
    assert float(nominal["overshoot_pct"]) == rec.metrics["overshoot_pct"]


def test_claims_table_from_the_file(report, tiny_results):
    from ehbench.analysis.claims import nominal, split_sets
    from ehbench.store import read_table

    summary, _ = report
    md = (summary.out_dir / "claims.md").read_text()
    rows = [line for line in md.splitlines() if re.match(r"^\| C\d+ \|", line)]
    assert len(rows) == 14
    by_id = {r.split("|")[1].strip(): r for r in rows}
    # the tiny study has no k_o = 250: C6 cannot be decided, and says why
    assert by_id["C6"].rstrip(" |").endswith("undecided") and "250" in by_id["C6"]
    # C5 needs LSFI, which is an error run here
    assert "undecided" in by_id["C5"] and "lsfi" in by_id["C5"].lower()
    # C1 is decided from the stored overshoot of the nominal run, whatever it is
    ev = split_sets(read_table(tiny_results))[""]
    os_nom = nominal(ev).metrics["overshoot_pct"]
    assert ("holds" if os_nom <= 2.0 else "does not hold") in by_id["C1"]
    assert f"{os_nom:.2f} %" in by_id["C1"]
    assert summary.claims[""]["undecided"] >= 7


def test_report_package_never_imports_the_simulator():
    banned = (
        "ehbench.sim.simulate",
        "ehbench.sim.evaluate",
        "ehbench.study.runner",
        "ehbench.rig",
        "ehbench.control",
        "numba",
        "matplotlib.pyplot",
    )
    for path in REPORT_PKG.glob("*.py"):
        for node in ast.walk(ast.parse(path.read_text())):
            names = (
                [a.name for a in node.names]
                if isinstance(node, ast.Import)
                else [node.module or ""]
                if isinstance(node, ast.ImportFrom)
                else []
            )
            for name in names:
                assert not name.startswith(banned), f"{path.name} imports {name}"


def test_blocked_simulator_really_raises(monkeypatch):
    """The block the report fixture runs under is effective (so the report did not simulate)."""
    import ehbench.sim.evaluate

    block_simulator(monkeypatch)
    with pytest.raises(AssertionError, match="must not simulate"):
        ehbench.sim.evaluate.evaluate(None)
    with pytest.raises(AssertionError, match="must not simulate"):
        runner.run_case("x", None, TraceOptions())


SITECUSTOMIZE = """
import sys
import ehbench.sim.simulate as s

def _blocked(*a, **k):
    raise RuntimeError("simulator unavailable in this process")

s.simulate = s.closed_loop = _blocked
import ehbench.sim.evaluate as e
e.evaluate = e.simulate = _blocked
sys.stderr.write("sitecustomize: simulator blocked\\n")
"""


def test_cli_report_in_a_process_without_simulator(tiny_results, tmp_path):
    (tmp_path / "site").mkdir()
    (tmp_path / "site" / "sitecustomize.py").write_text(textwrap.dedent(SITECUSTOMIZE))
    path = [str(tmp_path / "site"), *filter(None, [os.environ.get("PYTHONPATH")])]
    env = {**os.environ, "PYTHONPATH": os.pathsep.join(path)}
    env.setdefault("NUMBA_CACHE_DIR", str(ROOT / ".numba_cache"))
    out = tmp_path / "cli"
    proc = subprocess.run(
        [
            sys.executable,
            "-c",
            "from ehbench.cli import main; main()",
            "report",
            str(tiny_results),
            "-o",
            str(out),
        ],
        capture_output=True,
        text=True,
        env=env,
        timeout=300,
    )
    assert "simulator blocked" in proc.stderr
    assert proc.returncode == 0, proc.stderr
    assert "report: [1/" in proc.stdout and "index.html" in proc.stdout.splitlines()[-1]
    assert (out / "index.html").stat().st_size > 0


def test_cli_report_bad_input_one_line_exit_2(tmp_path):
    from ehbench.cli import app

    res = CliRunner().invoke(app, ["report", str(tmp_path / "missing.h5")])
    assert res.exit_code == 2
    assert "no such results file" in res.output and "Traceback" not in res.output
    not_h5 = tmp_path / "x.h5"
    not_h5.write_text("hello")
    res = CliRunner().invoke(app, ["report", str(not_h5)])
    assert res.exit_code == 2 and "cannot read it as HDF5" in res.output


def test_report_of_a_study_stored_without_traces(tmp_path, monkeypatch):
    from ehbench.report.build import build_report

    results = _run_tiny(tmp_path, TraceOptions(mode="none"), monkeypatch)
    summary = build_report(results, tmp_path / "r")
    page = (tmp_path / "r" / "index.html").read_text()
    assert "stored without traces" in page  # transient figures say why they are empty
    assert (tmp_path / "r" / "sensitivity.png").stat().st_size > 0  # from metrics alone
    assert (tmp_path / "r" / "metrics.md").stat().st_size > 0
    assert (
        summary.claims[""]["undecided"]
        + summary.claims[""]["holds"]
        + summary.claims[""]["does not hold"]
        == 14
    )


# --- the figure functions on their own ---


def _trace(label: str, colour: str, note: str = "", n: int = 300) -> fg.Trace:
    t = np.arange(n) * 1e-3
    F = 3e3 / (1 + np.exp(-(t - 0.1) / 0.01))
    if note:
        F[n // 2 :] = np.nan
    ch = {"F": F, "F_d": F, "i": 1e-3 * np.gradient(F), "x_p": F / 3e6}
    return fg.Trace(label, colour, t, ch, note=note)


def test_transient_figure_units_legend_and_unstable():
    traces = [_trace("a", "#000001"), _trace("b", "#000002", note="unstable: stops")]
    fig = fg.transient_figure(
        "T",
        traces,
        [fg.Window("w1", 0.0, 0.2), fg.Window("w2", 0.1, 0.3)],
        ("force", "travel", "current"),
        skipped=["c: error"],
    )
    axes = fig.axes
    assert len(axes) == 6
    for ax in axes[::2]:  # the first column carries the y labels
        assert re.search(r"\[(kN|mm|mA)\]", ax.get_ylabel())
    assert all("[s]" in ax.get_xlabel() for ax in axes[-2:])
    labels = [t.get_text() for t in fig.legends[0].get_texts()]
    assert labels == ["a", "b (unstable: stops)", "reference F_d", "not drawn: c: error"]
    # the unstable trace does not set the force limits: they follow the stable one
    lo, hi = axes[0].get_ylim()
    assert -0.5 < lo < 0.0 and 3.0 < hi < 3.5


def test_axis_limits_clip_an_oscillating_run():
    ref = np.array([0.0, 3.0])
    wild = np.array([-10.0, 10.0])
    lo, hi = fg.axis_limits([ref, wild], [ref])
    assert lo == pytest.approx(-1.8 - 0.08 * 6.6) and hi == pytest.approx(4.8 + 0.08 * 6.6)


def test_sensitivity_figure_with_gaps_and_outliers():
    x = np.array([-50.0, 0.0, 50.0])
    y = {
        (row.key, d): np.array([1.0, np.nan, 2.0])
        for row in mf.SENSITIVITY_ROWS
        for d in ("apply", "remove")
    }
    y[("overshoot_pct", "apply")] = np.array([0.1, 0.2, 300.0])
    fig = mf.sensitivity_figure("S", [mf.Curve("cv", "Cv", x, y)])
    assert len(fig.axes) == 2 * len(mf.SENSITIVITY_ROWS)
    assert fig.axes[0].get_ylim()[1] < 300.0  # the outlier is written at the edge
    assert any(t.get_text() == "300" for t in fig.axes[0].texts)


def test_colours_fixed_per_controller_and_grid_index():
    """The same colours in every figure and every process: pinned for the paper's three
    controllers, a name-derived (not hash()-derived, which Python salts per process) colour
    for other kinds, and grid colours by index; checked against a fresh interpreter."""
    import subprocess
    import sys

    assert [fg.controller_colour(k) for k in ("nlc", "pid", "lsfi")] == [
        "#1f77b4", "#d62728", "#2ca02c"
    ]  # fmt: skip
    assert fg.controller_colour("other") in fg.OTHER_COLOURS
    grid = fg.grid_colours(5)
    assert len(set(grid)) == 5 and fg.grid_colours(3) != grid[:3]  # spread over the map
    code = (
        "from ehbench.report import figures as fg; "
        "print(fg.controller_colour('other'), fg.controller_colour('x_y'), *fg.grid_colours(5))"
    )
    out = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, check=True,
        env={**os.environ, "PYTHONHASHSEED": "12345"},
    ).stdout.split()  # fmt: skip
    assert out == [fg.controller_colour("other"), fg.controller_colour("x_y"), *grid]


def test_save_is_reproducible(tmp_path):
    def draw():
        return fg.transient_figure(
            "T", [_trace("a", "#123456")], [fg.Window("w", 0, 0.3)], ("force",)
        )

    fg.save(draw(), tmp_path / "a", "f")
    fg.save(draw(), tmp_path / "b", "f")
    for ext in ("png", "svg"):
        assert (tmp_path / "a" / f"f.{ext}").read_bytes() == (
            tmp_path / "b" / f"f.{ext}"
        ).read_bytes()


def test_reference_events_and_windows_from_a_stored_case():
    from ehbench.analysis.case import reference_events
    from ehbench.analysis.claims import CaseInfo
    from ehbench.report.cases import windows

    case = {
        "reference": {
            "kind": "pulse",
            "F0": 0.0,
            "F1": 3000.0,
            "t_on": 0.1,
            "t_off": 0.6,
            "T": 0.02,
        },
        "sim": {"duration": 1.0},
        "rig": {"valve": {f"Cv{j}": 2.75e-6 for j in range(1, 5)}},
        "controller": {"kind": "nlc", "k_o": 750.0, "model": {"beta_e": 850e6}},
    }
    ev = reference_events(case)
    assert [e.label for e in ev] == ["apply", "remove"]
    w = windows(case)
    assert w[0].start < 0.1 < w[0].stop <= 0.6 - ev[1].half_width and w[1].stop <= 1.0
    info = CaseInfo.from_case(case)
    assert info.step_N == 3000.0 and info.ports == (2.75e-6,) * 4
    assert info.values["controller.model.beta_e"] == 850e6
    assert windows({"reference": {"kind": "sine"}, "sim": {"duration": 2.0}})[0].stop == 2.0
    assert dataclasses.is_dataclass(info)
