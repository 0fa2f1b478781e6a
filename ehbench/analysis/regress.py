"""Regression of a study's metrics against a committed baseline, with per-metric tolerances.

A baseline (``baselines/NAME.json``, ``docs/regression.md``) holds the status and every
metric of each run of a study, at full precision, and the tolerances they are compared with.
A metric fails when ``|new - baseline| > band`` with ``band = max(abs, rel |baseline|)``;
NaN against NaN passes, NaN against a number fails. A status change between classes
(ok, unstable, error) fails; a run of the baseline missing from the new results fails; a new
run without a baseline is listed and does not fail.

Runs are matched by run id (the content hash of the case); a baseline run whose id is not in
the new results is then matched by its (study, label) listings, which survives a change
that rehashes every case (a rig preset edit): such a pair is compared and flagged
``case changed``.

Pure functions over :class:`Run` tuples, plus the small IO of the baseline file (floats
written with ``repr`` so they round-trip exactly; NaN and infinities as the strings
``"NaN"``, ``"Infinity"``, ``"-Infinity"``).
"""

from __future__ import annotations

import json
import math
import os
import time
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

from ehbench.core.errors import EhbenchError
from ehbench.core.fields import check_bounds, fld
from ehbench.sim.metrics import ALL_METRIC_KEYS

FORMAT = "ehbench-baseline"
FORMAT_VERSION = 1
DEFAULT_REL = 1e-6  #: relative band of every metric [-]: far above rounding, far below 1 % nudges
#: absolute band per metric [the metric's unit]; counts (oscillations, sign changes) get 0
DEFAULT_ABS: Mapping[str, float] = {
    "overshoot_pct": 1e-6,
    "rise_time_s": 1e-9,
    "settling_time_s": 1e-9,
    "steady_state_error_N": 1e-6,
    "peak_current_mA": 1e-9,
    "max_travel_mm": 1e-9,
    "iae_Ns": 1e-9,
    "rms_error_N": 1e-6,
    "oscillation_count": 0.0,
    "chatter_rate_hz": 0.0,
}
WILDCARD = "*"  #: in a study or run override: every metric
STATUS = "status"  #: the metric column of a status row
RUN = "run"  #: the metric column of a missing or new run
BY_ID, BY_LABEL = "run id", "(study, label)"
_NONFINITE = {"NaN": math.nan, "Infinity": math.inf, "-Infinity": -math.inf}
_TOL_KEYS = ("abs", "rel")


class BaselineError(EhbenchError, ValueError):
    """A baseline file that is missing or malformed (the message names the key path)."""


# --- data -------------------------------------------------------------------------------


@dataclass(frozen=True)
class Tolerance:
    """A comparison band: ``max(abs, rel |baseline|)``."""

    abs: float = fld(0.0, "", "absolute band [the metric's unit]", lo=0.0)
    rel: float = fld(DEFAULT_REL, "", "relative band, fraction of |baseline| [-]", lo=0.0)

    def __post_init__(self) -> None:
        check_bounds(self)

    def band(self, baseline: float) -> float:
        """The allowed |new - baseline| [the metric's unit]."""
        return max(self.abs, self.rel * abs(baseline)) if math.isfinite(baseline) else self.abs


@dataclass(frozen=True)
class Tolerances:
    """Defaults per metric, and partial overrides ({"abs"?, "rel"?}) per study and per run
    (keyed by run id or label); a metric key or ``"*"`` inside each override."""

    default: Mapping[str, Tolerance]
    studies: Mapping[str, Mapping[str, Mapping[str, float]]] = field(default_factory=dict)
    runs: Mapping[str, Mapping[str, Mapping[str, float]]] = field(default_factory=dict)


def default_tolerances(keys: Sequence[str] = ALL_METRIC_KEYS) -> Tolerances:
    """DEFAULT_ABS and DEFAULT_REL for each key (a ``_down`` key takes its plain key's)."""
    tol = {k: Tolerance(DEFAULT_ABS.get(k.removesuffix("_down"), 0.0), DEFAULT_REL) for k in keys}
    return Tolerances(tol)


@dataclass(frozen=True)
class Run:
    """One unique run (run id) with the listed cases it stands for."""

    run_id: str
    listings: tuple[tuple[str, str], ...]  # (study, label), spec order
    controller: str
    status: str
    metrics: Mapping[str, float]

    @property
    def label(self) -> str:
        """The first listing's label."""
        return self.listings[0][1] if self.listings else ""

    @property
    def studies(self) -> tuple[str, ...]:
        return tuple(dict.fromkeys(s for s, _ in self.listings))


@dataclass(frozen=True)
class Baseline:
    """A baseline file: the runs of a study and the tolerances to compare them with."""

    spec_name: str
    metric_keys: tuple[str, ...]
    tolerances: Tolerances
    runs: tuple[Run, ...]
    source: Mapping[str, Any] = field(default_factory=dict)


def runs_from_records(records: Iterable[Any]) -> tuple[Run, ...]:
    """Unique runs from ``store.read_table`` records (a run listed in several studies once)."""
    first: dict[str, Any] = {}
    listings: dict[str, list[tuple[str, str]]] = {}
    for r in records:
        first.setdefault(r.run_id, r)
        listings.setdefault(r.run_id, []).append((r.study, r.label))
    return tuple(Run(rid, tuple(listings[rid]), r.controller, r.status, dict(r.metrics))
                 for rid, r in first.items())  # fmt: skip


def status_class(status: str) -> str:
    """'ok', 'unstable' (any 'unstable: ...') or 'error'."""
    return "unstable" if status.startswith("unstable") else "ok" if status == "ok" else "error"


# --- matching ---------------------------------------------------------------------------


@dataclass(frozen=True)
class Pair:
    """A baseline run and a new run to compare (either None when missing), how they were
    matched, and the (study, label) listings that joined them (spec order)."""

    base: Run | None
    new: Run | None
    matched_by: str = ""
    listings: tuple[tuple[str, str], ...] = ()

    @property
    def label(self) -> str:
        """The first joining listing's label, else the run's own."""
        if self.listings:
            return self.listings[0][1]
        run = self.new if self.new is not None else self.base
        return run.label if run is not None else ""


def match(base: Sequence[Run], new: Sequence[Run]) -> tuple[Pair, ...]:
    """Pair baseline runs with new runs: by run id, then by (study, label) (docs/regression.md).

    A baseline run pairs with the new run of the same id. Each of its (study, label)
    listings that the new results list under a run whose id is not in the baseline pairs
    it with that run too: a case changed. A shared case can so pair with several new runs
    (a change that splits it); each distinct pair is compared once. A baseline run in no
    pair is missing; a new run in no pair is new.
    """
    new_ids = {r.run_id: r for r in new}
    base_ids = {r.run_id for r in base}
    by_listing: dict[tuple[str, str], Run] = {}
    for r in new:
        for item in r.listings:
            by_listing.setdefault(item, r)
    pairs: list[Pair] = []
    for b in base:
        if b.run_id in new_ids:
            same = tuple(x for x in b.listings if x in new_ids[b.run_id].listings)
            pairs.append(Pair(b, new_ids[b.run_id], BY_ID, same))
        changed: dict[str, list[tuple[str, str]]] = {}
        for item in b.listings:
            n = by_listing.get(item)
            if n is not None and n.run_id not in base_ids:
                changed.setdefault(n.run_id, []).append(item)
        pairs += [Pair(b, new_ids[rid], BY_LABEL, tuple(items)) for rid, items in changed.items()]
        if b.run_id not in new_ids and not changed:
            pairs.append(Pair(b, None))
    paired = {p.new.run_id for p in pairs if p.new is not None}
    return (*pairs, *(Pair(None, n) for n in new if n.run_id not in paired))


# --- tolerances -------------------------------------------------------------------------


def _override(tol: Tolerance, table: Mapping[str, Mapping[str, float]], metric: str) -> Tolerance:
    for key in (WILDCARD, metric):  # the metric's own entry beats the wildcard
        if key in table:
            tol = replace(tol, **table[key])
    return tol


def tolerance_for(tols: Tolerances, metric: str, base: Run, new: Run | None,
                  listings: Sequence[tuple[str, str]] = ()) -> Tolerance:  # fmt: skip
    """The tolerance of one metric of a pair: a run override (by either run id or a label)
    wins; else a study override, the tightest at the baseline value if the pair is in
    several studies that override the metric; else the default. ``listings`` (the pair's)
    default to the baseline run's."""
    default = tols.default[metric]
    listings = tuple(listings) or base.listings
    keys = [base.run_id, *([new.run_id] if new else []), *(lbl for _, lbl in listings)]
    for key in keys:
        if key in tols.runs:
            return _override(default, tols.runs[key], metric)
    value = base.metrics.get(metric, math.nan)
    studies = dict.fromkeys(s for s, _ in listings)
    cands = [_override(default, tols.studies[s], metric) for s in studies
             if s in tols.studies and {metric, WILDCARD} & set(tols.studies[s])]  # fmt: skip
    return min(cands, key=lambda t: t.band(value)) if cands else default


# --- comparison -------------------------------------------------------------------------


@dataclass(frozen=True)
class Row:
    """One line of the regression table.

    ``metric`` is a metric key, ``"status"`` or ``"run"`` (a missing or a new run);
    ``diff = new - baseline`` and ``rel_diff = diff / |baseline|`` where both are numbers.
    """

    run_id: str
    label: str
    metric: str
    baseline: float | str | None
    new: float | str | None
    diff: float | None = None
    rel_diff: float | None = None
    band: float | None = None
    failed: bool = False
    note: str = ""


Verdict = tuple[bool, float | None, float | None, str]


def compare_values(base: float, new: float, tol: Tolerance) -> Verdict:
    """(failed, difference, relative difference, note) of one metric value against its
    baseline. NaN vs NaN and equal infinities pass; a non-finite value against anything
    else fails."""
    if not (math.isfinite(base) and math.isfinite(new)):
        same = (math.isnan(base) and math.isnan(new)) or base == new
        if same:
            return False, None, None, ""
        return True, None, None, f"{_word(base)} vs {_word(new)}"
    diff = new - base
    rel = diff / abs(base) if base != 0 else (0.0 if diff == 0 else math.copysign(math.inf, diff))
    return abs(diff) > tol.band(base), diff, rel, ""


def _word(v: float) -> str:
    if math.isfinite(v):
        return "a number"
    return "NaN" if math.isnan(v) else "inf" if v > 0 else "-inf"


def _metric_rows(p: Pair, tols: Tolerances) -> list[Row]:
    b, n = p.base, p.new
    assert b is not None and n is not None
    rows = []
    for key in dict.fromkeys([*b.metrics, *n.metrics]):
        if key not in n.metrics:
            rows.append(Row(n.run_id, p.label, key, b.metrics[key], None, failed=True,
                            note="metric missing from the new results"))  # fmt: skip
        elif key not in b.metrics or key not in tols.default:
            rows.append(Row(n.run_id, p.label, key, None, n.metrics[key],
                            note="new metric, no baseline (not a failure)"))  # fmt: skip
        else:
            tol = tolerance_for(tols, key, b, n, p.listings)
            failed, diff, rel, note = compare_values(b.metrics[key], n.metrics[key], tol)
            rows.append(Row(n.run_id, p.label, key, b.metrics[key], n.metrics[key], diff, rel,
                            tol.band(b.metrics[key]), failed, note))  # fmt: skip
    return rows


def _pair_rows(p: Pair, tols: Tolerances) -> list[Row]:
    b, n = p.base, p.new
    if n is None:
        assert b is not None
        return [Row(b.run_id, p.label, RUN, "present", "missing", failed=True,
                    note="run missing from the new results")]  # fmt: skip
    if b is None:
        return [Row(n.run_id, p.label, RUN, "absent", "new",
                    note="new run, not in the baseline (not a failure)")]  # fmt: skip
    rows = []
    if p.matched_by == BY_LABEL:
        rows.append(Row(n.run_id, p.label, RUN, b.run_id, n.run_id,
                        note=f"case changed: run id {b.run_id} -> {n.run_id}, matched by "
                             f"{BY_LABEL}"))  # fmt: skip
    changed = status_class(b.status) != status_class(n.status)
    rows.append(Row(n.run_id, p.label, STATUS, b.status, n.status, failed=changed,
                    note=f"status changed ({status_class(b.status)} -> "
                         f"{status_class(n.status)})" if changed else ""))  # fmt: skip
    return rows + _metric_rows(p, tols)


@dataclass(frozen=True)
class Comparison:
    """The outcome of a regression: every row, the pairs, and counts."""

    rows: tuple[Row, ...]
    pairs: tuple[Pair, ...]

    @property
    def failures(self) -> tuple[Row, ...]:
        return tuple(r for r in self.rows if r.failed)

    @property
    def passed(self) -> bool:
        return not self.failures

    def counts(self) -> dict[str, int]:
        """Matching and outcome counts (the summary line)."""
        rows, f = self.rows, self.failures
        metric = [r for r in rows if r.metric not in (STATUS, RUN) and r.baseline is not None]
        return {
            "by_run_id": sum(p.matched_by == BY_ID for p in self.pairs),
            "by_label": sum(p.matched_by == BY_LABEL for p in self.pairs),
            "missing": sum(p.new is None for p in self.pairs),
            "new": sum(p.base is None for p in self.pairs),
            "metrics_compared": len(metric),
            "metrics_failed": sum(r.failed for r in metric),
            "status_changed": sum(r.failed and r.metric == STATUS for r in rows),
            "failures": len(f),
        }

    def shown(self, show_all: bool) -> tuple[Row, ...]:
        """Failures, and the informational rows (new runs, changed cases); all with --all."""
        return tuple(r for r in self.rows if show_all or r.failed or r.metric == RUN)


def compare(baseline: Baseline, new: Sequence[Run]) -> Comparison:
    """Compare new runs against a baseline (pure)."""
    pairs = match(baseline.runs, new)
    rows = [row for p in pairs for row in _pair_rows(p, baseline.tolerances)]
    return Comparison(tuple(rows), pairs)


# --- the baseline file ------------------------------------------------------------------


def encode_float(v: float) -> float | str:
    """A float for JSON: itself (repr round-trips exactly), or "NaN" / "Infinity" / "-Infinity"."""
    if math.isnan(v):
        return "NaN"
    return v if math.isfinite(v) else ("Infinity" if v > 0 else "-Infinity")


def decode_float(v: Any, path: str) -> float:
    """Inverse of :func:`encode_float`; BaselineError naming ``path`` for anything else."""
    if isinstance(v, (int, float)) and not isinstance(v, bool):
        return float(v)
    if isinstance(v, str) and v in _NONFINITE:
        return _NONFINITE[v]
    raise BaselineError(f'{path}: expected a number, "NaN", "Infinity" or "-Infinity", got {v!r}')


def _tol_json(t: Tolerance) -> dict[str, float]:
    return {"abs": float(t.abs), "rel": float(t.rel)}


def baseline_to_json(b: Baseline) -> str:
    """The baseline file's text (sorted nowhere: runs in spec order, metrics in key order)."""
    doc = {
        "format": FORMAT,
        "format_version": FORMAT_VERSION,
        "about": "ehbench regression baseline; metrics are generated by `ehbench baseline "
        "update`, tolerances may be edited (docs/regression.md)",
        "spec_name": b.spec_name,
        "source": dict(b.source),
        "metric_keys": list(b.metric_keys),
        "tolerances": {
            "default": {k: _tol_json(t) for k, t in b.tolerances.default.items()},
            "studies": {s: dict(o) for s, o in b.tolerances.studies.items()},
            "runs": {s: dict(o) for s, o in b.tolerances.runs.items()},
        },
        "runs": {
            r.run_id: {
                "listings": [list(x) for x in r.listings],
                "controller": r.controller,
                "status": r.status,
                "metrics": {k: encode_float(v) for k, v in r.metrics.items()},
            }
            for r in b.runs
        },  # fmt: skip
    }
    return json.dumps(doc, indent=2, allow_nan=False) + "\n"


def write_baseline(path: Path, b: Baseline) -> None:
    """Write the baseline file atomically (a complete new file renamed into place)."""
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(path.name + ".new")
    tmp.write_text(baseline_to_json(b))
    os.replace(tmp, path)


def _need(doc: Mapping[str, Any], key: str, kind: type | tuple[type, ...], path: str) -> Any:
    if key not in doc:
        raise BaselineError(f"{path}{key}: missing")
    if not isinstance(doc[key], kind):
        name = kind.__name__ if isinstance(kind, type) else " or ".join(k.__name__ for k in kind)
        raise BaselineError(f"{path}{key}: expected {name}, got {doc[key]!r}")
    return doc[key]


def _parse_tol(v: Any, path: str, partial: bool) -> dict[str, float]:
    if not isinstance(v, dict):
        raise BaselineError(f"{path}: expected a mapping with abs and rel, got {v!r}")
    for k in v:
        if k not in _TOL_KEYS:
            raise BaselineError(f"{path}.{k}: unknown key (expected abs, rel)")
    if not partial:
        for k in _TOL_KEYS:
            _need(v, k, (int, float), f"{path}.")
    out = {k: decode_float(v[k], f"{path}.{k}") for k in _TOL_KEYS if k in v}
    for k, x in out.items():
        if not (math.isfinite(x) and x >= 0):
            raise BaselineError(f"{path}.{k}: {x!r} is not a finite number >= 0")
    return out


def _parse_overrides(v: Any, path: str, keys: Sequence[str]) -> dict[str, dict[str, Any]]:
    if not isinstance(v, dict):
        raise BaselineError(f"{path}: expected a mapping, got {v!r}")
    out: dict[str, dict[str, Any]] = {}
    for name, table in v.items():
        if not isinstance(table, dict):
            raise BaselineError(f"{path}.{name}: expected a mapping of metric -> {{abs, rel}}")
        for metric, tol in table.items():
            if metric != WILDCARD and metric not in keys:
                raise BaselineError(f"{path}.{name}.{metric}: not a metric of this baseline")
            out.setdefault(name, {})[metric] = _parse_tol(tol, f"{path}.{name}.{metric}", True)
    return out


def _parse_tolerances(doc: Any, keys: Sequence[str]) -> Tolerances:
    if not isinstance(doc, dict):
        raise BaselineError(f"tolerances: expected a mapping, got {doc!r}")
    for k in doc:
        if k not in ("default", "studies", "runs"):
            raise BaselineError(f"tolerances.{k}: unknown key (expected default, studies, runs)")
    default = _need(doc, "default", dict, "tolerances.")
    for k in keys:
        if k not in default:
            raise BaselineError(f"tolerances.default.{k}: missing (every metric needs one)")
    tol = {k: Tolerance(**_parse_tol(v, f"tolerances.default.{k}", False))
           for k, v in default.items()}  # fmt: skip
    return Tolerances(tol, _parse_overrides(doc.get("studies", {}), "tolerances.studies", keys),
                      _parse_overrides(doc.get("runs", {}), "tolerances.runs", keys))  # fmt: skip


def _parse_run(rid: str, v: Any) -> Run:
    path = f"runs.{rid}."
    if not isinstance(v, dict):
        raise BaselineError(f"runs.{rid}: expected a mapping, got {v!r}")
    listings = _need(v, "listings", list, path)
    if not all(isinstance(x, list) and len(x) == 2 and all(isinstance(s, str) for s in x)
               for x in listings):  # fmt: skip
        raise BaselineError(f"{path}listings: expected a list of [study, label] pairs")
    metrics = _need(v, "metrics", dict, path)
    return Run(rid, tuple((s, lbl) for s, lbl in listings), str(v.get("controller", "")),
               _need(v, "status", str, path),
               {k: decode_float(x, f"{path}metrics.{k}") for k, x in metrics.items()})  # fmt: skip


def parse_baseline(text: str, source: str) -> Baseline:
    """A Baseline from the file's text; BaselineError (key path) if it is malformed."""
    try:
        doc = json.loads(text)
    except json.JSONDecodeError as exc:
        raise BaselineError(f"{source}: not valid JSON (line {exc.lineno}: {exc.msg})") from None
    if not isinstance(doc, dict) or doc.get("format") != FORMAT:
        raise BaselineError(f"{source}: not an ehbench baseline (format != {FORMAT!r})")
    if _need(doc, "format_version", int, "") > FORMAT_VERSION:
        raise BaselineError(f"format_version: {doc['format_version']} is newer than this "
                            f"ehbench reads ({FORMAT_VERSION})")  # fmt: skip
    keys = tuple(_need(doc, "metric_keys", list, ""))
    tols = _parse_tolerances(_need(doc, "tolerances", dict, ""), keys)
    runs = tuple(_parse_run(rid, v) for rid, v in _need(doc, "runs", dict, "").items())
    for r in runs:
        extra = [k for k in r.metrics if k not in keys]
        if extra:
            raise BaselineError(f"runs.{r.run_id}.metrics.{extra[0]}: not in metric_keys")
    return Baseline(str(doc.get("spec_name", "")), keys, tols, runs, dict(doc.get("source", {})))


def load_baseline(path: Path) -> Baseline:
    """Read a baseline file; BaselineError starting with the path if missing or malformed."""
    if not path.is_file():
        raise BaselineError(f"{path}: no such baseline file (make one with `ehbench baseline "
                            f"update RESULTS --baseline {path}`)")  # fmt: skip
    try:
        return parse_baseline(path.read_text(), str(path))
    except BaselineError as exc:
        msg = str(exc)
        raise BaselineError(msg if msg.startswith(str(path)) else f"{path}: {msg}") from None


# --- update -----------------------------------------------------------------------------


def updated(old: Baseline | None, runs: Sequence[Run], spec_name: str,
            metric_keys: Sequence[str], source: Mapping[str, Any]) -> Baseline:  # fmt: skip
    """The new baseline: these runs, the old file's tolerances (defaults for new metrics)."""
    base = default_tolerances(metric_keys)
    if old is None:
        return Baseline(spec_name, tuple(metric_keys), base, tuple(runs), dict(source))
    default = {k: old.tolerances.default.get(k, base.default[k]) for k in metric_keys}
    tols = Tolerances(default, old.tolerances.studies, old.tolerances.runs)
    return Baseline(spec_name, tuple(metric_keys), tols, tuple(runs), dict(source))


def describe_update(old: Baseline | None, new: Baseline) -> list[str]:
    """What an update changes: runs added, removed or rehashed, statuses and metrics moved
    (any change at all, with whether it was outside the old tolerance)."""
    if old is None:
        return [f"new baseline: {len(new.runs)} runs, {len(new.metric_keys)} metrics each"]
    cmp = compare(old, new.runs)
    out = []
    for r in cmp.rows:
        if r.metric == RUN:
            out.append(f"{_verb(r)} {r.run_id} {r.label}")
        elif r.metric == STATUS and r.baseline != r.new:
            out.append(f"status {r.run_id} {r.label}: {r.baseline} -> {r.new}")
        elif r.metric not in (STATUS, RUN) and not _same(r.baseline, r.new):
            where = " (outside tolerance)" if r.failed else " (within tolerance)"
            out.append(f"moved {r.run_id} {r.label} {r.metric}: {fmt_value(r.baseline)} -> "
                       f"{fmt_value(r.new)}{where if r.baseline is not None else ''}")  # fmt: skip
    return out or ["no change"]


def _verb(r: Row) -> str:
    return {"missing": "removed", "new": "added"}.get(str(r.new), "case changed:")


def _same(a: Any, b: Any) -> bool:
    if isinstance(a, float) and isinstance(b, float):
        return a == b or (math.isnan(a) and math.isnan(b))
    return bool(a == b)


def now() -> str:
    """The local time as ISO 8601 with offset."""
    return time.strftime("%Y-%m-%dT%H:%M:%S%z")


# --- output ---------------------------------------------------------------------------


LABEL_WIDTH = 48  #: labels longer than this are cut in the text table (not in md or json)
COLUMNS = ("run", "metric", "baseline", "new", "difference", "rel. difference", "band", "note")


def fmt_value(v: Any, digits: int = 10) -> str:
    """A cell: floats to ``digits`` significant digits, NaN as 'NaN', None as '-'."""
    if v is None:
        return "-"
    if isinstance(v, float):
        return "NaN" if math.isnan(v) else f"{v:.{digits}g}"
    return str(v)


def _cells(r: Row, width: int = 0) -> list[str]:
    label = r.label if not width or len(r.label) <= width else r.label[: width - 3] + "..."
    return [f"{r.run_id} {label}", r.metric, fmt_value(r.baseline), fmt_value(r.new),
            fmt_value(r.diff, 3), fmt_value(r.rel_diff, 3), fmt_value(r.band, 3),
            ("FAIL" + (f": {r.note}" if r.note else "")) if r.failed else r.note]  # fmt: skip


def summary_lines(cmp: Comparison, results: str, baseline: str) -> list[str]:
    """Verdict, matching used, counts."""
    c = cmp.counts()
    n = c["failures"]
    verdict = "PASS" if cmp.passed else f"FAIL: {n} regression{'s' if n != 1 else ''}"
    return [
        f"regress {results} against {baseline}: {verdict}",
        f"matching: {c['by_run_id']} runs by {BY_ID}, {c['by_label']} by {BY_LABEL} "
        f"(case changed), {c['missing']} missing from the new results, {c['new']} new "
        f"(not in the baseline, not a failure)",
        f"metrics: {c['metrics_compared']} compared, {c['metrics_failed']} outside tolerance; "
        f"{c['status_changed']} status changes",
    ]


def format_text(cmp: Comparison, results: str, baseline: str, show_all: bool = False) -> str:
    """Plain fixed-width text: the summary and the table."""
    rows = [list(COLUMNS), *(_cells(r, LABEL_WIDTH) for r in cmp.shown(show_all))]
    width = [max(len(row[j]) for row in rows) for j in range(len(COLUMNS))]
    lines = summary_lines(cmp, results, baseline)
    if len(rows) > 1:
        lines.append("")
        lines += ["  ".join(c.ljust(w) for c, w in zip(row, width, strict=True)).rstrip()
                  for row in rows]  # fmt: skip
    return "\n".join(lines) + "\n"


def format_md(cmp: Comparison, results: str, baseline: str, show_all: bool = False) -> str:
    """Markdown: the summary as a list and the table."""
    head = summary_lines(cmp, results, baseline)
    lines = [f"## {head[0]}", "", *(f"- {x}" for x in head[1:])]
    shown = cmp.shown(show_all)
    if shown:
        lines += ["", "| " + " | ".join(COLUMNS) + " |", "|---|---|" + "---:|" * 5 + "---|"]
        for r in shown:
            lines.append("| " + " | ".join(c.replace("|", "\\|") for c in _cells(r)) + " |")
    return "\n".join(lines) + "\n"


def _json_cell(v: Any) -> Any:
    return encode_float(v) if isinstance(v, float) else v


def format_json(cmp: Comparison, results: str, baseline: str, show_all: bool = False) -> str:
    """JSON: passed, counts, and the rows (non-finite numbers as "NaN" / "Infinity")."""
    rows = [{k: _json_cell(getattr(r, k)) for k in Row.__dataclass_fields__}
            for r in cmp.shown(show_all)]  # fmt: skip
    doc = {"results": results, "baseline": baseline, "passed": cmp.passed,
           "counts": cmp.counts(), "rows": rows}  # fmt: skip
    return json.dumps(doc, indent=2, allow_nan=False) + "\n"


FORMATS = {"text": format_text, "md": format_md, "json": format_json}


# --- reading results (the only store access) --------------------------------------------


def read_runs(results: Path) -> tuple[tuple[Run, ...], dict[str, Any]]:
    """(unique runs, provenance) of a results file; ``store.ResultsError`` if unreadable."""
    from ehbench import store

    prov = store.provenance(results)
    return runs_from_records(store.read_table(results)), prov


def source_of(results: Path, prov: Mapping[str, Any]) -> dict[str, Any]:
    """Where a baseline came from: the results file and its provenance in brief."""
    return {"results": str(results), "updated": now(),
            **{k: prov.get(k) for k in ("spec_sha256", "git_commit", "git_dirty",
                                        "ehbench_version", "host", "finished")}}  # fmt: skip


def regress_files(results: Path, baseline: Path) -> tuple[Comparison, tuple[Run, ...],
                                                           dict[str, Any]]:  # fmt: skip
    """Compare a results file with a baseline file: (comparison, the new runs, provenance)."""
    base = load_baseline(baseline)
    runs, prov = read_runs(results)
    return compare(base, runs), runs, prov


def update_file(results: Path, baseline: Path) -> list[str]:
    """Write the baseline from a results file (tolerances kept); the lines of what changed."""
    old = load_baseline(baseline) if baseline.exists() else None
    runs, prov = read_runs(results)
    keys = list(prov.get("metric_keys") or (runs[0].metrics if runs else ALL_METRIC_KEYS))
    new = updated(old, runs, str(prov.get("spec_name", "")), keys, source_of(results, prov))
    lines = describe_update(old, new)
    write_baseline(baseline, new)
    return lines
