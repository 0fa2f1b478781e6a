"""``ehbench diff A.h5 B.h5``: the metric changes between two results files (like
``dvc metrics diff``).

Runs are paired by :func:`ehbench.analysis.comparison.match` (run id, else (study, label)),
A as the old side; each metric of a pair gives a row with ``B - A`` and ``(B - A) / |A|``
(:func:`ehbench.analysis.comparison.compare_values`). Only the changed metrics are shown
unless ``--all``; runs in one file only and status changes are always shown. Exit 0: a diff
is a report, not a check (``ehbench regress`` is the check).
"""

from __future__ import annotations

import csv
import io
import json
import math
from collections.abc import Sequence
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Annotated, Any

import typer

from ehbench.cli._app import CsvOpt, JsonOpt, MdOpt, ResultsArg, StudyOpt, app, one_format

COLUMNS = ("study", "label", "run_id", "metric", "a", "b", "diff", "rel_diff", "note")


@dataclass(frozen=True)
class DiffRow:
    """One metric (or ``status``, or ``run`` for a run in one file only) of a pair of runs;
    ``diff = b - a`` [the metric's unit], ``rel_diff = diff / |a|`` [-]."""

    study: str
    label: str
    run_id: str
    metric: str
    a: float | str | None
    b: float | str | None
    diff: float | None = None
    rel_diff: float | None = None
    note: str = ""
    changed: bool = True


def diff_rows(a: Sequence[Any], b: Sequence[Any]) -> list[DiffRow]:
    """Every row of the diff of two sets of :class:`ehbench.analysis.baseline.Run`."""
    from ehbench.analysis.baseline import Tolerance
    from ehbench.analysis.comparison import BY_LABEL, compare_values, match

    exact = Tolerance(0.0, 0.0)
    rows: list[DiffRow] = []
    for p in match(a, b):
        run = p.new if p.new is not None else p.base
        study = (p.listings or run.listings or (("", ""),))[0][0]
        head = (study, p.label, run.run_id)
        if p.base is None or p.new is None:
            where = "B only" if p.base is None else "A only"
            rows.append(DiffRow(*head, "run", p.base and "present", p.new and "present",
                                note=f"run in {where}"))  # fmt: skip
            continue
        if p.matched_by == BY_LABEL:
            rows.append(DiffRow(*head, "run", p.base.run_id, p.new.run_id,
                                note="case changed, matched by (study, label)"))  # fmt: skip
        if p.base.status != p.new.status:
            rows.append(DiffRow(*head, "status", p.base.status, p.new.status))
        for key in dict.fromkeys([*p.base.metrics, *p.new.metrics]):
            va, vb = p.base.metrics.get(key, math.nan), p.new.metrics.get(key, math.nan)
            changed, d, rel, note = compare_values(va, vb, exact)
            rows.append(DiffRow(*head, key, va, vb, d, rel, note, changed))
    return rows


def _cell(v: Any) -> str:
    if v is None:
        return ""
    if isinstance(v, float):
        if not math.isfinite(v):
            return "" if math.isnan(v) else ("inf" if v > 0 else "-inf")
        text = f"{v:.6g}"
        return "0" if float(text) == 0 else text  # never "-0"
    return str(v)


def _pct(v: float | None) -> str:
    if v is None or not math.isfinite(v):
        return _cell(v)
    text = f"{100 * v:+.3g} %"
    return "0 %" if float(text[:-2]) == 0 else text


def _text_rows(rows: Sequence[DiffRow]) -> list[list[str]]:
    return [[r.study, r.label, r.metric, _cell(r.a), _cell(r.b), _cell(r.diff), _pct(r.rel_diff),
             r.note] for r in rows]  # fmt: skip


TEXT_HEADER = ("study", "label", "metric", "A", "B", "B - A", "rel", "note")


def format_rows(rows: Sequence[DiffRow], fmt: str) -> str:
    """The rows as ``json``, ``csv`` (every column, full precision) or ``md``."""
    if fmt == "json":
        return json.dumps([{k: (None if isinstance(v, float) and not math.isfinite(v) else v)
                            for k, v in asdict(r).items() if k != "changed"}
                           for r in rows], indent=2) + "\n"  # fmt: skip
    if fmt == "csv":
        buf = io.StringIO()
        w = csv.writer(buf, lineterminator="\n")
        w.writerow(COLUMNS)
        for r in rows:
            w.writerow([repr(v) if isinstance(v, float) else ("" if v is None else v)
                        for v in (getattr(r, c) for c in COLUMNS)])  # fmt: skip
        return buf.getvalue()
    lines = ["| " + " | ".join(TEXT_HEADER) + " |", "|---|---|---|---:|---:|---:|---:|---|"]
    for cells in _text_rows(rows):
        lines.append("| " + " | ".join(c.replace("|", "\\|") for c in cells) + " |")
    return "\n".join(lines) + "\n"


@app.command()
def diff(
    a: Annotated[Path, typer.Argument(metavar="A", help="Results file (HDF5): the old side.")],
    b: ResultsArg,
    study: StudyOpt = None,
    show_all: Annotated[bool, typer.Option("--all", help="Unchanged metrics too.")] = False,
    as_md: MdOpt = False,
    as_json: JsonOpt = False,
    as_csv: CsvOpt = False,
) -> None:
    """Metric changes between two results files: runs matched by run id, else by (study,
    label); B - A and (B - A)/|A| per metric; exit 0."""
    from ehbench import store
    from ehbench.analysis.baseline import runs_from_records
    from ehbench.console import print_rows

    fmt = one_format(md=as_md, json=as_json, csv=as_csv)

    def runs(path: Path) -> Any:
        records = [r for s in study for r in store.read_table(path, s)] if study else (
            store.read_table(path))  # fmt: skip
        return runs_from_records(records)

    rows = [r for r in diff_rows(runs(a), runs(b)) if show_all or r.changed]
    if fmt is not None:
        typer.echo(format_rows(rows, fmt), nl=False)
        return
    if not rows:
        typer.echo(f"{a} -> {b}: no metric changed")
        return
    print_rows(TEXT_HEADER, _text_rows(rows), f"{a} -> {b}")
