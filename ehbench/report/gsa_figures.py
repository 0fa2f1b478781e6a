"""Figures of the stored analyses of sampled studies (:mod:`ehbench.analysis.gsa`): Morris
mu*-sigma, Sobol S1/ST bars, Monte Carlo histograms, with their names, captions and notes.
They read the HDF5 file only (no spec, no SALib)."""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import h5py
import numpy as np

from ehbench import store
from ehbench.analysis.gsa import CONF_LEVEL, Analysis, read
from ehbench.store import RunRecord

CAPTIONS = {
    "morris": "Morris screening: mean absolute elementary effect mu* (change of the metric "
    "per full range of the key, error bars the {conf:.0%} bootstrap interval) against the "
    "standard deviation sigma of the effects. Far right: influential; high: non-linear or "
    "interacting.",
    "sobol": "Sobol indices: first order S1 (the key alone) and total ST (with all its "
    "interactions), error bars the {conf:.0%} bootstrap interval. ST - S1 is the share of "
    "the variance the key causes through interactions.",
    "monte_carlo": "Monte Carlo: the distribution of each metric over the sampled cases (ok "
    "runs), with the 5 %, 50 % and 95 % quantiles.",
}


def _leaf(key: str) -> str:
    return key.rsplit(".", 1)[-1]


def _grid(n: int) -> tuple[int, int]:
    cols = min(n, 3)
    return math.ceil(n / cols), cols


def _panels(n: int, height: float) -> tuple[Any, np.ndarray]:
    """A figure with n panels (up to 3 a row) of ``height`` inches, and its axes, flat."""
    from matplotlib.figure import Figure

    rows, cols = _grid(n)
    fig = Figure(figsize=(4.2 * cols, height * rows), layout="constrained")
    return fig, fig.subplots(rows, cols, squeeze=False).ravel()


def _finish(fig: Any, axes: np.ndarray, n: int, title: str) -> Any:
    """The figure with its unused panels hidden and its title."""
    for ax in axes[n:]:
        ax.set_visible(False)
    fig.suptitle(title)
    return fig


def _top(*arrays: np.ndarray) -> float:
    """The largest finite value of the arrays, 1 if there is none or it is not > 0."""
    vals = np.concatenate([np.ravel(x) for x in arrays])
    vals = vals[np.isfinite(vals)]
    top = float(vals.max()) if vals.size else 0.0
    return top if top > 0 else 1.0


def morris_figure(a: Analysis) -> Any:
    """mu* against sigma, one panel per metric, each key a labelled point."""
    fig, axes = _panels(len(a.results), 3.6)
    for ax, r in zip(axes, a.results, strict=False):
        v = r.values
        ax.errorbar(v["mu_star"], v["sigma"], xerr=v["mu_star_conf"], fmt="o", capsize=3)
        for j, k in enumerate(a.keys):
            if math.isfinite(v["mu_star"][j]) and math.isfinite(v["sigma"][j]):
                ax.annotate(
                    _leaf(k),
                    (v["mu_star"][j], v["sigma"][j]),
                    textcoords="offset points",
                    xytext=(4, 4),
                    fontsize=8,
                )
        ax.set(title=f"{r.metric} ({r.n_used} trajectories)", xlabel="mu*", ylabel="sigma")
        top = _top(v["mu_star"] + np.nan_to_num(v["mu_star_conf"]), v["sigma"])
        ax.plot([0, top], [0, top], ls="--", lw=0.8, color="0.5", label="sigma = mu*")
        ax.set_xlim(0, 1.15 * top)
        ax.set_ylim(0, 1.2 * top)
        ax.legend(fontsize=8, loc="upper left")
        ax.locator_params(nbins=5)
        ax.grid(alpha=0.3)
    return _finish(fig, axes, len(a.results), f"Morris screening - study {a.study}")


def sobol_figure(a: Analysis) -> Any:
    """S1 and ST bars per key with their intervals, one panel per metric."""
    fig, axes = _panels(len(a.results), 3.6)
    x = np.arange(len(a.keys))
    for ax, r in zip(axes, a.results, strict=False):
        v = r.values
        ax.bar(x - 0.2, v["S1"], 0.4, yerr=v["S1_conf"], capsize=3, label="S1", color="#4477aa")
        ax.bar(x + 0.2, v["ST"], 0.4, yerr=v["ST_conf"], capsize=3, label="ST", color="#ee6677")
        ax.set_xticks(x, [_leaf(k) for k in a.keys], rotation=30, ha="right")
        ax.set(title=f"{r.metric} ({r.n_used} base samples)", ylabel="index")
        ax.axhline(0, color="0.5", lw=0.8)
        ax.legend(fontsize=8)
        ax.grid(alpha=0.3, axis="y")
    return _finish(fig, axes, len(a.results), f"Sobol indices - study {a.study}")


def mc_figure(a: Analysis, records: Sequence[RunRecord]) -> Any:
    """Histograms of each analysed metric over the study's ok runs, with the quantiles."""
    fig, axes = _panels(len(a.results), 3.2)
    ok = [r for r in records if r.study == a.study and r.status == "ok"]
    for ax, r in zip(axes, a.results, strict=False):
        y = np.array([rec.metrics[r.metric] for rec in ok], dtype=float)
        y = y[np.isfinite(y)]
        if y.size:
            ax.hist(y, bins=min(50, max(5, int(np.sqrt(y.size)))), color="#4477aa", alpha=0.8)
        for q in ("p05", "p50", "p95"):
            val = float(r.values[q])
            if math.isfinite(val):
                ax.axvline(val, color="#ee6677", lw=1, ls="--" if q != "p50" else "-")
        ax.set(title=f"{r.metric} (n = {r.n_used})", ylabel="runs")
        ax.locator_params(axis="x", nbins=5)
        ax.grid(alpha=0.3)
    return _finish(fig, axes, len(a.results), f"Monte Carlo - study {a.study}")


def figure_name(a: Analysis) -> str:
    """File stem of a study's figure: morris_<study>, sobol_<study> or mc_<study>."""
    return f"{'mc' if a.kind == 'monte_carlo' else a.method}_{a.study}"


def caption(a: Analysis) -> str:
    """The caption of a study's figure."""
    return CAPTIONS[a.method or a.kind].format(conf=CONF_LEVEL)


def notes(a: Analysis) -> tuple[str, ...]:
    """The notes of a study's analysis, metric by metric, and a missing-rows note."""
    out = [f"{r.metric}: {n}" for r in a.results for n in r.notes]
    if a.n_rows < a.n_cases:
        out.insert(0, f"{a.n_cases - a.n_rows} of {a.n_cases} design rows are not in the file")
    return tuple(out)


def analysis_figures(source: str | Path | h5py.File) -> list[tuple[Analysis, Any]]:
    """(analysis, figure) of every fresh analysis in the file (HDF5 only)."""
    with store.opened(source) as f:
        analyses = read(f)
        mc = any(a.kind == "monte_carlo" for a in analyses.values())
        records = store.read_table(f) if mc else []
    out = []
    for a in analyses.values():
        if a.kind == "monte_carlo":
            out.append((a, mc_figure(a, records)))
        else:
            out.append((a, morris_figure(a) if a.method == "morris" else sobol_figure(a)))
    return out


def gsa_figures(results_path: str | Path | h5py.File) -> list[tuple[str, Any]]:
    """(name, matplotlib Figure) of every fresh analysis in the file: Morris mu*-sigma,
    Sobol S1/ST bars, Monte Carlo histograms. Reads the HDF5 file only."""
    return [(figure_name(a), fig) for a, fig in analysis_figures(results_path)]
