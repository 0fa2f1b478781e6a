"""``build_report(results, out_dir)``: read the HDF5 file, draw, tabulate, judge, write.

The one place of the report that touches files. It reads the results file through the
reading API of :mod:`ehbench.store` (never simulates: nothing here imports the simulator),
turns runs into the plain data of :mod:`ehbench.report.figures`, and writes into
``out_dir``: ``figN_<group>.png`` / ``.svg`` for each figure, ``metrics.md``,
``metrics.csv``, ``claims.md`` and ``index.html``. Groups it does not know get a generic
force and current figure. A missing group, a run without traces, an unstable or error run
never stops the report: they are skipped or drawn truncated, with a note.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")  # before anything draws; the report never needs a display

import numpy as np  # noqa: E402

from ehbench import store  # noqa: E402
from ehbench.analysis import claims as cl  # noqa: E402
from ehbench.reference import REFERENCES, StepEvent  # noqa: E402
from ehbench.report import figures as fg  # noqa: E402
from ehbench.report import html, tables  # noqa: E402
from ehbench.store import RunRecord  # noqa: E402

Progress = Callable[[str], None]
DEFAULT_WINDOW_S = 0.05  #: half width of a zoom window when the reference has none [s]
MAX_GROUP_RUNS = 50  #: a generic group figure draws at most this many runs (sampled studies)
WINDOW_AFTER = 3.0  #: a zoom window runs to t0 + this x the transition half width


@dataclass(frozen=True)
class FigureSpec:
    """A figure of the paper: file stem, group it draws, title, panels, varied key, caption."""

    stem: str
    group: str
    title: str
    panels: tuple[str, ...]
    key: str | None
    caption: str


FIGURES: tuple[FigureSpec, ...] = (
    FigureSpec(
        "fig4",
        "comparison",
        "Fig 4 - NLC, PID and LSFI on the same reference",
        ("force", "travel", "current"),
        None,
        "Force against the reference, piston travel and valve current of the nominal "
        "NLC (k_o = 750 1/s), the PID and the LSFI controller.",
    ),
    FigureSpec(
        "fig5",
        "ko",
        "Fig 5 - tuning the nominal NLC with k_o",
        ("force", "current"),
        cl.KO_KEY,
        "Force and current of the NLC over its error-dynamics gain k_o.",
    ),
    FigureSpec(
        "fig6",
        "beta_e",
        "Fig 6 - robustness to the controller's bulk modulus beta_e",
        ("force", "current"),
        cl.BETA_KEY,
        "The controller's beta_e as a fraction of nominal (850 MPa); rig unchanged.",
    ),
    FigureSpec(
        "fig7",
        "cv",
        "Fig 7 - robustness to the controller's valve coefficient Cv",
        ("force", "current"),
        cl.CV_KEY,
        "The controller's Cv as a fraction of nominal (2.75 cm^3/(s mA MPa^0.5)).",
    ),
    FigureSpec(
        "fig8",
        "cl",
        "Fig 8 - robustness to the controller's leakage coefficient C_L",
        ("force", "current"),
        cl.CL_KEY,
        "The controller's C_L in absolute values (nominal 0.5 cm^3/(s MPa)), including "
        "a negative one; the current barely changes (the paper omits it).",
    ),
)
#: (symbol for figures, scale SI -> display, display unit) of the keys the labels know.
VALUE_FORMATS: dict[str, tuple[str, float, str]] = {
    cl.KO_KEY: ("$k_o$", 1.0, "1/s"),
    cl.BETA_KEY: (r"$\beta_e$", 1e-6, "MPa"),
    cl.CV_KEY: ("$C_v$", 1e6, "cm$^3$/(s mA MPa$^{0.5}$)"),
    cl.CL_KEY: ("$C_L$", 1e12, "cm$^3$/(s MPa)"),
}
SENSITIVITY_GROUPS = (
    ("beta_e", cl.BETA_KEY, r"$\beta_e$"),
    ("cv", cl.CV_KEY, "$C_v$"),
    ("cl", cl.CL_KEY, "$C_L$"),
)


@dataclass(frozen=True)
class ReportSummary:
    """What a report wrote: the directory, files, claim counts per set, time [s]."""

    out_dir: Path
    files: tuple[Path, ...]
    claims: dict[str, dict[str, int]]
    elapsed_s: float
    notes: tuple[str, ...]


# --- from the case JSON ---


def reference_events(case: Mapping[str, Any]) -> tuple[StepEvent, ...]:
    """The step events of a stored case's reference (() if its kind has none or is unknown)."""
    ref = dict(case.get("reference", {}))
    cls_ = REFERENCES.get(ref.pop("kind", ""))
    if cls_ is None:
        return ()
    try:
        return tuple(
            cls_(**{k: tuple(v) if isinstance(v, list) else v for k, v in ref.items()}).steps()
        )
    except (TypeError, ValueError):
        return ()


def _flatten(prefix: str, d: Mapping[str, Any]) -> dict[str, float]:
    out: dict[str, float] = {}
    for k, v in d.items():
        key = f"{prefix}.{k}"
        if isinstance(v, Mapping):
            out.update(_flatten(key, v))
        elif isinstance(v, (int, float)) and not isinstance(v, bool):
            out[key] = float(v)
    return out


def case_info(case: Mapping[str, Any]) -> cl.CaseInfo:
    """A :class:`claims.CaseInfo` from a stored case dict."""
    apply = next((e for e in reference_events(case) if e.label == "apply"), None)
    valve = case.get("rig", {}).get("valve", {})
    ports = tuple(float(valve[f"Cv{j}"]) for j in range(1, 5) if f"Cv{j}" in valve)
    return cl.CaseInfo(
        step_N=abs(apply.size) if apply is not None else math.nan,
        ports=ports if len(ports) == 4 else (),
        integrator=str(case.get("sim", {}).get("integrator", "rk4")),
        values=_flatten("controller", case.get("controller", {})),
    )


def windows(case: Mapping[str, Any]) -> list[fg.Window]:
    """Zoom windows around each step of the case's reference, or the whole run."""
    duration = float(case.get("sim", {}).get("duration", math.nan))
    out = []
    for e in reference_events(case):
        hw = e.half_width or DEFAULT_WINDOW_S
        stop = e.t0 + WINDOW_AFTER * hw
        if e.t_next is not None:
            stop = min(stop, e.t_next - (e.half_width or 0.0))
        if math.isfinite(duration):
            stop = min(stop, duration)
        name = "application" if e.label == "apply" else "removal"
        out.append(
            fg.Window(
                f"{name} of the step ({e.F_from / 1e3:g} -> {e.F_to / 1e3:g} kN, t0 = {e.t0:g} s)",
                max(0.0, e.t0 - hw),
                stop,
            )
        )
    return out or [fg.Window("whole run", 0.0, duration if math.isfinite(duration) else 1.0)]


# --- labels and colours ---


def value_label(rec: RunRecord, key: str | None) -> str:
    """Legend label of a run: its controller (key None), its value of ``key`` with units,
    or its case label (key '')."""
    if key is None:
        return rec.controller.upper()
    given, value = rec.given.get(key), rec.params.get(key)
    sym, scale, unit = VALUE_FORMATS.get(key, (key.split(".")[-1], 1.0, ""))
    if isinstance(given, dict) and "scale" in given:
        shown = f" ({value * scale:.4g} {unit})" if isinstance(value, float) else ""
        return f"{sym} x {given['scale']:g}{shown}"
    if isinstance(value, (int, float)) and not isinstance(value, bool):
        return f"{sym} = {value * scale:.4g} {unit}".rstrip()
    prefix = f"{rec.study}: "
    return rec.label[len(prefix) :] if rec.label.startswith(prefix) else rec.label


def varied_key(recs: Sequence[RunRecord]) -> str | None:
    """How a group's runs differ: None (controller kind), a dotted key, or '' (several)."""
    keys = list(dict.fromkeys(k for r in recs for k in r.params))
    if keys == ["controller.kind"]:
        return None
    return keys[0] if len(keys) == 1 else ""


def colours(recs: Sequence[RunRecord], key: str | None) -> list[str]:
    """Fixed colours per controller kind (key None), else one per grid value index."""
    if key is None:
        return [fg.controller_colour(r.controller) for r in recs]
    return fg.grid_colours(len(recs))


# --- the reader: one open file, cached cases ---


class _Reader:
    """The open results file with the few reads the report makes (cases cached)."""

    def __init__(self, f: Any) -> None:
        self.f = f
        self._cases: dict[str, dict[str, Any]] = {}

    def case(self, run_id: str) -> dict[str, Any]:
        if run_id not in self._cases:
            self._cases[run_id] = store.read_case(self.f, run_id)
        return self._cases[run_id]

    def trajectory(self, rec: RunRecord) -> tuple[dict[str, np.ndarray] | None, str]:
        """The run's stored channels, or (None, why not)."""
        if store.status_class(rec.status) == store.ERROR:
            msg = f" ({rec.message[:60]})" if rec.message else ""
            return None, f"{rec.status}{msg}"
        try:
            return store.read_trajectory(self.f, rec.run_id), ""
        except store.ResultsError as exc:
            return None, str(exc)

    def trace(
        self, rec: RunRecord, label: str, colour: str, nominal: bool
    ) -> tuple[fg.Trace | None, str]:
        """The run as a Trace (unstable runs with a note), or (None, why it is not drawn)."""
        tr, why = self.trajectory(rec)
        if tr is None:
            return None, f"{label}: {why}"
        note = ""
        if rec.status != "ok":
            ok = np.all([np.isfinite(v) for k, v in tr.items() if k != "t"], axis=0)
            t_stop = float(tr["t"][np.flatnonzero(ok)[-1]]) if ok.any() else math.nan
            note = fg.unstable_note(t_stop)
        channels = {k: v for k, v in tr.items() if k != "t"}
        return fg.Trace(label, colour, tr["t"], channels, nominal, note), ""


# --- figures ---


@dataclass(frozen=True)
class Drawn:
    """A saved figure: its HTML item and its files."""

    item: html.FigureItem
    files: tuple[Path, ...]


def _save(
    fig: Any, out_dir: Path, stem: str, title: str, caption: str, notes: Sequence[str]
) -> Drawn:
    png, svg = fg.save(fig, out_dir, stem)
    item = html.FigureItem(
        stem, title, caption, png.read_bytes(), (png.name, svg.name), tuple(notes)
    )
    return Drawn(item, (png, svg))


def transient(
    reader: _Reader, recs: Sequence[RunRecord], spec: FigureSpec, nominal_id: str, out_dir: Path
) -> Drawn:
    """A transient figure of a group's runs (Figs 4-8 and the generic one)."""
    traces, skipped = [], []
    for rec, colour in zip(recs, colours(recs, spec.key), strict=True):
        nominal = rec.run_id == nominal_id and spec.key is not None
        label = value_label(rec, spec.key) + (" (nominal)" if nominal else "")
        tr, why = reader.trace(rec, label, colour, nominal)
        if tr is None:
            skipped.append(why)
        else:
            traces.append(tr)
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
    notes += _clip_notes(fig)
    return _save(fig, out_dir, spec.stem, spec.title, spec.caption, notes)


def _clip_notes(fig: Any) -> list[str]:
    """A note if a drawn line leaves its axes (the y limits cut an oscillating run)."""
    for ax in fig.axes:
        lo, hi = ax.get_ylim()
        for line in ax.get_lines():
            y = np.asarray(line.get_ydata(), dtype=float)
            if y.size and (np.nanmax(y) > hi or np.nanmin(y) < lo):
                return [
                    "some lines leave the axes: the y limits follow the reference or the "
                    "nominal run (see figures.axis_limits)"
                ]
    return []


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


def sensitivity_curves(ev: cl.Evidence) -> tuple[list[fg.Curve], list[str]]:
    """The sensitivity page's curves for beta_e, Cv and C_L, and notes on missing points."""
    curves, notes = [], []
    for group, key, sym in SENSITIVITY_GROUPS:
        recs = [r for r in ev.groups.get(group, ()) if key in r.params]
        if not recs:
            continue
        x = np.array([_mismatch_pct(ev, r, key) for r in recs])
        y: dict[tuple[str, str], np.ndarray] = {}
        for direction, suffix in (("apply", ""), ("remove", "_down")):
            for row in fg.SENSITIVITY_ROWS:
                vals = np.array([_row_value(ev, r, row.key, suffix) for r in recs])
                y[(row.key, direction)] = vals
                gaps = np.flatnonzero(~np.isfinite(vals))
                if gaps.size:
                    why = {True: "did not settle", False: "not measured"}[
                        row.key.startswith("settling") and all(recs[j].status == "ok" for j in gaps)
                    ]
                    where = ", ".join(f"{x[j]:+.0f} %" for j in gaps)
                    notes.append(f"{group} {row.key} ({direction}): {why} at {where}")
        curves.append(fg.Curve(group, sym, x, y))
    return curves, notes


def sensitivity(ev: cl.Evidence, out_dir: Path, stem: str) -> Drawn:
    """The sensitivity page of one claim set."""
    curves, notes = sensitivity_curves(ev)
    title = "Sensitivity - step metrics against the controller's model mismatch"
    fig = fg.sensitivity_figure(title, curves)
    caption = (
        "Overshoot, rise time, settling time, steady-state error and peak current "
        "against the mismatch of beta_e, Cv and C_L in the controller (0 % = nominal), "
        "for the application and the removal of the step. Missing points are listed "
        "below."
    )
    return _save(fig, out_dir, stem, title, caption, notes)


def step_response(
    reader: _Reader, rec: RunRecord, label: str, colour: str
) -> fg.StepResponse | None:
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
    return fg.StepResponse(label, colour, tau, y)


def asymmetry(reader: _Reader, ev: cl.Evidence, out_dir: Path, stem: str) -> Drawn | None:
    """Claim C13's figure: application against removal, per-port and equal-port rig."""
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
    fig = fg.asymmetry_figure(title, drawn)
    caption = (
        "The nominal NLC on the rig with the per-port valve coefficients of Table A.1 "
        "and with all four ports equal to their mean; the controller averages them."
    )
    notes = [] if len(drawn) == 2 else ["one of the two runs has no traces or is not ok"]
    return _save(fig, out_dir, stem, title, caption, notes)


# --- the plan: what to draw, in order ---


@dataclass(frozen=True)
class Item:
    """One thing to draw: the progress text and how to draw it."""

    what: str
    draw: Callable[[], Drawn | None]
    claim_set: str = ""  #: the claim set suffix the figure belongs to ('' for the plain set)


def _by_group(records: Sequence[RunRecord]) -> dict[str, list[RunRecord]]:
    out: dict[str, list[RunRecord]] = {}
    for r in records:
        out.setdefault(r.study, []).append(r)
    return out


def plan(
    reader: _Reader, records: Sequence[RunRecord], sets: Mapping[str, cl.Evidence], out_dir: Path
) -> tuple[list[Item], list[str]]:
    """The figures to draw (in page order) and notes on the ones that cannot be."""
    groups = _by_group(records)
    items, notes = [], []
    for suffix, ev in sets.items():
        nom = cl.nominal_or_none(ev)
        nom_id = nom.run_id if nom is not None else ""
        for spec in FIGURES:
            recs = groups.get(spec.group + suffix)
            if not recs:
                notes.append(f"{spec.title.split(' - ')[0]}: no group '{spec.group}{suffix}'")
                continue
            s = FigureSpec(
                f"{spec.stem}_{spec.group}{suffix}",
                spec.group + suffix,
                spec.title + (f" ({suffix[1:]})" if suffix else ""),
                spec.panels,
                spec.key,
                spec.caption,
            )
            items.append(
                Item(
                    f"{s.title} ({len(recs)} runs)",
                    lambda r=recs, s=s, n=nom_id: transient(reader, r, s, n, out_dir),
                    suffix,
                )
            )
        if any(g in ev.groups for g, _, _ in SENSITIVITY_GROUPS):
            items.append(
                Item(
                    f"sensitivity page{f' ({suffix[1:]})' if suffix else ''}",
                    lambda ev=ev, x=suffix: sensitivity(ev, out_dir, f"sensitivity{x}"),
                    suffix,
                )
            )
        if "ports" in ev.groups or "ports_equal" in ev.groups:
            items.append(
                Item(
                    f"valve-port asymmetry{f' ({suffix[1:]})' if suffix else ''}",
                    lambda ev=ev, x=suffix: asymmetry(reader, ev, out_dir, f"ports{x}"),
                    suffix,
                )
            )
    special = {*[f.group for f in FIGURES], "ports", "ports_equal"}
    for name, recs in groups.items():
        parsed = cl.parse_set(name)
        if parsed is not None and parsed[0] in special:
            continue
        if (
            len(recs) > MAX_GROUP_RUNS
        ):  # a sampled study: its analysis figure (ehbench.analysis.gsa)
            notes.append(f"group {name}: {len(recs)} runs, too many to draw as transients")
            continue
        s = FigureSpec(
            f"group_{name}",
            name,
            f"Group {name}",
            ("force", "current"),
            varied_key(recs),
            f"Force and current of the runs of group '{name}'.",
        )
        items.append(
            Item(
                f"group {name} ({len(recs)} runs)",
                lambda r=recs, s=s: transient(reader, r, s, "", out_dir),
                parsed[1] if parsed is not None else "",
            )
        )
    return items, notes


def sampled_figures(f: Any, out_dir: Path, say: Progress) -> list[Drawn]:
    """Morris, Sobol and Monte Carlo figures of the analyses stored in the file (ehbench.analysis.gsa,
    which reads /analysis and /metrics only)."""
    from ehbench.analysis import gsa

    drawn = []
    for a, fig in gsa.analysis_figures(f):
        say(f"drawing {gsa.figure_name(a)}")
        title = fig.get_suptitle()
        drawn.append(_save(fig, out_dir, gsa.figure_name(a), title, gsa.caption(a), gsa.notes(a)))
    return drawn


# --- the report ---


def _write(path: Path, text: str) -> Path:
    path.write_text(text, encoding="utf-8")
    return path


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
    return _save(fig, out_dir, "trend", "Nightly metrics history", caption, ())


def build_report(
    results_path: str | Path,
    out_dir: str | Path | None = None,
    progress: Progress | None = None,
    history_path: str | Path | None = None,
) -> ReportSummary:
    """Write the report of a results file into ``out_dir`` (default ``reports/<spec>/``).

    Parameters
    ----------
    results_path : path
        An ehbench results file (HDF5); only read.
    out_dir : path, optional
        Output directory, created if needed; files of a previous report are overwritten.
    progress : callable, optional
        Called with one line of text per item as it is drawn or written.
    history_path : path, optional
        A nightly metrics history (JSON lines); its trend figure is added when it has lines.

    Returns
    -------
    ReportSummary
    """
    t_start = time.perf_counter()
    say = progress or (lambda _msg: None)
    results_path = Path(results_path)
    with store.open_results(results_path) as f:
        records = store.read_table(f) if "index" in f else []
        prov = store.provenance(f)
        out = Path(out_dir) if out_dir is not None else Path("reports") / str(prov["spec_name"])
        out.mkdir(parents=True, exist_ok=True)
        reader = _Reader(f)
        say(f"reading {results_path}: {len(records)} listed runs")
        infos = {r.run_id: case_info(reader.case(r.run_id)) for r in records}
        sets = cl.split_sets(records, infos)
        say("judging the claims of CLAIMS.md")
        claim_sets = {s: cl.evaluate_claims(ev) for s, ev in sets.items()}
        items, notes = plan(reader, records, sets, out)
        drawn: list[Drawn] = []
        for k, item in enumerate(items, 1):
            say(f"[{k}/{len(items)}] drawing {item.what}")
            d = item.draw()
            if d is not None:
                drawn.append(Drawn(replace(d.item, claim_set=item.claim_set), d.files))
            else:
                notes.append(f"{item.what}: nothing to draw")
        drawn += sampled_figures(f, out, say)
        trend = history_item(history_path, out)
        if trend is not None:
            say("drawing the nightly metrics history")
            drawn.append(trend)
    say("writing metrics.md, metrics.csv, claims.md, index.html")
    steps = {rid: info.step_N for rid, info in infos.items()}
    mtables = tables.metric_tables(records, steps)
    files = [p for d in drawn for p in d.files]
    files.append(_write(out / "metrics.md", tables.metrics_markdown(mtables, results_path.name)))
    files.append(_write(out / "metrics.csv", tables.metrics_csv(records)))
    files.append(_write(out / "claims.md", tables.claims_markdown(claim_sets, results_path.name)))
    if not records:
        notes.append("the results file lists no runs")
    page = html.Page(
        f"ehbench report: {prov.get('spec_name', results_path.stem)}",
        str(results_path),
        time.strftime("%Y-%m-%d %H:%M:%S %Z"),
        prov,
        store.status_counts(records),
        claim_sets,
        [d.item for d in drawn],
        mtables,
        notes,
        time.perf_counter() - t_start,
    )
    files.append(_write(out / "index.html", html.render(page)))
    return ReportSummary(
        out,
        tuple(files),
        {s: cl.counts(r) for s, r in claim_sets.items()},
        time.perf_counter() - t_start,
        tuple(notes),
    )
