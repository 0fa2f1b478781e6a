"""Analysis of sampled studies from the stored metrics: Morris (mu*, sigma) and Sobol (S1, ST)
indices with confidence intervals, Monte Carlo summaries and their HDF5 group (the figures:
:mod:`ehbench.report.gsa_figures`).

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

import hashlib
import json
import math
import tempfile
import warnings
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import h5py
import numpy as np

from ehbench import __version__, store
from ehbench.core.clock import now_iso
from ehbench.core.errors import EhbenchError
from ehbench.core.optional import require_salib  # noqa: F401  (its old home)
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
GROUP = store.ANALYSIS_GROUP


def _plain(a: Any) -> Any:
    """An array as nested lists, non-finite values as None (JSON null)."""
    arr = np.asarray(a, dtype=float)
    if arr.ndim == 0:
        return float(arr) if math.isfinite(float(arr)) else None
    return [_plain(x) for x in arr]


class GsaError(EhbenchError, ValueError):
    """A study that cannot be analysed as its design says (the file does not match it)."""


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


def _to_group(a: Analysis) -> store.AnalysisGroup:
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
        "created": now_iso(),
    }
    metrics = tuple(
        store.MetricGroup(
            r.metric,
            {"n_used": r.n_used, "n_dropped": r.n_dropped, "notes": json.dumps(list(r.notes))},
            dict(r.values),
        )
        for r in a.results
    )
    return store.AnalysisGroup(a.study, attrs, metrics)


def _from_group(g: store.AnalysisGroup) -> Analysis:
    by_name = {m.name: m for m in g.metrics}
    results = []
    for metric in json.loads(g.attrs["metrics"]):
        m = by_name[metric]
        notes = tuple(json.loads(m.attrs["notes"]))
        results.append(
            MetricResult(metric, m.arrays, int(m.attrs["n_used"]), int(m.attrs["n_dropped"]), notes)
        )
    at = g.attrs
    return Analysis(
        g.study, str(at["kind"]), str(at["method"]), tuple(json.loads(at["keys"])),
        str(at["design"]), str(at["fingerprint"]), int(at["n_rows"]), int(at["n_cases"]),
        tuple(results),
    )  # fmt: skip


def write(out: Path, analyses: Sequence[Analysis]) -> None:
    """Put ``/analysis/<study>`` of each analysis into the results file, atomically (the
    store's rule: a copy is edited beside it, fsynced and renamed into place). The caller
    holds the output's lock."""
    store.write_analyses(Path(out), [_to_group(a) for a in analyses])


def read(source: str | Path | h5py.File, fresh_only: bool = True) -> dict[str, Analysis]:
    """The stored analyses by study; with ``fresh_only`` those whose fingerprint matches the
    study's runs now in the file (a stale one, left by runs since changed, is skipped)."""
    with store.opened(source) as f:
        stored = {s: _from_group(g) for s, g in store.read_analyses(f).items()}
        if not stored or not fresh_only:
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
