"""Comparing a study's runs with a baseline (pure): pairing, tolerances, rows, verdict.

A metric fails when ``|new - baseline| > band`` with ``band = max(abs, rel |baseline|)``;
NaN against NaN passes, NaN against a number fails. A status change between classes
(ok, unstable, error) fails; a run of the baseline missing from the new results fails; a new
run without a baseline is listed and does not fail.

Runs are matched by run id (the content hash of the case); a baseline run whose id is not in
the new results is then matched by its (study, label) listings, which survives a change
that rehashes every case (a rig preset edit): such a pair is compared and flagged
``case changed``.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, replace

from ehbench.analysis.baseline import WILDCARD, Baseline, Run, Tolerance, Tolerances
from ehbench.core.codec import format_float
from ehbench.store import status_class

STATUS = "status"  #: the metric column of a status row
RUN = "run"  #: the metric column of a missing or new run
BY_ID, BY_LABEL = "run id", "(study, label)"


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
    return "a number" if math.isfinite(v) else format_float(v)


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
