"""Running a study: what is done and what to run, scheduling on the cores, progress, resume,
Ctrl-C, and the commits to the store.

:func:`run_study` expands the spec, takes the output's lock, reuses the runs already in the
file (by run id, a content hash: a changed case has a new id and runs again; ``error`` runs
are retried), commits the journal of an interrupted run, and runs the rest in chunks of
cases: in this process (``-j 1``), on loky worker processes, or on a dask cluster
(``--backend dask``), results streamed back as they finish (:mod:`ehbench.study.backends`). Workers simulate, measure and compress;
only this process writes: each result goes to the journal at once (crash safety) and into
the next version of the results file, which a commit (every ``commit_every`` seconds and at
the end, also after Ctrl-C) puts in place atomically (:mod:`ehbench.store`). Seeds derive
from the run id, so results do not depend on order, on -j or on the backend. After a
completed run the sampled groups are analysed into ``/analysis`` (:mod:`ehbench.analysis.gsa`).
"""

from __future__ import annotations

import dataclasses
import hashlib
import importlib.metadata
import math
import os
import platform
import signal
import socket
import subprocess
import sys
import time
import traceback
from collections.abc import Generator, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any, Protocol

import joblib
from threadpoolctl import threadpool_limits

from ehbench import __version__, store
from ehbench.core.errors import EhbenchError
from ehbench.sim.case import Case
from ehbench.sim.evaluate import evaluate
from ehbench.sim.metrics import ALL_METRIC_KEYS
from ehbench.store import Journal, ResultsError, RunResult, TraceOptions
from ehbench.study.backends import DaskPool, loky_stream, open_pool

if TYPE_CHECKING:  # the spec side (pint, yaml) is not imported by the workers
    from ehbench.study.groups import StudyCase
    from ehbench.study.spec import Spec

#: Rough kernel cost for the auto choices [s per RK4 substep; s per reference-integrator
#: sample], measured on the two-core development machine.
COST_RK4_SUBSTEP = 0.35e-6
COST_REFERENCE_SAMPLE = 1.0e-3
AUTO_SERIAL_S = 3.0  #: -j auto runs in this process below this much estimated kernel time [s]
TASK_S = 0.5  #: a task (chunk of cases) aims at no more than this kernel time [s]
TASKS_PER_WORKER = 4  #: at least this many tasks per worker, for balance at the end
PACKAGES = ("numpy", "scipy", "numba", "h5py", "joblib", "pint", "PyYAML", "rich", "typer")


class RunError(EhbenchError, RuntimeError):
    """The run could not go on (a worker process died, ...); finished runs are committed."""

    exit_code = 1


@dataclass(frozen=True)
class RunOptions:
    """How to run: jobs (0 auto, -1 all cores), resume policy, traces, chunking, commits."""

    n_jobs: int = 0
    force: bool = False
    fail_fast: bool = False
    traces: TraceOptions = TraceOptions()
    chunk_size: int = 0  # cases per task; 0: auto
    commit_every: float = 120.0  # [s] between commits while running; the journal is kept anyway
    backend: str = "loky"  # loky | dask (ehbench.study.backends)
    scheduler: str = ""  # dask: a scheduler address; '' starts a local cluster


@dataclass(frozen=True)
class RunSummary:
    """What a run did. Times [s]: wall from the first dispatch to the end of the last commit;
    summed: kernel (evaluate, in the workers), pack (compression, in the workers), parent
    (journal, HDF5 writes and progress) and commit (tables, fsync, rename)."""

    out: Path
    n_listed: int
    n_unique: int
    n_skipped: int
    n_recovered: int
    n_run: int
    counts: dict[str, int]
    errors: tuple[tuple[str, str, str], ...]
    interrupted: bool
    stopped: bool
    n_jobs: int
    chunk_size: int
    n_stored: int
    n_dropped: int
    wall_s: float = 0.0
    kernel_s: float = 0.0
    pack_s: float = 0.0
    parent_s: float = 0.0
    commit_s: float = 0.0

    @property
    def exit_code(self) -> int:
        """130 after Ctrl-C, 1 if a case errored, else 0."""
        return 130 if self.interrupted else 1 if self.counts.get("error", 0) else 0


class Progress(Protocol):
    """What the runner reports to a progress display."""

    def start(self, name: str, total: int, skipped: int, n_jobs: int) -> None: ...

    def advance(self, results: Sequence[RunResult]) -> None: ...

    def stop(self) -> None: ...


# --- the unit of work (runs in the workers) ----------------------------------------------


def run_case(run_id: str, case: Case, traces: TraceOptions) -> RunResult:
    """Simulate, measure and pack one case; an exception becomes status ``error``."""
    t0 = time.perf_counter()
    try:
        traj, metrics = evaluate(case)
        t1 = time.perf_counter()
        packed = store.pack_trace(traj.data, traces)
    except Exception as exc:  # a case that raises is a result: recorded, the others go on
        nan = (math.nan,) * len(ALL_METRIC_KEYS)
        return RunResult(
            run_id,
            store.ERROR,
            f"{type(exc).__name__}: {exc}",
            nan,
            0,
            0,
            case.sim.Ts,
            time.perf_counter() - t0,
            traceback=traceback.format_exc(limit=-8),
        )
    metric_values = tuple(float(metrics[k]) for k in ALL_METRIC_KEYS)
    return RunResult(
        run_id,
        traj.status,
        "",
        metric_values,
        traj.data.shape[0],
        traj.n_planned,
        case.sim.Ts,
        t1 - t0,
        time.perf_counter() - t1,
        packed,
    )


def run_chunk(
    items: Sequence[tuple[str, Case]], traces: TraceOptions, in_worker: bool = False
) -> list[RunResult]:
    """Run a chunk of (run_id, case) with one BLAS/OpenMP thread, so that a run gives the
    same bits in this process, a loky worker and a dask worker; a worker ignores Ctrl-C (the
    parent stops the pool)."""
    if in_worker:
        signal.signal(signal.SIGINT, signal.SIG_IGN)
    with threadpool_limits(limits=1):
        return [run_case(rid, case, traces) for rid, case in items]


# --- scheduling ------------------------------------------------------------------------


def estimate_s(case: Case) -> float:
    """Rough kernel time of a case [s] (for the auto choices only)."""
    samples = case.sim.duration / case.sim.Ts + 1
    if case.sim.integrator == "reference":
        return samples * COST_REFERENCE_SAMPLE
    return samples * case.sim.substeps * COST_RK4_SUBSTEP


def resolve_jobs(requested: int, cases: Sequence[Case]) -> int:
    """Workers to use: N; -1 all cores (-2 all but one, ...); 0 auto (all cores unless the
    estimated kernel time is too short to pay for starting a pool)."""
    cores = joblib.cpu_count()
    if requested > 0:
        n = requested
    elif requested < 0:
        n = max(1, cores + 1 + requested)
    else:
        n = 1 if sum(map(estimate_s, cases)) < AUTO_SERIAL_S else cores
    return max(1, min(n, len(cases)))


def resolve_chunk(requested: int, cases: Sequence[Case], n_jobs: int) -> int:
    """Largest cases per task: ``--chunk`` if given, else about TASK_S of kernel time, and
    for a pool at most 1/TASKS_PER_WORKER of a worker's share."""
    if requested > 0 or not cases:
        return max(1, requested)
    per_case = max(sum(map(estimate_s, cases)) / len(cases), 1e-6)
    by_time = max(1, int(TASK_S / per_case))
    if n_jobs == 1:
        return by_time  # in process: chunks only set how often progress and commits happen
    return max(1, min(by_time, math.ceil(len(cases) / (TASKS_PER_WORKER * n_jobs))))


def chunk_sizes(n: int, largest: int, n_jobs: int, fixed: bool) -> list[int]:
    """Sizes of the tasks for n cases. A pool gets guided sizes, each about the remaining
    work over 2 n_jobs (at most ``largest``), so that the last tasks are small and no worker
    waits long for another at the end; one job, or ``--chunk``, gets equal sizes."""
    if fixed or n_jobs == 1:
        return [min(largest, n - i) for i in range(0, n, largest)]
    sizes, left = [], n
    while left:
        size = min(largest, max(1, math.ceil(left / (2 * n_jobs))), left)
        sizes.append(size)
        left -= size
    return sizes


def stream(
    chunks: Sequence[Sequence[tuple[str, Case]]], traces: TraceOptions, n_jobs: int
) -> Generator[list[RunResult], None, None]:
    """Results chunk by chunk as they finish: in process for one job, else loky workers.
    Closing the generator stops the pool (used on Ctrl-C and --fail-fast)."""
    if n_jobs == 1:
        for chunk in chunks:
            yield run_chunk(chunk, traces)
        return
    yield from loky_stream(run_chunk, [(chunk, traces, True) for chunk in chunks], n_jobs)


# --- provenance ------------------------------------------------------------------------


def _git(*args: str) -> str:
    here = Path(__file__).resolve().parent
    try:
        proc = subprocess.run(
            ["git", "-C", str(here), *args], capture_output=True, text=True, timeout=10, check=False
        )
    except (OSError, subprocess.SubprocessError):
        return ""
    return proc.stdout.strip() if proc.returncode == 0 else ""


def _version(name: str) -> str:
    try:
        return importlib.metadata.version(name)
    except importlib.metadata.PackageNotFoundError:
        return ""


def session_info(spec: Spec, options: RunOptions, n_jobs: int, chunk: int) -> dict[str, Any]:
    """Provenance of one invocation: versions, git commit, host, options, start time."""
    import h5py

    packages = {name: _version(name) for name in PACKAGES}
    packages["hdf5"] = h5py.version.hdf5_version
    return {
        "started": store.now_iso(),
        "finished": None,
        "state": "running",
        "ehbench_version": __version__,
        "git_commit": _git("rev-parse", "HEAD"),
        "git_dirty": bool(_git("status", "--porcelain", "--untracked-files=no")),
        "host": socket.gethostname(),
        "platform": platform.platform(),
        "pid": os.getpid(),
        "python": sys.version.split()[0],
        "cpus": joblib.cpu_count(),
        "packages": packages,
        "argv": sys.argv,
        "spec_name": spec.name,
        "spec_overrides": list(spec.overrides),
        "spec_sha256": hashlib.sha256(spec.text.encode()).hexdigest(),
        "n_jobs": n_jobs,
        "chunk_size": chunk,
        "traces": dataclasses.asdict(options.traces),
        "backend": options.backend,
        "scheduler": options.scheduler,
    }


def _root(spec: Spec, session: dict[str, Any], n_listed: int, n_unique: int) -> dict[str, Any]:
    import json

    keys = (
        "ehbench_version",
        "git_commit",
        "git_dirty",
        "host",
        "platform",
        "python",
        "started",
        "finished",
    )
    return {
        "format": store.FORMAT,
        "format_version": store.FORMAT_VERSION,
        "spec_name": spec.name,
        "spec_text": spec.text,
        "spec_overrides": json.dumps(list(spec.overrides)),
        "spec_sha256": hashlib.sha256(spec.text.encode()).hexdigest(),
        "n_listed": n_listed,
        "n_unique": n_unique,
        "packages": json.dumps(session.get("packages", {})),
        **{k: ("" if session.get(k) is None else session[k]) for k in keys},
    }


# --- one run of a study ----------------------------------------------------------------


@dataclass
class _State:
    """What the parent tracks while a study runs (mutable, local to one run_study call)."""

    spec: Spec
    listings: list[store.Listing]
    sessions: list[dict[str, Any]]
    journal: Journal
    writer: store.Writer
    counts: dict[str, int] = field(default_factory=lambda: {"ok": 0, "unstable": 0, "error": 0})
    errors: list[tuple[str, str, str]] = field(default_factory=list)
    labels: dict[str, str] = field(default_factory=dict)
    times: dict[str, float] = field(
        default_factory=lambda: dict.fromkeys(("kernel", "pack", "parent", "commit"), 0.0)
    )
    n_stored: int = 0


def _check_output(out: Path, spec: Spec, force: bool) -> dict[str, Any] | None:
    """The existing output's contents; refuse one from another spec unless --force."""
    try:
        info = store.inspect_output(out)
    except ResultsError as exc:
        if force:
            return None
        raise ResultsError(f"{exc}; use --force to replace it") from None
    if info is not None and info["spec_name"] != spec.name and not force:
        raise ResultsError(
            f"{out}: made from spec {info['spec_name']!r}, not {spec.name!r}; "
            f"use --force to overwrite it or -o another file"
        )
    return None if force else info


def _recover(
    out: Path, spec: Spec, force: bool, info: dict[str, Any] | None, listings: list[store.Listing]
) -> tuple[dict[str, Any] | None, int]:
    """Commit the journal of an interrupted run (as its own session); returns the output's
    contents afterwards and the number of runs recovered."""
    journal = Journal.recover(out)
    if journal is None:
        return info, 0
    if journal.header.get("spec_name") != spec.name and not force:
        journal.close()
        raise ResultsError(
            f"{journal.path}: left by a run of spec "
            f"{journal.header.get('spec_name')!r}; use --force"
        )
    n = len(journal.index)
    if force or not n:
        journal.remove()
        return info, 0
    header = {**journal.header, "state": "interrupted"}
    sessions = (info["sessions"] if info else []) + [header]
    current = info is not None and info["metric_keys"] == tuple(ALL_METRIC_KEYS)
    keep = frozenset(info["runs"]) if info is not None and current else frozenset()
    root = _root(spec, header, len(listings), len({x.run_id for x in listings}))
    try:
        store.commit(out, listings, journal, keep, root, sessions)
    finally:
        journal.close()
    journal.remove()
    return store.inspect_output(out), n


def run_study(
    spec: Spec, out: Path, options: RunOptions = RunOptions(), progress: Progress | None = None
) -> RunSummary:
    """Run every case of the spec that the output does not hold yet; see the module doc."""
    from ehbench.study.groups import expand, unique_cases

    listed = expand(spec)
    unique = unique_cases(listed)
    out = Path(out)
    if out.is_dir():
        raise ResultsError(f"{out}: is a directory; give a file such as {out / spec.name}.h5")
    out.parent.mkdir(parents=True, exist_ok=True)
    with store.lock(out), open_pool(options.backend, options.scheduler, options.n_jobs) as pool:
        out.with_name(f".{out.name}.tmp").unlink(missing_ok=True)  # a killed commit's leftover
        listings = [store.listing(c) for c in listed]
        info = _check_output(out, spec, options.force)
        info, n_recovered = _recover(out, spec, options.force, info, listings)
        summary = _run(spec, out, options, progress, listed, unique, listings, info, n_recovered,
                       pool)  # fmt: skip
        if not (summary.interrupted or summary.stopped):
            _analyse(spec, out)
        return summary


def _analyse(spec: Spec, out: Path) -> None:
    """Store the analysis of the spec's sampled groups that is missing or stale (ehbench.analysis.gsa)."""
    from ehbench.study.groups import parse_groups

    designs = [g.design for g in parse_groups(spec) if g.design is not None]
    if designs:
        from ehbench.analysis import gsa

        gsa.refresh(out, designs)


def _reusable(info: dict[str, Any] | None) -> dict[str, str]:
    """Runs of the output that count as done: same metric keys, status not error."""
    if info is None or info["metric_keys"] != tuple(ALL_METRIC_KEYS):
        return {}
    return {rid: st for rid, st in info["runs"].items() if st != store.ERROR}


def _run(
    spec: Spec,
    out: Path,
    options: RunOptions,
    progress: Progress | None,
    listed: list[StudyCase],
    unique: list[StudyCase],
    listings: list[store.Listing],
    info: dict[str, Any] | None,
    n_recovered: int,
    pool: DaskPool | None = None,
) -> RunSummary:
    done = _reusable(info)
    todo = [c for c in unique if c.run_id not in done]
    cases = [c.case for c in todo]
    n_jobs = resolve_jobs(pool.workers() if pool else options.n_jobs, cases) if todo else 1
    chunk = resolve_chunk(options.chunk_size, cases, n_jobs)
    stored = set(info["runs"]) if info else set()
    listed_ids = {x.run_id for x in listings}
    summary: dict[str, Any] = dict(
        out=out,
        n_listed=len(listed),
        n_unique=len(unique),
        n_skipped=len(unique) - len(todo),
        n_recovered=n_recovered,
        n_jobs=n_jobs,
        chunk_size=chunk,
        n_dropped=len(stored - listed_ids),
    )
    if not todo and not _index_changed(info, listings, stored):
        counts = {"ok": 0, "unstable": 0, "error": 0}
        return RunSummary(
            **summary,
            n_run=0,
            counts=counts,
            errors=(),
            interrupted=False,
            stopped=False,
            n_stored=len(stored & listed_ids),
        )
    current = info is not None and info["metric_keys"] == tuple(ALL_METRIC_KEYS)
    keep = frozenset(stored & listed_ids) if current else frozenset()  # runs carried over
    session = session_info(spec, options, n_jobs, chunk)
    sessions = (info["sessions"] if info else []) + [session]
    state = _State(
        spec,
        listings,
        sessions,
        Journal.create(out, session),
        store.Writer(out, listings, keep, len(sessions) - 1),
        labels={c.run_id: c.label for c in todo},
        n_stored=len(keep),
    )
    items = [(c.run_id, c.case) for c in todo]
    chunks, start = [], 0
    for size in chunk_sizes(len(items), chunk, n_jobs, options.chunk_size > 0):
        chunks.append(items[start : start + size])
        start += size
    if progress is not None:
        progress.start(spec.name, len(unique), len(unique) - len(todo), n_jobs)
    t0 = time.perf_counter()
    try:
        interrupted, stopped, failure = _drive(options, progress, state, chunks, n_jobs, pool)
        session.update(
            finished=store.now_iso(),
            state="interrupted" if interrupted else "done",
            counts=dict(state.counts),
        )
        _commit(state)
    finally:
        state.writer.abort()  # a no-op after the commit; else the half-built file goes
        state.journal.close()  # and the journal stays on disk for the next run to recover
    state.journal.remove()
    wall = time.perf_counter() - t0
    if failure is not None:
        raise RunError(f"{failure}; the runs that finished are saved, run again to go on")
    t = state.times
    return RunSummary(
        **summary,
        n_run=sum(state.counts.values()),
        counts=dict(state.counts),
        errors=tuple(state.errors),
        interrupted=interrupted,
        stopped=stopped,
        n_stored=state.n_stored,
        wall_s=wall,
        kernel_s=t["kernel"],
        pack_s=t["pack"],
        parent_s=t["parent"],
        commit_s=t["commit"],
    )


def _index_changed(
    info: dict[str, Any] | None, listings: list[store.Listing], stored: set[str]
) -> bool:
    """Whether the file's listing differs from the spec's (renamed groups, dropped runs)."""
    if info is None:
        return True
    now = [(x.study, x.label, x.run_id) for x in listings if x.run_id in stored]
    return now != [tuple(r) for r in info["index"]] or bool(stored - {x.run_id for x in listings})


def _drive(
    options: RunOptions,
    progress: Progress | None,
    state: _State,
    chunks: list[list[tuple[str, Case]]],
    n_jobs: int,
    pool: DaskPool | None = None,
) -> tuple[bool, bool, Exception | None]:
    """Consume the results stream: journal, file, tally, progress, periodic commits.
    Returns (interrupted, stopped by --fail-fast, failure)."""
    results_stream = (
        stream(chunks, options.traces, n_jobs)
        if pool is None
        else pool.stream(run_chunk, [(chunk, options.traces) for chunk in chunks])
    )
    last = time.perf_counter()
    interrupted = stopped = False
    failure: Exception | None = None
    try:
        for results in results_stream:
            _take(state, results, progress)
            if options.fail_fast and any(r.status == store.ERROR for r in results):
                stopped = True
                break
            if time.perf_counter() - last > options.commit_every:
                _commit(state)
                last = time.perf_counter()
    except KeyboardInterrupt:
        interrupted = True
    except Exception as exc:  # a worker died (TerminatedWorkerError, ...): keep what finished
        failure = exc
    finally:
        results_stream.close()
        if progress is not None:
            progress.stop()
    return interrupted, stopped, failure


def _take(state: _State, results: Sequence[RunResult], progress: Progress | None) -> None:
    """One chunk's results: to the journal first (crash safety), then into the next file."""
    t = time.perf_counter()
    for r in results:
        state.journal.append(r)
        state.writer.add(r)
        cls = store.status_class(r.status)
        state.counts[cls] += 1
        if cls == store.ERROR:
            state.errors.append((r.run_id, state.labels.get(r.run_id, ""), r.message))
        state.times["kernel"] += r.kernel_s
        state.times["pack"] += r.pack_s
    if progress is not None:
        progress.advance(results)
    state.times["parent"] += time.perf_counter() - t


def _commit(state: _State) -> None:
    t = time.perf_counter()
    listings = state.listings
    n_unique = len({x.run_id for x in listings})
    root = _root(state.spec, state.sessions[-1], len(listings), n_unique)
    state.n_stored = state.writer.commit(root, state.sessions)
    state.journal.sync()
    state.journal.reset()
    state.times["commit"] += time.perf_counter() - t


# --- progress on the terminal -------------------------------------------------------------


class RichProgress:
    """A rich progress bar on stderr: done/total, elapsed, ETA, ok/unstable/error counts."""

    def __init__(self) -> None:
        self._bar: Any = None
        self._task: Any = None
        self._counts = {"ok": 0, "unstable": 0, "error": 0}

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
    """``ehbench show``: what is in a results file, its provenance, counts by status."""
    from rich.table import Table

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
    holder = store.lock_holder(path)
    if holder:
        con.print(f"[yellow]a run is in progress ({holder}); this is its last commit[/]")
    pending = store.pending_runs(path)
    if pending and not holder:
        con.print(
            f"[yellow]{pending} finished runs wait in {path.name}.journal "
            f"(an interrupted run); `ehbench run` again commits them[/]"
        )
    table = Table(title="studies")
    for col in ("study", "cases", "ok", "unstable", "error", "controllers"):
        table.add_column(col)
    for name in store.studies(path):
        rs = [r for r in records if r.study == name]
        k = store.status_counts(rs)
        ctl = ", ".join(dict.fromkeys(r.controller for r in rs))
        table.add_row(name, str(len(rs)), str(k["ok"]), str(k["unstable"]), str(k["error"]), ctl)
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


HEADLINE = (
    "overshoot_pct",
    "rise_time_s",
    "settling_time_s",
    "steady_state_error_N",
    "peak_current_mA",
    "max_travel_mm",
)


def _metrics_table(records: Sequence[store.RunRecord]) -> None:
    from rich.table import Table

    table = Table()
    for col in ("study", "case", "status", *HEADLINE):
        table.add_column(col, justify="right" if col in HEADLINE else "left")
    for r in records:
        vals = [f"{r.metrics[k]:.4g}" if math.isfinite(r.metrics[k]) else "-" for k in HEADLINE]
        table.add_row(r.study, r.label, r.status, *vals)
    _console().print(table)
