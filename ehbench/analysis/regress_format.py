"""The regression's output: the summary and the table as plain text, Markdown or JSON."""

from __future__ import annotations

import json
from typing import Any

from ehbench.analysis.comparison import BY_ID, BY_LABEL, Comparison, Row
from ehbench.core.codec import encode_float, format_float

LABEL_WIDTH = 48  #: labels longer than this are cut in the text table (not in md or json)
COLUMNS = ("run", "metric", "baseline", "new", "difference", "rel. difference", "band", "note")


def fmt_value(v: Any, digits: int = 10) -> str:
    """A cell: floats to ``digits`` significant digits, NaN as 'NaN', None as '-'."""
    if v is None:
        return "-"
    if isinstance(v, float):
        return format_float(v, digits)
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
