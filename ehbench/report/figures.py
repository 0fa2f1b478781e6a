"""The report's figures as pure functions: plain data in, a matplotlib Figure out.

No simulation, no files: :mod:`ehbench.report.build` reads the HDF5 file, turns runs into
the small data classes below, and saves what these functions return. This module draws
the transient figures (Figs 4-8: force with an inset on the plateau, tracking error,
travel, current); :mod:`ehbench.report.metric_figures` the sensitivity page and the
valve-port asymmetry. Figures are built
with ``matplotlib.figure.Figure`` (no pyplot, no global state) and render with the Agg
backend. Units on every axis; one colour per controller kind (`CONTROLLER_COLOURS`) or per
grid value (`grid_colours`, by the value's index within its group), the same in every
figure; the reference is a dashed black line.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path

import matplotlib
import numpy as np
from matplotlib.figure import Figure
from matplotlib.lines import Line2D
from matplotlib.ticker import MaxNLocator

CONTROLLER_COLOURS = {
    "nlc": "#1f77b4",
    "pid": "#d62728",
    "lsfi": "#2ca02c",
    "smc": "#9467bd",
    "nlc_lf": "#8c564b",
    "nlc_pl": "#e377c2",
}
OTHER_COLOURS = ("#ff7f0e", "#17becf", "#bcbd22", "#7f7f7f")
GRID_CMAP = "viridis"
GRID_RANGE = (0.08, 0.88)  #: part of the colour map used (its ends are near black, yellow)
CLIP_SPANS = 0.6  #: y axes show at most this many anchor spans beyond the anchor range
REFERENCE_STYLE = {"color": "black", "linestyle": "--", "linewidth": 1.2}
#: Verdicts drawn as clean runs: 'ok', and 'n/a' (a file written before verdicts existed).
CLEAN_VERDICTS = ("ok", "n/a")
INSET_FRACTION = 0.03  #: the plateau inset shows the settled level +- this x the step
PNG_DPI = 110


def controller_colour(kind: str) -> str:
    """The fixed colour of a controller kind (others get a stable colour from its name)."""
    if kind in CONTROLLER_COLOURS:
        return CONTROLLER_COLOURS[kind]
    return OTHER_COLOURS[sum(map(ord, kind)) % len(OTHER_COLOURS)]


def grid_colours(n: int) -> list[str]:
    """``n`` colours of `GRID_CMAP`, one per grid value index, low to high."""
    cmap = matplotlib.colormaps[GRID_CMAP]
    lo, hi = GRID_RANGE
    pts = [0.5 * (lo + hi)] if n == 1 else np.linspace(lo, hi, n)
    return [matplotlib.colors.to_hex(cmap(float(p))) for p in pts]


# --- data ---


@dataclass(frozen=True)
class Trace:
    """One run's stored channels to draw (SI): t [s], F, F_d [N], i [A], x_p [m].

    ``verdict`` is the run's closed-loop verdict: one not in `CLEAN_VERDICTS` is named in
    the legend (``k_o = 2000 [limit_cycle]``), drawn thin and underneath, and does not set
    the axis limits. ``note`` is appended to the legend (e.g. where an unstable run's data
    stop; such a run is not clean either). ``settled`` is the run's settled level [N] per
    window (the target plus its stored steady-state error; NaN if unknown). ``nominal``
    draws it thicker.
    """

    label: str
    colour: str
    t: np.ndarray
    channels: Mapping[str, np.ndarray]
    nominal: bool = False
    note: str = ""
    verdict: str = "ok"
    settled: tuple[float, ...] = ()

    @property
    def clean(self) -> bool:
        """Whether the run sets the axis limits (a clean verdict and no note)."""
        return self.verdict in CLEAN_VERDICTS and not self.note


@dataclass(frozen=True)
class Window:
    """A time window of a transient figure [s], e.g. around the application of the step.

    ``zoom_from`` [s] is where the inset on the plateau starts (the step centre), ``F_from``
    and ``F_to`` [N] the reference's levels before and after the step; NaN (the default)
    draws no inset.
    """

    title: str
    start: float
    stop: float
    zoom_from: float = math.nan
    F_from: float = math.nan
    F_to: float = math.nan


@dataclass(frozen=True)
class Panel:
    """A row of a transient figure: y label and how to get y (display units) from a trace."""

    ylabel: str
    values: Callable[[Trace], np.ndarray | None]
    reference: Callable[[Trace], np.ndarray | None] | None = None
    zero_line: bool = False


def _channel(tr: Trace, name: str, scale: float, offset_first: bool = False) -> np.ndarray | None:
    y = tr.channels.get(name)
    if y is None:
        return None
    y = np.asarray(y, dtype=float) * scale
    return y - y[0] if offset_first and y.size else y


def tracking_error(tr: Trace) -> np.ndarray | None:
    """F_d - F [N] of a trace (None without both channels)."""
    F, F_d = tr.channels.get("F"), tr.channels.get("F_d")
    if F is None or F_d is None:
        return None
    n = min(len(F), len(F_d))
    return np.asarray(F_d, dtype=float)[:n] - np.asarray(F, dtype=float)[:n]


PANELS: dict[str, Panel] = {
    "force": Panel(
        "force F [kN]", lambda tr: _channel(tr, "F", 1e-3), lambda tr: _channel(tr, "F_d", 1e-3)
    ),
    "error": Panel("error F_d - F [N]", tracking_error, zero_line=True),
    "travel": Panel("piston travel x_p - x_p(0) [mm]", lambda tr: _channel(tr, "x_p", 1e3, True)),
    "current": Panel("valve current i [mA]", lambda tr: _channel(tr, "i", 1e3)),
}

# --- transient figures (Figs 4-8) ---


def _finite_range(arrays: Sequence[np.ndarray]) -> tuple[float, float] | None:
    vals = [a[np.isfinite(a)] for a in arrays if a is not None and a.size]
    vals = [v for v in vals if v.size]
    if not vals:
        return None
    return min(float(v.min()) for v in vals), max(float(v.max()) for v in vals)


def padded(lo: float, hi: float, frac: float = 0.08) -> tuple[float, float]:
    pad = frac * (hi - lo) if hi > lo else max(abs(hi), 1.0) * 0.1
    return lo - pad, hi + pad


def axis_limits(
    data: Sequence[np.ndarray], anchor: Sequence[np.ndarray], kept: Sequence[np.ndarray] = ()
) -> tuple[float, float] | None:
    """y limits: the range of ``data``, but at most `CLIP_SPANS` spans of the ``anchor``
    range (the reference, or the nominal run) beyond it, so one oscillating run does not
    flatten the others; widened to the whole range of ``kept`` (the runs whose verdict is
    'ok', and the reference: never cut); padded. None without data."""
    rng = _finite_range([*data, *kept])
    if rng is None:
        return None
    ref = _finite_range(anchor)
    lo, hi = rng
    if ref is not None:
        span = max(ref[1] - ref[0], 1e-9 * max(abs(ref[0]), abs(ref[1]), 1.0))
        lo, hi = max(lo, ref[0] - CLIP_SPANS * span), min(hi, ref[1] + CLIP_SPANS * span)
    keep = _finite_range(kept)
    if keep is not None:
        lo, hi = min(lo, keep[0]), max(hi, keep[1])
    return padded(lo, hi)


def _cut(tr: Trace, y: np.ndarray, start: float, stop: float) -> tuple[np.ndarray, np.ndarray]:
    n = min(tr.t.size, y.size)
    t, y = tr.t[:n], y[:n]
    m = (t >= start) & (t <= stop)
    return t[m], y[m]


def legend_label(tr: Trace) -> str:
    """The legend text of a trace: its label, ``[verdict]`` if not clean, ``(note)``."""
    verdict = "" if tr.verdict in CLEAN_VERDICTS else f" [{tr.verdict}]"
    return tr.label + verdict + (f" ({tr.note})" if tr.note else "")


def _draw_trace(ax, tr: Trace, t: np.ndarray, y: np.ndarray) -> None:
    """A trace's line, labelled with its legend text (`lines_off_axes` reads it back)."""
    if not tr.clean:  # not ok: thin and underneath; an unstable one: an x where data stop
        ax.plot(t, y, color=tr.colour, linewidth=0.8, alpha=0.7, zorder=1, label=legend_label(tr))
        ok = np.flatnonzero(np.isfinite(y))
        if tr.note and ok.size:
            ax.plot(t[ok[-1]], y[ok[-1]], marker="x", color=tr.colour, markersize=7, zorder=4,
                    label="_stop")  # fmt: skip
        return
    ax.plot(t, y, color=tr.colour, linewidth=2.2 if tr.nominal else 1.4,
            zorder=3 if tr.nominal else 2, label=legend_label(tr))  # fmt: skip


def _draw_panel(ax, key: str, traces: Sequence[Trace], w: Window) -> bool:
    """One panel in one window; True if it drew the reference.

    The y limits (`axis_limits`) hold the whole of the reference and of the runs whose
    verdict is 'ok'; runs of verdict 'n/a' (a file without verdicts) are cut at
    `CLIP_SPANS` around the reference or nominal run; runs that are not clean do not count
    (unless no run is clean).
    """
    panel = PANELS[key]
    ax.set_label(key)
    kept: list[np.ndarray] = []  # verdict ok, and the reference
    unknown: list[np.ndarray] = []  # verdict n/a
    anchor: list[np.ndarray] = []
    everything: list[np.ndarray] = []
    for tr in traces:
        y = panel.values(tr)
        if y is None:
            continue
        t, y = _cut(tr, y, w.start, w.stop)
        _draw_trace(ax, tr, t, y)
        everything.append(y)
        if tr.clean:
            (kept if tr.verdict == "ok" else unknown).append(y)
            if tr.nominal:
                anchor = [y]
    ref = _reference(panel, traces, w)
    if ref is not None:
        ax.plot(*ref, zorder=5, label="_reference", **REFERENCE_STYLE)
        kept.append(ref[1])
        anchor = [ref[1]]
    if panel.zero_line:
        ax.axhline(0.0, color="black", linewidth=0.8, linestyle=":", zorder=4, label="_zero")
    if kept or unknown:
        lim = axis_limits(unknown, anchor or unknown, kept)
    else:  # no clean run: the range of all
        lim = axis_limits(everything, everything)
    if lim is not None:
        ax.set_ylim(*lim)
    ax.set_xlim(w.start, w.stop)
    ax.grid(True, alpha=0.3)
    return ref is not None


def _reference(
    panel: Panel, traces: Sequence[Trace], w: Window
) -> tuple[np.ndarray, np.ndarray] | None:
    """(t, y) of a panel's reference in a window (that of the first trace that has one)."""
    if panel.reference is None:
        return None
    for tr in traces:
        y = panel.reference(tr)
        if y is not None:
            return _cut(tr, y, w.start, w.stop)
    return None


def settled_centre(traces: Sequence[Trace], j: int, w: Window) -> float:
    """The centre of window ``j``'s plateau inset [N]: the median settled level of the clean
    traces that have one, else the reference's level after the step ``w.F_to``."""
    levels = [tr.settled[j] for tr in traces if tr.clean and j < len(tr.settled)]
    levels = [v for v in levels if math.isfinite(v)]
    return float(np.median(levels)) if levels else w.F_to


def _draw_inset(ax, traces: Sequence[Trace], j: int, w: Window) -> None:
    """The zoom on the plateau: the clean traces and the reference from ``w.zoom_from`` to
    ``w.stop``, y = settled level +- `INSET_FRACTION` of the step [kN]; in the empty corner
    of the force panel (below the plateau after a rise, above it after a fall)."""
    step = abs(w.F_to - w.F_from)
    if not (math.isfinite(w.zoom_from) and step > 0 and w.zoom_from < w.stop):
        return
    rising = w.F_to > w.F_from
    inset = ax.inset_axes((0.5, 0.07 if rising else 0.45, 0.47, 0.46))
    inset.set_label("inset")
    inset.set_in_layout(False)  # inside its panel: the layout need not place it (faster)
    for tr in traces:
        y = _channel(tr, "F", 1e-3)
        if tr.clean and y is not None:
            inset.plot(*_cut(tr, y, w.zoom_from, w.stop), color=tr.colour,
                       linewidth=1.6 if tr.nominal else 1.0)  # fmt: skip
    ref = next((r for tr in traces if (r := _channel(tr, "F_d", 1e-3)) is not None), None)
    if ref is not None:
        inset.plot(*_cut(traces[0], ref, w.zoom_from, w.stop), **REFERENCE_STYLE)
    centre, half = 1e-3 * settled_centre(traces, j, w), 1e-3 * INSET_FRACTION * step
    inset.set_ylim(centre - half, centre + half)
    inset.set_xlim(w.zoom_from, w.stop)
    inset.tick_params(labelsize=7)
    inset.xaxis.set_major_locator(MaxNLocator(4))
    inset.yaxis.set_major_locator(MaxNLocator(4))
    inset.grid(True, alpha=0.3)
    inset.set_title(f"zoom: settled level ± {100 * INSET_FRACTION:g} % of the step",
                    fontsize=7, pad=2)  # fmt: skip
    inset.set_facecolor("#fbfbfb")


def transient_figure(
    title: str,
    traces: Sequence[Trace],
    windows: Sequence[Window],
    panels: Sequence[str],
    skipped: Sequence[str] = (),
) -> Figure:
    """Stacked panels (rows: ``panels`` of `PANELS`) against time, one column per window.

    Parameters
    ----------
    title : str
        Figure title.
    traces : sequence of Trace
        The runs to draw, in legend order. Runs that are not clean (`Trace.clean`: a verdict
        not in `CLEAN_VERDICTS`, or a note) are drawn thin, named with their verdict in the
        legend, and do not set the axis limits; unstable ones end with an x.
    windows : sequence of Window
        Time windows [s], e.g. the application and the removal of the step. A window with a
        plateau gets an inset on it in the force panel (`_draw_inset`).
    panels : sequence of str
        Keys of `PANELS`, top to bottom ('force', 'error' (F_d - F [N]), 'travel',
        'current'); the columns share the time axis.
    skipped : sequence of str
        Legend entries for runs that are not drawn (no traces, errors).
    """
    fig = Figure(figsize=(5.6 * len(windows) + 0.6, 2.4 * len(panels) + 1.6), layout="constrained")
    axes = fig.subplots(len(panels), len(windows), sharex="col", squeeze=False)
    ref_drawn = False
    for j, w in enumerate(windows):
        for k, key in enumerate(panels):
            ref_drawn |= _draw_panel(axes[k][j], key, traces, w)
            if key == "force":
                _draw_inset(axes[k][j], traces, j, w)
            if j == 0:
                axes[k][j].set_ylabel(PANELS[key].ylabel)
        axes[0][j].set_title(w.title, fontsize=10)
        axes[-1][j].set_xlabel("time t [s]")
    handles = [
        Line2D(
            [],
            [],
            color=tr.colour,
            linewidth=2.2 if tr.nominal else 1.4,
            alpha=1.0 if tr.clean else 0.7,
            label=legend_label(tr),
        )  # fmt: skip
        for tr in traces
    ]
    if ref_drawn:
        handles.append(Line2D([], [], label="reference F_d", **REFERENCE_STYLE))
    handles += [Line2D([], [], color="none", label=f"not drawn: {s}") for s in skipped]
    ncol = min(len(handles), 4 if all(tr.clean for tr in traces) else 3)
    fig.legend(handles=handles, loc="outside lower center", ncol=ncol, fontsize=8.5, frameon=False)
    fig.suptitle(title, fontsize=12)
    return fig


def lines_off_axes(fig: Figure) -> dict[str, list[str]]:
    """The traces that leave the y limits of a transient figure's panels: legend text ->
    the panels ('force', 'error', ...) it leaves, in order (insets are not counted)."""
    out: dict[str, list[str]] = {}
    for ax in fig.axes:
        if ax.get_label() not in PANELS:
            continue
        lo, hi = ax.get_ylim()
        for line in ax.get_lines():
            name = line.get_label()
            y = np.asarray(line.get_ydata(), dtype=float)
            y = y[np.isfinite(y)]
            if name.startswith("_") or not y.size or lo <= y.min() and y.max() <= hi:
                continue
            panels = out.setdefault(name, [])
            if ax.get_label() not in panels:
                panels.append(ax.get_label())
    return out


# --- saving ---


def save(fig: Figure, out_dir: Path, name: str) -> tuple[Path, Path]:
    """Write ``name.png`` and ``name.svg`` (reproducible: no date, fixed SVG ids)."""
    out_dir.mkdir(parents=True, exist_ok=True)
    png, svg = out_dir / f"{name}.png", out_dir / f"{name}.svg"
    with matplotlib.rc_context({"svg.hashsalt": "ehbench", "svg.fonttype": "none"}):
        fig.savefig(png, dpi=PNG_DPI, metadata={"Software": None})
        fig.set_layout_engine("none")  # keep the positions found for the PNG: half the cost
        fig.savefig(svg, metadata={"Date": None})
    return png, svg


def unstable_note(t_stop: float) -> str:
    """Legend note of an unstable run (its verdict is named beside it): where its data
    stop [s]."""
    return f"data stop at t = {t_stop:.3f} s" if math.isfinite(t_stop) else "no valid data"
