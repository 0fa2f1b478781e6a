"""Figures of step metrics as pure functions (plain data in, a matplotlib Figure out): the
sensitivity page (metrics against the controller's model mismatch) and the valve-port
asymmetry of claim C13. Colours, the reference style and saving are those of
:mod:`ehbench.report.figures`."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field

import numpy as np
from matplotlib.figure import Figure
from matplotlib.lines import Line2D

from ehbench.report.figures import CLEAN_VERDICTS, REFERENCE_STYLE, padded

OUTLIER_GAP = 3.0  #: sensitivity axes: a point this many spans beyond the rest is off-scale
#: Sensitivity-page colour and marker of each mismatched model value.
PARAMETER_STYLES = {
    "beta_e": ("#7b3294", "o"),
    "cv": ("#e66101", "s"),
    "cl": ("#008837", "^"),
}


@dataclass(frozen=True)
class Curve:
    """One mismatched model value on the sensitivity page.

    ``x`` is the mismatch [%]; ``y[(row, direction)]`` the metric in display units per
    point (NaN where not measured), direction 'apply' or 'remove'; ``verdicts`` the run
    verdict of each point (empty: all clean). A point whose verdict is not in
    `CLEAN_VERDICTS` is crossed out and does not set the y limits.
    """

    name: str
    label: str
    x: np.ndarray
    y: Mapping[tuple[str, str], np.ndarray]
    verdicts: tuple[str, ...] = ()

    def clean(self) -> np.ndarray:
        """Whether each point's run is clean (bool array like ``x``)."""
        if not self.verdicts:
            return np.ones(len(self.x), dtype=bool)
        return np.array([v in CLEAN_VERDICTS for v in self.verdicts], dtype=bool)


@dataclass(frozen=True)
class Row:
    """A row of the sensitivity page: metric key, y label (display units), and the smallest
    y span shown (so that differences far below it do not look large)."""

    key: str
    ylabel: str
    min_span: float


SENSITIVITY_ROWS = (
    Row("overshoot_pct", "overshoot [%]", 1.0),
    Row("rise_time_ms", "10-90 % rise time [ms]", 2.0),
    Row("settling_time_ms", "2 % settling time [ms]", 2.0),
    Row("ss_error_pct", "steady-state error [% of step]", 0.5),
    Row("peak_current_mA", "peak |i| [mA]", 0.2),
)
DIRECTIONS = (("apply", "application of the step"), ("remove", "removal of the step"))


@dataclass(frozen=True)
class StepResponse:
    """A normalised step response: tau = t - t0 [s], y = (F - F_from)/(F_to - F_from) [-]."""

    label: str
    colour: str
    tau: Mapping[str, np.ndarray] = field(default_factory=dict)  # direction -> tau
    y: Mapping[str, np.ndarray] = field(default_factory=dict)  # direction -> y


# --- the sensitivity page ---


def robust_limits(values: np.ndarray, min_span: float) -> tuple[float, float] | None:
    """y limits that show the bulk of the points, None without finite values.

    From the sorted values, an end value is an outlier if its gap to the next one exceeds
    `OUTLIER_GAP` x the span of the others (at least ``min_span``); at most a quarter of
    the points (one of three) are dropped this way. Outliers are drawn at the edge with
    their value; the span shown is at least ``min_span``.
    """
    v = np.sort(values[np.isfinite(values)])
    if v.size == 0:
        return None
    lo, hi = 0, v.size - 1
    for _ in range(max(1, v.size // 4) if v.size >= 3 else 0):
        if v[hi] - v[hi - 1] > OUTLIER_GAP * max(v[hi - 1] - v[lo], min_span):
            hi -= 1
        elif v[lo + 1] - v[lo] > OUTLIER_GAP * max(v[hi] - v[lo + 1], min_span):
            lo += 1
        else:
            break
    a, b = float(v[lo]), float(v[hi])
    if b - a < min_span:
        mid = 0.5 * (a + b)
        a, b = mid - 0.5 * min_span, mid + 0.5 * min_span
    return padded(a, b)


def _missing_markers(ax, x: np.ndarray, y: np.ndarray, colour: str, marker: str) -> None:
    """Open markers at the top edge for points that are not measured (NaN)."""
    gaps = ~np.isfinite(y)
    if gaps.any():
        ax.plot(
            x[gaps],
            np.full(gaps.sum(), 0.98),
            linestyle="none",
            marker=marker,
            markerfacecolor="white",
            markeredgecolor=colour,
            markersize=6,
            clip_on=False,
            transform=ax.get_xaxis_transform(),
            zorder=5,
        )


def _offscale(ax, x: np.ndarray, y: np.ndarray, colour: str, lim: tuple[float, float]) -> None:
    """Points beyond the y limits: an arrow marker at the edge and the value."""
    for xi, yi in zip(x, y, strict=True):
        if not np.isfinite(yi) or lim[0] <= yi <= lim[1]:
            continue
        top = yi > lim[1]
        edge = lim[1] if top else lim[0]
        ax.plot(
            [xi],
            [edge],
            marker="^" if top else "v",
            color=colour,
            markersize=7,
            clip_on=False,
            zorder=5,
        )
        ax.annotate(
            f"{yi:.3g}",
            (xi, edge),
            xytext=(4, -10 if top else 4),
            textcoords="offset points",
            fontsize=7,
            color=colour,
        )


def sensitivity_figure(
    title: str,
    curves: Sequence[Curve],
    rows: Sequence[Row] = SENSITIVITY_ROWS,
) -> Figure:
    """Step metrics against the model mismatch [%]: one row per metric, application and
    removal in two columns, one line per mismatched value (`PARAMETER_STYLES`).

    Points that are NaN (not measured, or not settled) are open markers at the top edge;
    points far outside the bulk (see `robust_limits`) are arrows at the edge with the value.
    """
    fig = Figure(figsize=(11.0, 2.2 * len(rows) + 1.4), layout="constrained")
    axes = fig.subplots(len(rows), len(DIRECTIONS), sharex=True, squeeze=False)
    for j, (direction, heading) in enumerate(DIRECTIONS):
        for k, row in enumerate(rows):
            _sensitivity_panel(axes[k][j], curves, row, direction)
            if j == 0:
                axes[k][j].set_ylabel(row.ylabel)
        axes[0][j].set_title(heading, fontsize=10)
        axes[-1][j].set_xlabel("controller model mismatch [% of nominal]")
    handles = [
        Line2D([], [], color=_style(c)[0], marker=_style(c)[1], label=c.label) for c in curves
    ]
    handles += [
        Line2D([], [], color="black", linestyle=":", label="nominal model"),
        Line2D(
            [],
            [],
            color="grey",
            marker="o",
            markerfacecolor="white",
            linestyle="none",
            label="open, at the top: not measured / not settled",
        ),
        Line2D(
            [],
            [],
            color="grey",
            marker="^",
            linestyle="none",
            label="arrow: off the scale (value written)",
        ),
    ]
    if any(not c.clean().all() for c in curves):
        handles.append(Line2D([], [], color="black", marker="x", linestyle="none",
                              label="x: run not ok (verdict in the notes)"))  # fmt: skip
    fig.legend(
        handles=handles,
        loc="outside lower center",
        ncol=min(len(handles), 6),
        fontsize=8.5,
        frameon=False,
    )
    fig.suptitle(title, fontsize=12)
    return fig


def _style(c: Curve) -> tuple[str, str]:
    return PARAMETER_STYLES.get(c.name, ("#444444", "d"))


def _sensitivity_panel(ax, curves: Sequence[Curve], row: Row, direction: str) -> None:
    """One metric in one direction; the y limits from the clean points (all if none)."""
    series = [
        (c, np.asarray(y, dtype=float))
        for c in curves
        if (y := c.y.get((row.key, direction))) is not None
    ]
    clean = [y[c.clean()] for c, y in series]
    pool = clean if any(np.isfinite(y).any() for y in clean) else [y for _, y in series]
    lim = robust_limits(np.concatenate(pool) if pool else np.zeros(0), row.min_span)
    for c, y in series:
        colour, marker = _style(c)
        order = np.argsort(c.x)
        x, yy = c.x[order], y[order]
        ax.plot(x, yy, color=colour, marker=marker, markersize=5, linewidth=1.4)
        bad = ~c.clean()[order]
        if bad.any():
            ax.plot(x[bad], yy[bad], linestyle="none", marker="x", color="black",
                    markersize=9, zorder=6)  # fmt: skip
        _missing_markers(ax, x, yy, colour, marker)
        if lim is not None:
            _offscale(ax, x, yy, colour, lim)
    if lim is not None:
        ax.set_ylim(*lim)
    ax.axvline(0.0, color="black", linewidth=0.8, linestyle=":")
    ax.grid(True, alpha=0.3)


# --- the valve-port asymmetry (claim C13) ---


def asymmetry_figure(title: str, responses: Sequence[StepResponse]) -> Figure:
    """Application against removal of the step, normalised, for each rig.

    Left: y = (F - F_from)/(F_to - F_from) against t - t0 [ms] (application solid,
    removal dotted). Right: the difference application - removal [% of step].
    """
    fig = Figure(figsize=(11.0, 4.2), layout="constrained")
    ax_y, ax_d = fig.subplots(1, 2)
    for r in responses:
        for direction, style in (("apply", "-"), ("remove", ":")):
            if direction in r.y:
                ax_y.plot(
                    1e3 * r.tau[direction],
                    r.y[direction],
                    color=r.colour,
                    linestyle=style,
                    linewidth=1.6,
                    label=f"{r.label}: {dict(DIRECTIONS)[direction]}",
                )
        if "apply" in r.y and "remove" in r.y:
            n = min(r.y["apply"].size, r.y["remove"].size)
            d = 100.0 * (r.y["apply"][:n] - r.y["remove"][:n])
            ax_d.plot(1e3 * r.tau["apply"][:n], d, color=r.colour, linewidth=1.6, label=r.label)
    ax_y.axhline(1.0, **REFERENCE_STYLE)
    ax_y.set_xlabel("time from the step centre t - t0 [ms]")
    ax_y.set_ylabel("normalised force (F - F_from)/(F_to - F_from) [-]")
    ax_y.legend(fontsize=8)
    ax_d.axhline(0.0, **REFERENCE_STYLE)
    ax_d.set_xlabel("time from the step centre t - t0 [ms]")
    ax_d.set_ylabel("application - removal [% of step]")
    ax_d.legend(fontsize=8)
    for ax in (ax_y, ax_d):
        ax.grid(True, alpha=0.3)
    fig.suptitle(title, fontsize=12)
    return fig
