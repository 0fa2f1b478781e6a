"""Analysis of sampled studies from the stored metrics: Morris (mu*, sigma) and Sobol (S1, ST)
indices with confidence intervals, Monte Carlo summaries, their HDF5 group and figures.

The inputs are read back from the results file, never recomputed from a simulation: the
sample matrix from the ``given`` values of the study's listings (row = ``position``), which
must equal the design's matrix (:mod:`ehbench.study.sampling`), and the outputs from the
``/metrics`` table. Only runs with status ``ok`` and a finite value count; a Sobol base
sample or a Morris trajectory with a missing row is dropped whole (the estimators need
complete blocks) and the number dropped is recorded: indices from the rest are biased if
the failures depend on the inputs.

The parent writes ``/analysis/<study>`` after a completed ``ehbench run`` (and
``ehbench analyse RESULTS`` on demand) by the store's rule: a new file is built beside the
old one and renamed into place. A group records the fingerprint of the runs it was made
from (the study's run ids by position); readers skip a stale one. Layout:
``docs/results-format.md`` ("/analysis").
"""

from __future__ import annotations

import contextlib
import hashlib
import json
import math
import os
import shutil
import tempfile
import warnings
from collections.abc import Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import h5py
import numpy as np

from ehbench import __version__, store
from ehbench.core.errors import EhbenchError
from ehbench.store import RunRecord

if TYPE_CHECKING:  # the report reads analyses without the spec side (pint, yaml, SALib)
    from ehbench.study.sampling import Design

CONF_LEVEL = 0.95  #: confidence level of the bootstrap intervals [-]
NUM_RESAMPLES = 1000  #: bootstrap resamples of the confidence intervals
QUANTILES = (0.05, 0.5, 0.95)  #: Monte Carlo summary quantiles [-]
INDICES = {
    "morris": ("mu", "mu_star", "sigma", "mu_star_conf"),
    "sobol": ("S1", "S1_conf", "ST", "ST_conf"),
    "monte_carlo": ("mean", "sd", "p05", "p50", "p95", "min", "max"),
}
SECOND_ORDER = ("S2", "S2_conf")
GROUP = "analysis"


def _plain(a: Any) -> Any:
    """An array as nested lists, non-finite values as None (JSON null)."""
    arr = np.asarray(a, dtype=float)
    if arr.ndim == 0:
        return float(arr) if math.isfinite(float(arr)) else None
    return [_plain(x) for x in arr]


class GsaError(EhbenchError, ValueError):
    """A study that cannot be analysed as its design says (the file does not match it)."""


def require_salib() -> None:
    """ImportError with the one-line fix if SALib is missing."""
    try:
        import SALib  # noqa: F401
    except ImportError:
        raise ImportError(
            "sensitivity groups need SALib (pip install 'ehbench[sensitivity]')"
        ) from None


@dataclass(frozen=True)
class MetricResult:
    """The indices of one metric: name -> array over the keys ((D,), or (D, D) for S2;
    () for a Monte Carlo summary); blocks used and dropped; notes."""

    metric: str
    values: dict[str, np.ndarray]
    n_used: int
    n_dropped: int
    notes: tuple[str, ...] = ()


@dataclass(frozen=True)
class Analysis:
    """The analysis of one sampled study."""

    study: str
    kind: str
    method: str
    keys: tuple[str, ...]
    design: str  # Design.to_json(): the identity of the design
    fingerprint: str  # of the runs (study's run ids by position)
    n_rows: int  # rows of the design found in the file
    n_cases: int  # rows of the design
    results: tuple[MetricResult, ...]

    @property
    def metrics(self) -> tuple[str, ...]:
        return tuple(r.metric for r in self.results)

    def result(self, metric: str) -> MetricResult:
        for r in self.results:
            if r.metric == metric:
                return r
        raise KeyError(f"{self.study}: metric {metric!r} not analysed ({', '.join(self.metrics)})")

    def to_json(self) -> dict[str, Any]:
        """Plain JSON (NaN as null)."""

        return {
            "study": self.study,
            "kind": self.kind,
            "method": self.method,
            "keys": list(self.keys),
            "n_rows": self.n_rows,
            "n_cases": self.n_cases,
            "metrics": {
                r.metric: {
                    "n_used": r.n_used,
                    "n_dropped": r.n_dropped,
                    "notes": list(r.notes),
                    **{k: _plain(v) for k, v in r.values.items()},
                }
                for r in self.results
            },
        }


# --- inputs and outputs from the stored records ----------------------------------------


def fingerprint(records: Sequence[RunRecord]) -> str:
    """SHA-256 (16 hex digits) of a study's (position, run id) pairs in position order."""
    pairs = sorted((r.position, r.run_id) for r in records)
    return hashlib.sha256(json.dumps(pairs).encode()).hexdigest()[:16]


def _given(value: Any) -> float:
    return float(value["scale"] if isinstance(value, dict) else value)


def stored_inputs(design: Design, records: Sequence[RunRecord]) -> np.ndarray:
    """The sample matrix as stored (NaN rows where a position is missing); GsaError if it
    differs from the design's matrix."""
    x = np.full((design.n_cases, len(design.keys)), np.nan)
    for r in records:
        if not 0 <= r.position < design.n_cases or set(r.given) != set(design.keys):
            raise GsaError(f"study {design.study}: run {r.run_id} is not a row of its design")
        x[r.position] = [_given(r.given[k]) for k in design.keys]
    expected = design.matrix()
    have = ~np.isnan(x).any(axis=1)
    if not np.array_equal(x[have], expected[have]):
        raise GsaError(
            f"study {design.study}: the stored samples differ from the design of the spec "
            "(the file was made from another spec or version)"
        )
    return x


def stored_outputs(design: Design, records: Sequence[RunRecord], metric: str) -> np.ndarray:
    """The metric by design row: NaN where the row is missing, the run not ok, or the value
    undefined."""
    y = np.full(design.n_cases, np.nan)
    for r in records:
        if r.status == "ok":
            y[r.position] = r.metrics[metric]
    return y


def complete_blocks(y: np.ndarray, block: int) -> np.ndarray:
    """Mask of the rows whose whole block (consecutive ``block`` rows) is finite."""
    ok = np.isfinite(y).reshape(-1, block).all(axis=1)
    return np.repeat(ok, block)


# --- the analyses (pure functions over arrays) ------------------------------------------


def _salib(call: Any, *args: Any, **kw: Any) -> tuple[Any, tuple[str, ...]]:
    """Run a SALib analysis; its warnings become notes."""
    with warnings.catch_warnings(record=True) as caught, np.errstate(all="ignore"):
        warnings.simplefilter("always")
        out = call(*args, **kw)
    return out, tuple(dict.fromkeys(str(w.message).strip() for w in caught))


def _nan_result(design: Design, metric: str, n_dropped: int, note: str) -> MetricResult:
    d = len(design.keys)
    names = INDICES[design.method or design.kind]
    values = {k: np.full(() if design.kind == "monte_carlo" else d, np.nan) for k in names}
    if design.second_order:
        values.update({k: np.full((d, d), np.nan) for k in SECOND_ORDER})
    return MetricResult(metric, values, 0, n_dropped, (note,))


def _dropped_note(n: int, total: int, what: str) -> tuple[str, ...]:
    if not n:
        return ()
    return (
        f"{n} of {total} {what} dropped (a run missing, not ok, or the metric undefined); "
        "biased if the failures depend on the inputs",
    )


def morris_indices(design: Design, x: np.ndarray, y: np.ndarray, metric: str) -> MetricResult:
    """mu, mu*, sigma of the elementary effects [metric unit per full range of a key] and the
    bootstrap half-width of mu* at CONF_LEVEL, from the complete trajectories."""
    from SALib.analyze import morris

    keep = complete_blocks(y, design.block)
    n_used, n_dropped = int(keep.sum()) // design.block, int((~keep).sum()) // design.block
    if n_used < 2:
        return _nan_result(design, metric, n_dropped, "fewer than 2 complete trajectories")
    si, notes = _salib(
        morris.analyze, design.problem(), x[keep], y[keep], num_resamples=NUM_RESAMPLES,
        conf_level=CONF_LEVEL, num_levels=design.levels, seed=design.seed + 1,
    )  # fmt: skip
    values = {k: np.asarray(si[k], dtype=float) for k in INDICES["morris"]}
    notes = _dropped_note(n_dropped, design.n, "trajectories") + notes
    return MetricResult(metric, values, n_used, n_dropped, notes)


def sobol_indices(design: Design, y: np.ndarray, metric: str) -> MetricResult:
    """First-order S1 and total ST Sobol indices (S2 with second order) and their bootstrap
    half-widths at CONF_LEVEL, from the complete base samples."""
    from SALib.analyze import sobol

    keep = complete_blocks(y, design.block)
    n_used, n_dropped = int(keep.sum()) // design.block, int((~keep).sum()) // design.block
    if n_used < 2:
        return _nan_result(design, metric, n_dropped, "fewer than 2 complete base samples")
    if np.ptp(y[keep]) == 0:
        return _nan_result(design, metric, n_dropped, "the metric is constant: no variance")
    si, notes = _salib(
        sobol.analyze, design.problem(), y[keep], calc_second_order=design.second_order,
        num_resamples=NUM_RESAMPLES, conf_level=CONF_LEVEL, seed=design.seed + 1,
    )  # fmt: skip
    names = INDICES["sobol"] + (SECOND_ORDER if design.second_order else ())
    values = {k: np.asarray(si[k], dtype=float) for k in names}
    notes = _dropped_note(n_dropped, design.n, "base samples") + notes
    return MetricResult(metric, values, n_used, n_dropped, notes)


def mc_summary(y: np.ndarray, metric: str) -> MetricResult:
    """Mean, standard deviation (ddof 1), quantiles, min and max of the finite values."""
    v = y[np.isfinite(y)]
    n_dropped = int(y.size - v.size)
    notes = _dropped_note(n_dropped, int(y.size), "runs")
    if v.size < 2:
        return MetricResult(
            metric, {k: np.array(np.nan) for k in INDICES["monte_carlo"]}, int(v.size),
            n_dropped, (*notes, "fewer than 2 values"),
        )  # fmt: skip
    q = np.quantile(v, QUANTILES)
    stats = (v.mean(), v.std(ddof=1), *q, v.min(), v.max())
    values = {k: np.array(float(s)) for k, s in zip(INDICES["monte_carlo"], stats, strict=True)}
    return MetricResult(metric, values, int(v.size), n_dropped, notes)


def analyse(
    design: Design, records: Sequence[RunRecord], metrics: Sequence[str] | None = None
) -> Analysis:
    """The analysis of one study's stored records (those of ``records.study == design.study``)."""
    recs = [r for r in records if r.study == design.study]
    x = stored_inputs(design, recs)
    results = []
    for metric in metrics or design.metrics:
        y = stored_outputs(design, recs, metric)
        if design.kind == "monte_carlo":
            results.append(mc_summary(y, metric))
        elif design.method == "morris":
            results.append(morris_indices(design, x, y, metric))
        else:
            results.append(sobol_indices(design, y, metric))
    return Analysis(
        design.study, design.kind, design.method, design.keys, design.to_json(),
        fingerprint(recs), len(recs), design.n_cases, tuple(results),
    )  # fmt: skip


# --- the HDF5 group -------------------------------------------------------------------------


def _write_group(f: h5py.File, a: Analysis) -> None:
    root = f.require_group(GROUP)
    if a.study in root:
        del root[a.study]
    g = root.create_group(a.study, track_order=True)
    attrs = {
        "kind": a.kind,
        "method": a.method,
        "keys": json.dumps(list(a.keys)),
        "design": a.design,
        "fingerprint": a.fingerprint,
        "n_rows": a.n_rows,
        "n_cases": a.n_cases,
        "metrics": json.dumps(list(a.metrics)),
        "conf_level": CONF_LEVEL,
        "num_resamples": NUM_RESAMPLES,
        "ehbench_version": __version__,
        "created": store.now_iso(),
    }
    g.attrs.update(attrs)
    for r in a.results:
        m = g.create_group(r.metric)
        m.attrs.update(
            {"n_used": r.n_used, "n_dropped": r.n_dropped, "notes": json.dumps(list(r.notes))}
        )
        for name, arr in r.values.items():
            m.create_dataset(name, data=np.asarray(arr, dtype=np.float64), track_times=False)


def _read_group(g: h5py.Group, study: str) -> Analysis:
    results = []
    for metric in json.loads(g.attrs["metrics"]):
        m = g[metric]
        values = {name: np.asarray(m[name][()], dtype=float) for name in m}
        notes = tuple(json.loads(m.attrs["notes"]))
        results.append(
            MetricResult(metric, values, int(m.attrs["n_used"]), int(m.attrs["n_dropped"]), notes)
        )
    return Analysis(
        study, str(g.attrs["kind"]), str(g.attrs["method"]), tuple(json.loads(g.attrs["keys"])),
        str(g.attrs["design"]), str(g.attrs["fingerprint"]), int(g.attrs["n_rows"]),
        int(g.attrs["n_cases"]), tuple(results),
    )  # fmt: skip


def _fsync(path: Path) -> None:
    fd = os.open(path, os.O_RDONLY)
    try:
        os.fsync(fd)
    finally:
        os.close(fd)


def write(out: Path, analyses: Sequence[Analysis]) -> None:
    """Put ``/analysis/<study>`` of each analysis into the results file, atomically: a copy
    is edited beside it, fsynced and renamed into place. The caller holds the output's lock."""
    out = Path(out)
    tmp = out.with_name(f".{out.name}.analysis.tmp")
    tmp.unlink(missing_ok=True)
    try:
        shutil.copyfile(out, tmp)
        with h5py.File(tmp, "r+", libver=store.LIBVER) as f:
            for a in analyses:
                _write_group(f, a)
        _fsync(tmp)
        os.replace(tmp, out)
        _fsync(out.parent)
    finally:
        tmp.unlink(missing_ok=True)


@contextlib.contextmanager
def _opened(source: str | Path | h5py.File) -> Iterator[h5py.File]:
    if isinstance(source, h5py.File):
        yield source
        return
    with store.open_results(source) as f:
        yield f


def read(source: str | Path | h5py.File, fresh_only: bool = True) -> dict[str, Analysis]:
    """The stored analyses by study; with ``fresh_only`` those whose fingerprint matches the
    study's runs now in the file (a stale one, left by runs since changed, is skipped)."""
    with _opened(source) as f:
        if GROUP not in f:
            return {}
        stored = {name: _read_group(f[GROUP][name], name) for name in f[GROUP]}
        if not fresh_only:
            return stored
        records = store.read_table(f) if "index" in f else []
    by_study: dict[str, list[RunRecord]] = {}
    for r in records:
        by_study.setdefault(r.study, []).append(r)
    return {s: a for s, a in stored.items() if fingerprint(by_study.get(s, [])) == a.fingerprint}


def refresh(out: Path, designs: Sequence[Design]) -> list[str]:
    """After a run (the caller holds the lock): analyse each sampled study whose stored
    analysis is missing or stale, keeping metrics analysed before; returns the studies written."""
    if not designs:
        return []
    records = store.read_table(out)
    stored = read(out, fresh_only=False)
    todo = []
    for d in designs:
        fp = fingerprint([r for r in records if r.study == d.study])
        old = stored.get(d.study)
        if old is not None and (old.fingerprint, old.design) == (fp, d.to_json()):
            continue
        extra = old.metrics if old is not None and old.design == d.to_json() else ()
        todo.append(analyse(d, records, list(dict.fromkeys((*d.metrics, *extra)))))
    if todo:
        write(out, todo)
    return [a.study for a in todo]


# --- ehbench analyse RESULTS ---------------------------------------------------------------


def spec_of(results: Path) -> Any:
    """The spec a results file was made from (its stored text and overrides), parsed again."""
    from ehbench.study.spec import load_spec

    prov = store.provenance(results)
    with tempfile.TemporaryDirectory(prefix="ehbench-analyse-") as tmp:
        path = Path(tmp) / f"{prov['spec_name']}.yaml"
        path.write_text(str(prov["spec_text"]))
        return load_spec(path, list(prov.get("spec_overrides") or []))


def designs_of(spec: Any) -> list[Design]:
    """The designs of a spec's sampled groups, in spec order."""
    from ehbench.study.groups import parse_groups

    return [g.design for g in parse_groups(spec) if g.design is not None]


def analyse_file(
    results: Path, studies: Sequence[str] = (), metrics: Sequence[str] = ()
) -> list[Analysis]:
    """``ehbench analyse``: analyse the sampled studies of a results file (all, or
    ``studies``) on their metrics (or ``metrics``), store and return the analyses."""
    from ehbench.sim.metrics import ALL_METRIC_KEYS

    results = Path(results)
    bad = [m for m in metrics if m not in ALL_METRIC_KEYS]
    if bad:
        raise GsaError(f"--metric {bad[0]}: not a metric (one of {', '.join(ALL_METRIC_KEYS)})")
    with store.lock(results):
        designs = designs_of(spec_of(results))
        names = [d.study for d in designs]
        unknown = [s for s in studies if s not in names]
        if unknown:
            raise GsaError(
                f"--study {unknown[0]}: not a sampled study of the file "
                f"(sampled: {', '.join(names) or 'none'})"
            )
        chosen = [d for d in designs if not studies or d.study in studies]
        records = store.read_table(results)
        out = [analyse(d, records, list(metrics) or None) for d in chosen]
        if out:
            write(results, out)
    return out


def _pm(v: float, c: float) -> str:
    if not math.isfinite(v):
        return "-"
    return f"{v:.4g} +- {c:.2g}" if math.isfinite(c) else f"{v:.4g}"


def format_analyses(analyses: Sequence[Analysis]) -> str:
    """Markdown tables: per study and metric, the indices of each key (+- the CI half-width)."""
    lines = []
    for a in analyses:
        what = a.method or a.kind
        lines += [f"## {a.study} ({what}, {a.n_rows}/{a.n_cases} rows)", ""]
        for r in a.results:
            lines.append(f"### {r.metric} ({r.n_used} used, {r.n_dropped} dropped)")
            lines += [f"- {n}" for n in r.notes]
            lines.append("")
            lines += _table(a, r)
            lines.append("")
    return "\n".join(lines)


def _table(a: Analysis, r: MetricResult) -> list[str]:
    v = r.values
    if a.kind == "monte_carlo":
        head = "| " + " | ".join(INDICES["monte_carlo"]) + " |"
        row = "| " + " | ".join(f"{float(v[k]):.4g}" for k in INDICES["monte_carlo"]) + " |"
        return [head, "|" + "---:|" * len(INDICES["monte_carlo"]), row]
    if a.method == "morris":
        out = ["| key | mu* | mu | sigma |", "|---|---:|---:|---:|"]
        for j, k in enumerate(a.keys):
            mu_star = _pm(v["mu_star"][j], v["mu_star_conf"][j])
            out.append(f"| {k} | {mu_star} | {v['mu'][j]:.4g} | {v['sigma'][j]:.4g} |")
        return out
    out = ["| key | S1 | ST |", "|---|---:|---:|"]
    for j, k in enumerate(a.keys):
        out.append(
            f"| {k} | {_pm(v['S1'][j], v['S1_conf'][j])} | {_pm(v['ST'][j], v['ST_conf'][j])} |"
        )
    return out


# --- figures (the report draws them; they read the HDF5 file only) ---------------------------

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


def _top(*arrays: np.ndarray) -> float:
    """The largest finite value of the arrays, 1 if there is none or it is not > 0."""
    vals = np.concatenate([np.ravel(x) for x in arrays])
    vals = vals[np.isfinite(vals)]
    top = float(vals.max()) if vals.size else 0.0
    return top if top > 0 else 1.0


def morris_figure(a: Analysis) -> Any:
    """mu* against sigma, one panel per metric, each key a labelled point."""
    from matplotlib.figure import Figure

    rows, cols = _grid(len(a.results))
    fig = Figure(figsize=(4.2 * cols, 3.6 * rows), layout="constrained")
    axes = fig.subplots(rows, cols, squeeze=False).ravel()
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
    for ax in axes[len(a.results) :]:
        ax.set_visible(False)
    fig.suptitle(f"Morris screening - study {a.study}")
    return fig


def sobol_figure(a: Analysis) -> Any:
    """S1 and ST bars per key with their intervals, one panel per metric."""
    from matplotlib.figure import Figure

    rows, cols = _grid(len(a.results))
    fig = Figure(figsize=(4.2 * cols, 3.6 * rows), layout="constrained")
    axes = fig.subplots(rows, cols, squeeze=False).ravel()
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
    for ax in axes[len(a.results) :]:
        ax.set_visible(False)
    fig.suptitle(f"Sobol indices - study {a.study}")
    return fig


def mc_figure(a: Analysis, records: Sequence[RunRecord]) -> Any:
    """Histograms of each analysed metric over the study's ok runs, with the quantiles."""
    from matplotlib.figure import Figure

    rows, cols = _grid(len(a.results))
    fig = Figure(figsize=(4.2 * cols, 3.2 * rows), layout="constrained")
    axes = fig.subplots(rows, cols, squeeze=False).ravel()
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
    for ax in axes[len(a.results) :]:
        ax.set_visible(False)
    fig.suptitle(f"Monte Carlo - study {a.study}")
    return fig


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
    with _opened(source) as f:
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
