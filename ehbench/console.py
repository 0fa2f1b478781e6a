"""Terminal output of the command line (rich): the progress bar of a run, the table of a
spec's cases (``validate``), the end-of-run summary (``run``), what a results file holds
(``show``) and its metrics (``metrics``).
"""

from __future__ import annotations

import math
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

from ehbench import store
from ehbench.sim.metrics import HEADLINE
from ehbench.store import RunResult
from ehbench.study.options import RunSummary, no_counts

if TYPE_CHECKING:  # show and metrics do not import the spec side (pint, yaml)
    from ehbench.study.groups import StudyCase
    from ehbench.study.spec import Spec


# --- progress on the terminal -------------------------------------------------------------


class RichProgress:
    """A rich progress bar on stderr: done/total, elapsed, ETA, ok/unstable/error counts."""

    def __init__(self) -> None:
        self._bar: Any = None
        self._task: Any = None
        self._counts = no_counts()

    def _text(self) -> str:
        c = self._counts
        return (
            f"[green]ok {c['ok']}[/] [yellow]unstable {c['unstable']}[/] [red]error {c['error']}[/]"
        )

    def start(self, name: str, total: int, skipped: int, n_jobs: int) -> None:
        from rich.console import Console
        from rich.progress import (
            BarColumn,
            MofNCompleteColumn,
            Progress,
            TextColumn,
            TimeElapsedColumn,
            TimeRemainingColumn,
        )

        self._bar = Progress(
            TextColumn("[bold]{task.description}"),
            BarColumn(),
            MofNCompleteColumn(),
            TimeElapsedColumn(),
            TextColumn("eta"),
            TimeRemainingColumn(),
            TextColumn("{task.fields[counts]}"),
            console=Console(stderr=True),
        )
        self._bar.start()
        self._task = self._bar.add_task(
            f"{name} (-j {n_jobs})", total=total, completed=skipped, counts=self._text()
        )

    def advance(self, results: Sequence[RunResult]) -> None:
        for r in results:
            self._counts[store.status_class(r.status)] += 1
        self._bar.update(self._task, advance=len(results), counts=self._text())

    def stop(self) -> None:
        if self._bar is not None:
            self._bar.stop()


# --- terminal output (rich) --------------------------------------------------------------


def _console(stderr: bool = False) -> Any:
    from rich.console import Console

    con = Console(stderr=stderr, highlight=False)
    # piped or captured output: long lines stay whole (tables are tab-separated there)
    return con if con.is_terminal else Console(stderr=stderr, highlight=False, soft_wrap=True)


def plural(n: int, word: str, many: str = "") -> str:
    """``1 case``, ``2 cases`` (``many``: an irregular plural)."""
    return f"{n} {word if n == 1 else many or word + 's'}"


def num(value: float, digits: int = 4) -> str:
    """A number in ``digits`` significant digits; ``-`` if not finite; never ``-0``."""
    if not math.isfinite(value):
        return "-"
    text = f"{value:.{digits}g}"
    return "0" if float(text) == 0 else text


def header(key: str) -> str:
    """A metric key as a table header that wraps at its words: ``peak current mA``."""
    return key.replace("_", " ")


def print_rows(columns: Sequence[str], rows: Sequence[Sequence[str]], title: str = "",
               right: Sequence[str] = ()) -> None:  # fmt: skip
    """A table: rich (fitting the terminal; a cell wraps at its spaces, never inside a word
    of up to 20 characters; ``right``: number columns, as narrow as their widest word) on a
    terminal, else plain
    tab-separated lines (a header line, then a line per row) for other programs."""
    con = _console()
    if not con.is_terminal:
        if title:
            sys.stdout.write(f"{title}\n")
        for cells in (columns, *rows):
            sys.stdout.write("\t".join(c.replace("\t", " ") for c in cells) + "\n")
        return
    from rich.box import SIMPLE_HEAD
    from rich.table import Table

    table = Table(title=title or None, box=SIMPLE_HEAD, pad_edge=False)
    for k, col in enumerate(columns):
        words = [w for text in (col, *(r[k] for r in rows)) for w in text.split()]
        least = min(20, max(map(len, words), default=1))
        if col in right:  # numbers: as wide as the widest word, the header wraps
            table.add_column(col, justify="right", width=max(least, *(len(r[k]) for r in rows)))
        else:
            table.add_column(col, overflow="fold", min_width=least)
    for cells in rows:
        table.add_row(*cells)
    con.print(table)


def _short(value: Any) -> str:
    return num(value, 6) if isinstance(value, float) else str(value)


def print_cases(spec: Spec, cases: Sequence[StudyCase]) -> None:
    """``ehbench validate``: the number of cases and a table of them."""
    from ehbench.study.groups import unique_cases

    studies = list(dict.fromkeys(c.study for c in cases))
    n_unique = len(unique_cases(list(cases)))
    _console().print(
        f"{spec.name}: {plural(len(cases), 'case')} in "
        f"{plural(len(studies), 'study', 'studies')}, {plural(n_unique, 'unique run')}"
    )
    rows = [[str(j), c.study, c.label, c.run_id, c.controller,
             ", ".join(f"{k}={_short(v)}" for k, v in c.params)]
            for j, c in enumerate(cases)]  # fmt: skip
    print_rows(("#", "study", "label", "run id", "controller", "varied (SI)"), rows)


def print_summary(s: RunSummary) -> None:
    """The end-of-run summary: counts, what was skipped or recovered, errors, times."""
    con = _console(stderr=True)
    c = s.counts
    head = "interrupted" if s.interrupted else "stopped at the first error" if s.stopped else "done"
    con.print(
        f"{head}: {s.out}  ran {s.n_run} (ok {c['ok']}, unstable {c['unstable']}, "
        f"error {c['error']}), skipped {s.n_skipped} up to date, "
        f"{s.n_stored}/{s.n_unique} runs stored, -j {s.n_jobs}"
    )
    if s.n_run:
        con.print(f"verdicts: {store.format_counts(s.verdicts)}")
    if s.n_recovered:
        con.print(f"recovered {plural(s.n_recovered, 'run')} from an interrupted run")
    for note in s.store_notes:
        con.print(note)
    for rid, label, msg in s.errors[:20]:
        con.print(f"[red]error[/] {rid} {label}: {msg}")
    if len(s.errors) > 20:
        con.print(f"... and {len(s.errors) - 20} more errors (ehbench metrics {s.out})")
    if s.n_run:
        con.print(
            f"wall {s.wall_s:.2f} s, kernels {s.kernel_s:.2f} s, compression "
            f"{s.pack_s:.2f} s, writing {s.parent_s + s.commit_s:.2f} s"
        )


def print_show(path: Path) -> None:
    """``ehbench show``: what is in a results file, its provenance, counts by status and by
    verdict."""
    pending = store.pending_runs(path)
    if not path.exists() and store.Journal.path_for(path).exists():
        _console().print(
            f"{path}: no committed results yet; {pending} finished runs wait in "
            f"{path.name}.journal (an interrupted run); `ehbench run` again commits them"
        )
        return
    prov = store.provenance(path)
    records = store.read_table(path)
    counts = store.status_counts(records)
    con = _console()
    size = path.stat().st_size
    n_runs = len({r.run_id for r in records})
    per_run = f", {size / n_runs / 1e3:.1f} kB per run" if n_runs else ""
    con.print(
        f"[bold]{path}[/]  {store.FORMAT} v{prov['format_version']}, {size / 1e6:.2f} MB{per_run}"
    )
    con.print(
        f"spec {prov['spec_name']!r} (sha256 {prov['spec_sha256'][:12]}), overrides "
        f"{prov['spec_overrides'] or 'none'}"
    )
    con.print(
        f"runs: {n_runs} of {prov['n_unique']} stored ({len(records)} of "
        f"{prov['n_listed']} listed cases); ok {counts['ok']}, unstable "
        f"{counts['unstable']}, error {counts['error']}"
    )
    con.print(f"verdicts: {store.format_counts(store.verdict_counts(records))}")
    stale = store.stale_runs(path)
    if stale:
        con.print(f"stale: {plural(len(stale), 'run')} no longer in the spec, kept (ehbench run "
                  "--prune drops them; the report and regress ignore them)")  # fmt: skip
    holder = store.lock_holder(path)
    if holder:
        con.print(f"[yellow]a run is in progress ({holder}); this is its last commit[/]")
    if pending and not holder:
        con.print(
            f"[yellow]{pending} finished runs wait in {path.name}.journal "
            f"(an interrupted run); `ehbench run` again commits them[/]"
        )
    rows = []
    for name in store.studies(path):
        rs = [r for r in records if r.study == name]
        k = store.status_counts(rs)
        ctl = ", ".join(dict.fromkeys(r.controller for r in rs))
        bad = {v: n for v, n in store.verdict_counts(rs).items() if n and v != "ok"}
        rows.append([name, str(len(rs)), str(k["ok"]), str(k["unstable"]), str(k["error"]),
                     store.format_counts(bad) or "-", ctl])  # fmt: skip
    cols = ("study", "cases", "ok", "unstable", "error", "not ok verdicts", "controllers")
    print_rows(cols, rows, "studies", right=cols[1:5])
    con.print(
        f"ehbench {prov['ehbench_version']}, git {prov['git_commit'][:12] or '?'}"
        f"{' (dirty)' if prov.get('git_dirty') else ''}, host {prov['host']}, "
        f"{prov['started']} -> {prov['finished'] or 'running'}"
    )
    con.print("packages: " + ", ".join(f"{k} {v}" for k, v in prov["packages"].items()))
    con.print(
        f"sessions: {len(prov['sessions'])} ("
        + ", ".join(f"{x['started']} {x.get('state', '')}" for x in prov["sessions"][-3:])
        + ")"
    )


def print_metrics(path: Path, fmt: str, studies: Sequence[str] = ()) -> None:
    """``ehbench metrics``: json, csv (:func:`frame_csv`), md, or a table of the headline
    metrics (tab-separated when stdout is not a terminal); ``studies``: only these."""
    records = [r for s in studies for r in store.read_table(path, s)] if studies else (
        store.read_table(path))  # fmt: skip
    if fmt == "json":
        sys.stdout.write(store.metrics_json(records) + "\n")
    elif fmt == "csv":
        sys.stdout.write(frame_csv(path, records))
    elif fmt == "md":
        sys.stdout.write(store.metrics_md(records) + "\n")
    else:
        headline = list(HEADLINE)  # the keys, in order
        rows = [[r.study, r.label, r.status, r.verdict, *(num(r.metrics[k]) for k in headline)]
                for r in records]  # fmt: skip
        heads = [header(k) for k in headline]
        print_rows(("study", "case", "status", "verdict", *heads), rows, right=heads)


FIRST = ("study", "label", "run_id", "controller", "status", "verdict")


def _cell(v: Any) -> str:
    import json

    if isinstance(v, float):
        return repr(v) if math.isfinite(v) else ""
    return json.dumps(v) if isinstance(v, (dict, list)) else "" if v is None else str(v)


def frame_csv(path: Path, records: Sequence[store.RunRecord]) -> str:
    """The columns of :func:`ehbench.store.to_frame` as CSV (``study, label, run_id`` first,
    as ``metrics --csv`` always had them): every parameter of every run by dotted key with its
    unit in the name (``controller.k_o_1_per_s``), then the metrics; floats in full precision,
    blank for NaN."""
    import csv
    import io

    from ehbench.store.frame import case_columns

    rows: list[dict[str, Any]] = []
    cases: dict[str, dict[str, Any]] = {}
    with store.opened(path) as f:
        for r in records:
            if r.run_id not in cases:
                cases[r.run_id] = case_columns(store.read_case(f, r.run_id))
            rows.append({**{k: getattr(r, k) for k in FIRST}, **cases[r.run_id], **r.metrics})
    columns = list(dict.fromkeys(k for row in rows for k in row)) or list(FIRST)
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(columns)
    w.writerows([_cell(row.get(c)) for c in columns] for row in rows)
    return buf.getvalue()
