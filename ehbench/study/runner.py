"""Running a study: the unit of work that runs in the workers, and :func:`run_study`, which
runs what is not done yet and commits the results to the store.

:func:`run_study` expands the spec, takes the output's lock, reuses the runs already in the
file (by run id, a content hash: a changed case has a new id and runs again; ``error`` runs
are retried), commits the journal of an interrupted run (:mod:`ehbench.study.resume`), and
runs the rest in chunks of cases (:mod:`ehbench.study.schedule`): in this process (``-j
1``), on loky worker processes, or on a dask cluster (``--backend dask``), results streamed
back as they finish (:mod:`ehbench.study.backends`). Workers simulate, measure and
compress; only this process writes: each result goes to the journal at once (crash safety)
and into the next version of the results file, which a commit (every ``commit_every``
seconds and at the end, also after Ctrl-C) puts in place atomically (:mod:`ehbench.store`).
Seeds derive from the run id, so results do not depend on order, on -j or on the backend.
The analysis of the sampled groups is a step of its own, after a completed run
(``ehbench run`` asks for it: :mod:`ehbench.analysis.gsa`).
"""

from __future__ import annotations

import math
import signal
import time
import traceback
from collections.abc import Generator, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

from threadpoolctl import threadpool_limits

from ehbench import store
from ehbench.core import numba_cache
from ehbench.core.clock import now_iso
from ehbench.sim.case import Case
from ehbench.sim.evaluate import evaluate
from ehbench.sim.metrics import ALL_METRIC_KEYS
from ehbench.sim.simulate import compile_notice
from ehbench.sim.verdict import ERROR as VERDICT_ERROR
from ehbench.sim.verdict import run_verdict
from ehbench.store import Journal, ResultsError, RunResult, TraceOptions
from ehbench.store.layout import check_suffix
from ehbench.study.backends import DaskPool, open_pool
from ehbench.study.loky_stream import loky_stream, prestart_for
from ehbench.study.options import (
    Progress,
    RunError,
    RunOptions,
    RunSummary,
    no_counts,
    no_verdicts,
)
from ehbench.study.provenance import root_attrs, session_info
from ehbench.study.resume import check_output, current, index_changed, recover, reusable
from ehbench.study.schedule import chunk_sizes, resolve_chunk, resolve_jobs, split

if TYPE_CHECKING:  # the spec side (pint, yaml) is not imported by the workers
    from ehbench.study.groups import StudyCase
    from ehbench.study.spec import Spec

DEFAULT_OPTIONS = RunOptions()

__all__ = ["Progress", "RunError", "RunOptions", "RunSummary", "run_case", "run_chunk", "run_study"]


# --- the unit of work (runs in the workers) ----------------------------------------------


def run_case(run_id: str, case: Case, traces: TraceOptions) -> RunResult:
    """Simulate, measure, judge (:func:`ehbench.sim.verdict.run_verdict`) and pack one case;
    an exception becomes status and verdict ``error``."""
    t0 = time.perf_counter()
    try:
        traj, metrics = evaluate(case)
        verdict = run_verdict(traj, case)
        t1 = time.perf_counter()
        packed = store.pack_trace(traj.data, traces, traj.n_planned)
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
            verdict=VERDICT_ERROR,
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
        verdict=verdict,
    )


def run_chunk(
    items: Sequence[tuple[str, Case]],
    traces: TraceOptions,
    in_worker: bool = False,
    quiet: bool = False,
) -> list[RunResult]:
    """Run a chunk of (run_id, case) with one BLAS/OpenMP thread, so that a run gives the
    same bits in this process, a loky worker and a dask worker; a loky worker
    (``in_worker``) ignores Ctrl-C (the parent stops the pool). A worker (``in_worker`` or
    ``quiet``: dask) prints no compile notice: the parent says it once."""
    if in_worker or quiet:
        numba_cache.silence()
    if in_worker:
        signal.signal(signal.SIGINT, signal.SIG_IGN)
    with threadpool_limits(limits=1):
        return [run_case(rid, case, traces) for rid, case in items]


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


# --- one run of a study ----------------------------------------------------------------


@dataclass(frozen=True)
class _Plan:
    """What a run will do, decided before it starts: the cases to run and how."""

    out: Path
    listings: list[store.Listing]
    todo: list[StudyCase]
    n_jobs: int
    chunk: int
    keep: frozenset[str]  # runs of the file carried over into the next version
    sessions: list[dict[str, Any]]  # the file's sessions so far
    known: dict[str, Any]  # the fields of the RunSummary known before running
    n_stored: int  # runs of the listing the file holds
    needed: bool  # whether there is anything to run or to rewrite


@dataclass
class _State:
    """What the parent tracks while a study runs (mutable, local to one run_study call)."""

    spec: Spec
    listings: list[store.Listing]
    sessions: list[dict[str, Any]]
    journal: Journal
    writer: store.Writer
    counts: dict[str, int] = field(default_factory=no_counts)
    verdicts: dict[str, int] = field(default_factory=no_verdicts)
    errors: list[tuple[str, str, str]] = field(default_factory=list)
    labels: dict[str, str] = field(default_factory=dict)
    times: dict[str, float] = field(
        default_factory=lambda: dict.fromkeys(("kernel", "pack", "parent", "commit"), 0.0)
    )
    n_stored: int = 0


def run_study(
    spec: Spec, out: Path, options: RunOptions = DEFAULT_OPTIONS, progress: Progress | None = None
) -> RunSummary:
    """Run every case of the spec that the output does not hold yet; see the module doc."""
    from ehbench.study.groups import expand, unique_cases

    prestart_for(spec, Path(out), options)  # the workers start while the cases are expanded
    listed = expand(spec)
    unique = unique_cases(listed)
    out = Path(out)
    if out.is_dir():
        raise ResultsError(f"{out}: is a directory; give a file such as {out / spec.name}.h5")
    check_suffix(out, "-o")  # before anything is written
    out.parent.mkdir(parents=True, exist_ok=True)
    with store.lock(out), open_pool(options.backend, options.scheduler, options.n_jobs) as pool:
        out.with_name(f".{out.name}.tmp").unlink(missing_ok=True)  # a killed commit's leftover
        listings = [c.listing() for c in listed]
        info = check_output(out, spec, options.force)
        info, n_recovered = recover(out, spec, options.force, info, listings)
        plan = _plan(out, options, (listed, unique, listings), info, n_recovered, pool)
        return _run(spec, options, progress, plan, pool)


def _plan(
    out: Path,
    options: RunOptions,
    cases: tuple[list[StudyCase], list[StudyCase], list[store.Listing]],
    info: dict[str, Any] | None,
    n_recovered: int,
    pool: DaskPool | None,
) -> _Plan:
    """What to run (the unique cases not done yet), on how many workers, in which chunks."""
    listed, unique, listings = cases
    done = reusable(info)
    todo = [c for c in unique if c.run_id not in done]
    todo_cases = [c.case for c in todo]
    n_jobs = resolve_jobs(pool.workers() if pool else options.n_jobs, todo_cases) if todo else 1
    chunk = resolve_chunk(options.chunk_size, todo_cases, n_jobs)
    stored = set(info["runs"]) if info else set()
    listed_ids = {x.run_id for x in listings}
    keep = frozenset(stored if not options.prune else stored & listed_ids)
    keep = keep if current(info) else frozenset()
    stale = keep - listed_ids  # kept, no longer listed: nothing is lost without --prune
    known = dict(
        out=out,
        n_listed=len(listed),
        n_unique=len(unique),
        n_skipped=len(unique) - len(todo),
        n_recovered=n_recovered,
        n_jobs=n_jobs,
        chunk_size=chunk,
        n_dropped=len(stored - listed_ids - stale),
        n_stale=len(stale),
    )
    needed = bool(todo) or index_changed(info, listings, stale)
    sessions = info["sessions"] if info else []
    return _Plan(out, listings, todo, n_jobs, chunk, keep, sessions, known,
                 len(stored & listed_ids), needed)  # fmt: skip


def _run(
    spec: Spec, options: RunOptions, progress: Progress | None, plan: _Plan, pool: DaskPool | None
) -> RunSummary:
    """Run the plan: stream the chunks' results into the journal and the file, commit."""
    if not plan.needed:
        return RunSummary(**plan.known, n_run=0, counts=no_counts(), errors=(),
                          interrupted=False, stopped=False, n_stored=plan.n_stored)  # fmt: skip
    session = session_info(spec, options, plan.n_jobs, plan.chunk)
    sessions = [*plan.sessions, session]
    state = _State(
        spec,
        plan.listings,
        sessions,
        Journal.create(plan.out, session),
        store.Writer(plan.out, plan.listings, plan.keep, len(sessions) - 1),
        labels={c.run_id: c.label for c in plan.todo},
        n_stored=plan.n_stored,
    )
    items = [(c.run_id, c.case) for c in plan.todo]
    if plan.n_jobs > 1 or pool is not None:  # the workers compile: the parent says it once
        compile_notice(items[0][1].sim.integrator if items else "rk4")
    chunks = split(items, chunk_sizes(len(items), plan.chunk, plan.n_jobs, options.chunk_size > 0))
    if progress is not None:
        progress.start(spec.name, plan.known["n_unique"], plan.known["n_skipped"], plan.n_jobs)
    t0 = time.perf_counter()
    try:
        interrupted, stopped, failure = _drive(options, progress, state, chunks, plan.n_jobs, pool)
        session.update(
            finished=now_iso(),
            state="interrupted" if interrupted else "done",
            counts=dict(state.counts),
            verdicts=dict(state.verdicts),
        )
        _commit(state, final=True)
    finally:
        state.writer.abort()  # a no-op after the commit; else the half-built file goes
        state.journal.close()  # and the journal stays on disk for the next run to recover
    state.journal.remove()
    wall = time.perf_counter() - t0
    if failure is not None:
        raise RunError(f"{failure}; the runs that finished are saved, run again to go on")
    return _summary(plan, state, interrupted, stopped, wall)


def _summary(
    plan: _Plan, state: _State, interrupted: bool, stopped: bool, wall: float
) -> RunSummary:
    t = state.times
    return RunSummary(
        **plan.known,
        n_run=sum(state.counts.values()),
        counts=dict(state.counts),
        verdicts=dict(state.verdicts),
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
        else pool.stream(run_chunk, [(chunk, options.traces, False, True) for chunk in chunks])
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
        verdict = store.result_verdict(r)
        state.verdicts[verdict] = state.verdicts.get(verdict, 0) + 1
        if cls == store.ERROR:
            state.errors.append((r.run_id, state.labels.get(r.run_id, ""), r.message))
        state.times["kernel"] += r.kernel_s
        state.times["pack"] += r.pack_s
    if progress is not None:
        progress.advance(results)
    state.times["parent"] += time.perf_counter() - t


def _commit(state: _State, final: bool = False) -> None:
    """Put the next version of the file in place and empty the journal; the ``final``
    commit leaves the journal as it is, for it is removed next (a crash in between leaves
    records the file holds already: the next run commits them again, the same results)."""
    t = time.perf_counter()
    listings = state.listings
    n_unique = len({x.run_id for x in listings})
    root = root_attrs(state.spec, state.sessions[-1], len(listings), n_unique)
    state.n_stored = state.writer.commit(root, state.sessions)
    # no fsync of the journal first: its records are in the file just made durable, and
    # reset() replaces it atomically by a header alone (see Journal.reset)
    if not final:
        state.journal.reset()
    state.times["commit"] += time.perf_counter() - t
