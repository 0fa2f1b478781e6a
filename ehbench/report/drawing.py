"""Drawing the report's figures from the open results file and saving them: the transient
figures of a group, the sensitivity page, the valve-port asymmetry (C13), and the nightly
trend. Each returns a :class:`Drawn` (its HTML item and files)."""

from __future__ import annotations

import math
import re
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from ehbench.analysis import claims as cl
from ehbench.analysis.case import reference_events
from ehbench.report import figures as fg
from ehbench.report import html
from ehbench.report import metric_figures as mf
from ehbench.report.cases import Reader, colours, value_label, verdict_of, windows
from ehbench.store import RunRecord

SENSITIVITY_GROUPS = (
    ("beta_e", cl.BETA_KEY, r"$\beta_e$"),
    ("cv", cl.CV_KEY, "$C_v$"),
    ("cl", cl.CL_KEY, "$C_L$"),
)


@dataclass(frozen=True)
class FigureSpec:
    """A figure of the paper: file stem, group it draws, title, panels, varied key, caption."""

    stem: str
    group: str
    title: str
    panels: tuple[str, ...]
    key: str | None
    caption: str


@dataclass(frozen=True)
class Drawn:
    """A saved figure: its HTML item and its files."""

    item: html.FigureItem
    files: tuple[Path, ...]


def save(
    fig: Any, out_dir: Path, stem: str, title: str, caption: str, notes: Sequence[str]
) -> Drawn:
    """Write a figure as PNG and SVG; its HTML item with the PNG embedded."""
    png, svg = fg.save(fig, out_dir, stem)
    item = html.FigureItem(
        stem, title, caption, png.read_bytes(), (png.name, svg.name), tuple(notes)
    )
    return Drawn(item, (png, svg))


# --- transients ---


def _traces(
    reader: Reader, recs: Sequence[RunRecord], spec: FigureSpec, nominal_id: str
) -> tuple[list[fg.Trace], list[str]]:
    traces, skipped = [], []
    for rec, colour in zip(recs, colours(recs, spec.key), strict=True):
        nominal = rec.run_id == nominal_id and spec.key is not None
        label = value_label(rec, spec.key) + (" (nominal)" if nominal else "")
        tr, why = reader.trace(rec, label, colour, nominal)
        if tr is None:
            skipped.append(why)
        else:
            traces.append(tr)
    return traces, skipped


def transient(
    reader: Reader, recs: Sequence[RunRecord], spec: FigureSpec, nominal_id: str, out_dir: Path
) -> Drawn:
    """A transient figure of a group's runs (Figs 4-8 and the generic one)."""
    traces, skipped = _traces(reader, recs, spec, nominal_id)
    fig = fg.transient_figure(
        spec.title, traces, windows(reader.case(recs[0].run_id)), spec.panels, skipped
    )
    notes = [f"not drawn: {s}" for s in skipped]
    notes += [
        f"{r.label}: {r.status}{f' ({r.message})' if r.message else ''}; drawn up to "
        f"where its data stop (x)"
        for r in recs
        if r.status.startswith("unstable")
    ]
    notes += clip_notes(fig)
    return save(fig, out_dir, spec.stem, spec.title, spec.caption, notes)


def plain(text: str) -> str:
    """Legend text without matplotlib's math markup (``$k_o$`` -> ``k_o``) for the notes."""
    return re.sub(r"\$([^$]*)\$", lambda m: re.sub(r"[\\{}]", "", m.group(1)), text)


def clip_notes(fig: Any) -> list[str]:
    """A note per run whose line leaves the axes of a transient figure: its legend text
    (with its verdict when not ok) and the panels it leaves."""
    return [
        f"{plain(name)} leaves the axes ({', '.join(panels)}): the y limits follow the runs whose "
        f"verdict is ok and the reference (figures.axis_limits)"
        for name, panels in fg.lines_off_axes(fig).items()
    ]


# --- the sensitivity page ---


def _mismatch_pct(ev: cl.Evidence, rec: RunRecord, key: str) -> float:
    try:
        return 100.0 * (cl.factor(ev, rec, key) - 1.0)
    except cl.Missing:
        return math.nan


def _row_value(ev: cl.Evidence, r: RunRecord, row: str, suffix: str) -> float:
    m = r.metrics
    if row in ("overshoot_pct", "peak_current_mA"):
        return m.get(row + suffix, math.nan)
    if row in ("rise_time_ms", "settling_time_ms"):
        return 1e3 * m.get(row.replace("_ms", "_s") + suffix, math.nan)
    step = ev.cases.get(r.run_id, cl.CaseInfo()).step_N
    return 100.0 * m.get("steady_state_error_N" + suffix, math.nan) / step


def _gap_note(group: str, row: str, direction: str, x: np.ndarray, vals: np.ndarray,
              recs: Sequence[RunRecord]) -> str | None:  # fmt: skip
    gaps = np.flatnonzero(~np.isfinite(vals))
    if not gaps.size:
        return None
    why = {True: "did not settle", False: "not measured"}[
        row.startswith("settling") and all(recs[j].status == "ok" for j in gaps)
    ]
    where = ", ".join(f"{x[j]:+.0f} %" for j in gaps)
    return f"{group} {row} ({direction}): {why} at {where}"


def sensitivity_curves(ev: cl.Evidence) -> tuple[list[mf.Curve], list[str]]:
    """The sensitivity page's curves for beta_e, Cv and C_L (with each point's verdict), and
    notes on missing points and on the runs that are not ok."""
    curves, notes = [], []
    for group, key, sym in SENSITIVITY_GROUPS:
        recs = [r for r in ev.groups.get(group, ()) if key in r.params]
        if not recs:
            continue
        x = np.array([_mismatch_pct(ev, r, key) for r in recs])
        y: dict[tuple[str, str], np.ndarray] = {}
        for direction, suffix in (("apply", ""), ("remove", "_down")):
            for row in mf.SENSITIVITY_ROWS:
                vals = np.array([_row_value(ev, r, row.key, suffix) for r in recs])
                y[(row.key, direction)] = vals
                note = _gap_note(group, row.key, direction, x, vals, recs)
                if note is not None:
                    notes.append(note)
        verdicts = tuple(verdict_of(r) for r in recs)
        notes += [
            f"{group} {xi:+.0f} %: verdict {v}; its points are crossed out and do not set "
            f"the y limits"
            for xi, v in zip(x, verdicts, strict=True)
            if v not in fg.CLEAN_VERDICTS
        ]
        curves.append(mf.Curve(group, sym, x, y, verdicts))
    return curves, notes


def sensitivity(ev: cl.Evidence, out_dir: Path, stem: str, heading: str = "") -> Drawn:
    """The sensitivity page of one claim set (``heading``: what the set's groups change,
    e.g. 'second reference: F1 = 5 kN, T = 0.03 s', added to the title)."""
    curves, notes = sensitivity_curves(ev)
    title = "Sensitivity - step metrics against the controller's model mismatch"
    title += f" ({heading})" if heading else ""
    fig = mf.sensitivity_figure(title, curves)
    caption = (
        "Overshoot, rise time, settling time, steady-state error and peak current "
        "against the mismatch of beta_e, Cv and C_L in the controller (0 % = nominal), "
        "for the application and the removal of the step. Missing points are listed "
        "below."
    )
    return save(fig, out_dir, stem, title, caption, notes)


# --- the valve-port asymmetry (C13) ---


def step_response(
    reader: Reader, rec: RunRecord, label: str, colour: str
) -> mf.StepResponse | None:
    """A run's normalised application and removal responses, or None without traces."""
    tr, _ = reader.trajectory(rec)
    if tr is None or rec.status != "ok":
        return None
    case = reader.case(rec.run_id)
    tau, y = {}, {}
    for e, w in zip(reference_events(case), windows(case), strict=False):
        m = (tr["t"] >= w.start) & (tr["t"] <= w.stop)
        direction = "apply" if e.label == "apply" else "remove"
        tau[direction] = tr["t"][m] - e.t0
        y[direction] = (tr["F"][m] - e.F_from) / (e.F_to - e.F_from)
    return mf.StepResponse(label, colour, tau, y)


def asymmetry(
    reader: Reader, ev: cl.Evidence, out_dir: Path, stem: str, heading: str = ""
) -> Drawn | None:
    """Claim C13's figure: application against removal, per-port and equal-port rig
    (``heading`` as for `sensitivity`)."""
    try:
        per, eq = cl.ports_pair(ev)
    except cl.Missing:
        return None
    responses = [
        step_response(reader, per, "per-port Cv (Table A.1)", "#b2182b"),
        step_response(reader, eq, "equal ports (mean Cv)", "#2166ac"),
    ]
    drawn = [r for r in responses if r is not None]
    if not drawn:
        return None
    title = "Valve ports - application against removal of the step (claim C13)"
    title += f" ({heading})" if heading else ""
    fig = mf.asymmetry_figure(title, drawn)
    caption = (
        "The nominal NLC on the rig with the per-port valve coefficients of Table A.1 "
        "and with all four ports equal to their mean; the controller averages them."
    )
    notes = [] if len(drawn) == 2 else ["one of the two runs has no traces or is not ok"]
    return save(fig, out_dir, stem, title, caption, notes)


# --- the nightly trend ---


def history_item(history_path: str | Path | None, out_dir: Path) -> Drawn | None:
    """The nightly trend figure of a metrics history file (``ehbench.analysis.history``), if any."""
    if history_path is None or not Path(history_path).is_file():
        return None
    from ehbench.analysis.history import history_figure  # noqa: PLC0415 (only when a history is given)

    fig = history_figure(history_path)
    if fig is None:
        return None
    caption = (f"Headline metrics of the nominal run and the claims held, one point per "
               f"nightly run ({Path(history_path).name}).")  # fmt: skip
    return save(fig, out_dir, "trend", "Nightly metrics history", caption, ())
