"""The metrics of a results file as text: JSON, CSV and Markdown."""

from __future__ import annotations

import csv
import io
import json
import math
from collections.abc import Sequence
from typing import Any

from ehbench.sim.metrics import ALL_METRIC_KEYS
from ehbench.store.records import RunRecord


def _fmt(v: Any) -> str:
    if isinstance(v, float):
        return "" if not math.isfinite(v) else f"{v:.6g}"
    return json.dumps(v) if isinstance(v, (dict, list)) else str(v)


def metrics_json(records: Sequence[RunRecord]) -> str:
    """The records as a JSON list (NaN as null)."""
    return json.dumps([r.to_json() for r in records], indent=2)


def metrics_csv(records: Sequence[RunRecord]) -> str:
    """One row per listed case: study, label, run_id, controller, status, verdict, params,
    metrics."""
    pkeys = list(dict.fromkeys(k for r in records for k in r.params))
    mkeys = list(records[0].metrics) if records else list(ALL_METRIC_KEYS)
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(["study", "label", "run_id", "controller", "status", "verdict", *pkeys, *mkeys])
    for r in records:
        w.writerow(
            [
                r.study,
                r.label,
                r.run_id,
                r.controller,
                r.status,
                r.verdict,
                *[_fmt(r.params.get(k, "")) for k in pkeys],
                *[repr(r.metrics[k]) if math.isfinite(r.metrics[k]) else "" for k in mkeys],
            ]
        )
    return buf.getvalue()


def metrics_md(records: Sequence[RunRecord], keys: Sequence[str] | None = None) -> str:
    """A Markdown table per study: label, status, verdict and the metrics (``keys`` or all)."""
    keys = list(keys or (records[0].metrics if records else ALL_METRIC_KEYS))
    out = []
    for name in dict.fromkeys(r.study for r in records):
        out += [
            f"### {name}",
            "",
            "| case | status | verdict | " + " | ".join(keys) + " |",
            "|---|---|---|" + "---:|" * len(keys),
        ]
        for r in (r for r in records if r.study == name):
            label = r.label.replace("|", "\\|")
            cells = [label, r.status, r.verdict, *[_fmt(r.metrics[k]) for k in keys]]
            out.append("| " + " | ".join(cells) + " |")
        out.append("")
    return "\n".join(out)
