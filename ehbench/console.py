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
    # piped or captured output: wide enough that tables do not wrap
    return con if con.is_terminal else Console(stderr=stderr, highlight=False, width=200)


def _short(value: Any) -> str:
    if isinstance(value, float):
        return f"{value:.6g}"
    return str(value)


def print_cases(spec: Spec, cases: Sequence[StudyCase]) -> None:
    """``ehbench validate``: the number of cases and a table of them."""
    from rich.table import Table

    from ehbench.study.groups import unique_cases

    studies = list(dict.fromkeys(c.study for c in cases))
    n_unique = len(unique_cases(list(cases)))
    con = _console()
    con.print(
        f"{spec.name}: {len(cases)} cases in {len(studies)} "
        f"{'study' if len(studies) == 1 else 'studies'}, {n_unique} unique runs"
    )
    table = Table(show_lines=False)
    for col in ("#", "study", "label", "run id", "controller", "varied (SI)"):
        table.add_column(col, overflow="fold", no_wrap=col in ("#", "run id"))
    for j, c in enumerate(cases):
        varied = ", ".join(f"{k}={_short(v)}" for k, v in c.params)
        table.add_row(str(j), c.study, c.label, c.run_id, c.controller, varied)
    con.print(table)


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
        con.print(f"recovered {s.n_recovered} runs from an interrupted run")
    if s.n_dropped:
        con.print(f"dropped {s.n_dropped} runs no longer in the spec")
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
    from rich.table import Table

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
    holder = store.lock_holder(path)
    if holder:
        con.print(f"[yellow]a run is in progress ({holder}); this is its last commit[/]")
    if pending and not holder:
        con.print(
            f"[yellow]{pending} finished runs wait in {path.name}.journal "
            f"(an interrupted run); `ehbench run` again commits them[/]"
        )
    table = Table(title="studies")
    for col in ("study", "cases", "ok", "unstable", "error", "not ok verdicts", "controllers"):
        table.add_column(col)
    for name in store.studies(path):
        rs = [r for r in records if r.study == name]
        k = store.status_counts(rs)
        ctl = ", ".join(dict.fromkeys(r.controller for r in rs))
        bad = {v: n for v, n in store.verdict_counts(rs).items() if n and v != "ok"}
        table.add_row(name, str(len(rs)), str(k["ok"]), str(k["unstable"]), str(k["error"]),
                      store.format_counts(bad) or "-", ctl)  # fmt: skip
    con.print(table)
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


def print_metrics(path: Path, fmt: str, study: str | None) -> None:
    """``ehbench metrics``: json, csv, md, or a terminal table of the headline metrics."""
    records = store.read_table(path, study)
    if fmt == "json":
        sys.stdout.write(store.metrics_json(records) + "\n")
    elif fmt == "csv":
        sys.stdout.write(store.metrics_csv(records))
    elif fmt == "md":
        sys.stdout.write(store.metrics_md(records) + "\n")
    else:
        _metrics_table(records)


def _metrics_table(records: Sequence[store.RunRecord]) -> None:
    from rich.table import Table

    headline = list(HEADLINE)  # the keys, in order
    table = Table()
    for col in ("study", "case", "status", "verdict", *headline):
        table.add_column(col, justify="right" if col in headline else "left")
    for r in records:
        vals = [f"{r.metrics[k]:.4g}" if math.isfinite(r.metrics[k]) else "-" for k in headline]
        table.add_row(r.study, r.label, r.status, r.verdict, *vals)
    _console().print(table)
