"""Regression of a study's metrics against a committed baseline, with per-metric tolerances
(``docs/regression.md``).

The parts, each importable from here: :mod:`~ehbench.analysis.baseline` (the baseline's
data and its file), :mod:`~ehbench.analysis.comparison` (matching and comparing, pure),
:mod:`~ehbench.analysis.regress_format` (text, Markdown, JSON). This module adds what an
update changes and the reading of results files (the only store access).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from ehbench.analysis.baseline import (
    DEFAULT_ABS,
    DEFAULT_REL,
    FORMAT,
    FORMAT_VERSION,
    WILDCARD,
    Baseline,
    BaselineError,
    Run,
    Tolerance,
    Tolerances,
    baseline_to_json,
    default_tolerances,
    load_baseline,
    parse_baseline,
    runs_from_records,
    updated,
    write_baseline,
)
from ehbench.analysis.comparison import (
    BY_ID,
    BY_LABEL,
    RUN,
    STATUS,
    Comparison,
    Pair,
    Row,
    Verdict,
    compare,
    compare_values,
    match,
    tolerance_for,
)
from ehbench.analysis.regress_format import (
    COLUMNS,
    FORMATS,
    LABEL_WIDTH,
    fmt_value,
    format_json,
    format_md,
    format_text,
    summary_lines,
)
from ehbench.core.clock import now_iso
from ehbench.sim.metrics import ALL_METRIC_KEYS

__all__ = [
    "BY_ID",
    "BY_LABEL",
    "COLUMNS",
    "DEFAULT_ABS",
    "DEFAULT_REL",
    "FORMAT",
    "FORMATS",
    "FORMAT_VERSION",
    "LABEL_WIDTH",
    "RUN",
    "STATUS",
    "WILDCARD",
    "Baseline",
    "BaselineError",
    "Comparison",
    "Pair",
    "Row",
    "Run",
    "Tolerance",
    "Tolerances",
    "Verdict",
    "baseline_to_json",
    "check_same_spec",
    "compare",
    "compare_values",
    "default_tolerances",
    "describe_update",
    "fmt_value",
    "format_json",
    "format_md",
    "format_text",
    "load_baseline",
    "match",
    "parse_baseline",
    "read_runs",
    "regress_files",
    "runs_from_records",
    "source_of",
    "summary_lines",
    "tolerance_for",
    "update_file",
    "updated",
    "write_baseline",
]


# --- update -----------------------------------------------------------------------------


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


# --- reading results (the only store access) --------------------------------------------


def read_runs(results: Path) -> tuple[tuple[Run, ...], dict[str, Any]]:
    """(unique runs, provenance) of a results file; ``store.ResultsError`` if unreadable."""
    from ehbench import store

    prov = store.provenance(results)
    return runs_from_records(store.read_table(results)), prov


def source_of(results: Path, prov: Mapping[str, Any]) -> dict[str, Any]:
    """Where a baseline came from: the results file and its provenance in brief."""
    return {"results": str(results), "updated": now_iso(),
            **{k: prov.get(k) for k in ("spec_sha256", "git_commit", "git_dirty",
                                        "ehbench_version", "host", "finished")}}  # fmt: skip


def check_same_spec(base: Baseline, baseline: Path, results: Path, prov: Mapping[str, Any]) -> None:
    """BaselineError if the baseline was made from another spec than the results file (a
    baseline without a spec name, written by hand, is not checked)."""
    spec = str(prov.get("spec_name", ""))
    if base.spec_name and spec != base.spec_name:
        raise BaselineError(
            f"baseline {baseline} is of spec {base.spec_name!r}, the results {results} of "
            f"spec {spec!r}"
        )


def regress_files(results: Path, baseline: Path) -> tuple[Comparison, tuple[Run, ...],
                                                           dict[str, Any]]:  # fmt: skip
    """Compare a results file with a baseline file: (comparison, the new runs, provenance);
    BaselineError if they are of different specs (:func:`check_same_spec`)."""
    base = load_baseline(baseline)
    runs, prov = read_runs(results)
    check_same_spec(base, baseline, results, prov)
    return compare(base, runs), runs, prov


def update_file(results: Path, baseline: Path) -> list[str]:
    """Write the baseline from a results file (tolerances kept); the lines of what changed.
    BaselineError if the existing baseline is of another spec (it is not replaced)."""
    old = load_baseline(baseline) if baseline.exists() else None
    runs, prov = read_runs(results)
    if old is not None:
        check_same_spec(old, baseline, results, prov)
    keys = list(prov.get("metric_keys") or (runs[0].metrics if runs else ALL_METRIC_KEYS))
    new = updated(old, runs, str(prov.get("spec_name", "")), keys, source_of(results, prov))
    lines = describe_update(old, new)
    write_baseline(baseline, new)
    return lines
