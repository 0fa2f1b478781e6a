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
from collections.abc import Callable, Container, Generator, Iterable, Iterator, Sequence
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
from ehbench.study.provenance import GitState, root_attrs, session_info
from ehbench.study.resume import check_output, current, index_changed, recover, reusable
from ehbench.study.schedule import (
    chunk_for,
    chunk_sizes,
    estimate_s,
    guided_size,
    jobs_for,
    resolve_chunk,
    resolve_jobs,
    split,
)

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
    same bits in this process, a loky worker and a dask worker (for the reference
    integrator also a BLAS started with one thread: ``ehbench.cli._threads``); a loky worker
    (``in_worker``) ignores Ctrl-C (the parent stops the pool). A worker (``in_worker`` or
    ``quiet``: dask) prints no compile notice: the parent says it once."""
    if in_worker or quiet:
        numba_cache.silence()
    if in_worker:
        signal.signal(signal.SIGINT, signal.SIG_IGN)
    with threadpool_limits(limits=1):
        return [run_case(rid, case, traces) for rid, case in items]


def stream(
    chunks: Iterable[Sequence[tuple[str, Case]]],
    traces: TraceOptions,
    n_jobs: int,
    started: Callable[[Callable[[], None]], None] | None = None,
) -> Generator[list[RunResult], None, None]:
    """Results chunk by chunk as they finish: in process for one job, else loky workers
    (``started``: :func:`ehbench.study.backends.windowed`). Closing the generator stops
    the pool (used on Ctrl-C and --fail-fast)."""
    if n_jobs == 1:
        if started is not None:
            started(lambda: None)
        for chunk in chunks:
            yield run_chunk(chunk, traces)
        return
    tasks = ((chunk, traces, True) for chunk in chunks)
    yield from loky_stream(run_chunk, tasks, n_jobs, started)


# --- one run of a study ----------------------------------------------------------------


class _Feed:
    """The spec's cases as they are expanded (:func:`ehbench.study.groups.iter_expand`):
    every listed case so far, the first listing of each run id (``unique``), those of
    them to run (``todo``: not ``done``) and their estimated kernel time."""

    def __init__(self, cases: Iterator[StudyCase], n_listed: int, done: Container[str]) -> None:
        self._cases = cases
        self.n_listed = n_listed  #: the cases the spec lists (groups.check_size)
        self.done = done
        self.listed: list[StudyCase] = []
        self.unique: list[StudyCase] = []
        self.todo: list[StudyCase] = []
        self.todo_s = 0.0  # the todo cases' estimated kernel time [s]
        self._seen: set[str] = set()
        self.exhausted = False

    def pull(self) -> bool:
        """Expand one more listed case; False once there is none."""
        c = next(self._cases, None)
        if c is None:
            self.exhausted = True
            return False
        self.listed.append(c)
        if c.run_id not in self._seen:
            self._seen.add(c.run_id)
            self.unique.append(c)
            if c.run_id not in self.done:
                self.todo.append(c)
                self.todo_s += estimate_s(c.case)
        return True

    def finish(self, check: Callable[[], None] = lambda: None, every: int = 1000) -> None:
        """Expand the rest, calling ``check()`` (a Ctrl-C) every ``every`` cases."""
        k = 0
        while self.pull():
            k += 1
            if k % every == 0:
                check()

    def chunks(self, largest: int, n_jobs: int, fixed: bool) -> Iterator[list[tuple[str, Case]]]:
        """The todo cases as (run_id, case) tasks of guided sizes
        (:func:`ehbench.study.schedule.guided_size`), expanded as far as each task needs;
        while the expansion goes on, the cases left are counted as if every listed case
        not expanded yet were to run (exact for an output with nothing to reuse and no
        case listed twice)."""
        i = 0
        while True:
            left = len(self.todo) - i + (0 if self.exhausted else self.n_listed - len(self.listed))
            size = guided_size(max(left, 1), largest, n_jobs, fixed)
            while len(self.todo) - i < size and self.pull():
                pass
            chunk = self.todo[i : i + size]
            if not chunk:
                return
            i += len(chunk)
            yield [(c.run_id, c.case) for c in chunk]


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
    """Run every case of the spec that the output does not hold yet; see the module doc.

    On workers, with nothing in the output to reuse and no journal to recover, the first
    tasks are dispatched as soon as the cases expanded so far decide the workers
    (:func:`_early_jobs`); the rest of the expansion and the plan are done while they run
    (:func:`_run_early`). Otherwise the whole expansion comes first (:func:`_run`)."""
    prestart_for(spec, Path(out), options)  # the workers start while the cases are expanded
    git_state = GitState()  # git asked in the background meanwhile (the session record)
    try:
        return _run_study(spec, Path(out), options, progress, git_state)
    finally:
        git_state.close()


def _run_study(
    spec: Spec, out: Path, options: RunOptions, progress: Progress | None, git_state: GitState
) -> RunSummary:
    from ehbench.study.groups import check_size, iter_expand

    cases = iter_expand(spec)  # the size checked and the groups parsed: a bad spec fails here
    if out.is_dir():
        raise ResultsError(f"{out}: is a directory; give a file such as {out / spec.name}.h5")
    check_suffix(out, "-o")  # before anything is written
    out.parent.mkdir(parents=True, exist_ok=True)
    with store.lock(out), open_pool(options.backend, options.scheduler, options.n_jobs) as pool:
        out.with_name(f".{out.name}.tmp").unlink(missing_ok=True)  # a killed commit's leftover
        info = check_output(out, spec, options.force)
        done = reusable(info)
        feed = _Feed(cases, check_size(spec), done)
        if not done and not Journal.path_for(out).exists():
            n_jobs = _early_jobs(feed, options, pool)
            if n_jobs is not None:
                return _run_early(spec, options, progress, (out, info, feed), n_jobs, pool,
                                  git_state)  # fmt: skip
        feed.finish()
        listings = [c.listing() for c in feed.listed]
        info, n_recovered = recover(out, spec, options.force, info, listings)
        plan = _plan(out, options, (feed.listed, feed.unique, listings), info, n_recovered, pool)
        return _run(spec, options, progress, plan, pool, git_state)


def _early_jobs(feed: _Feed, options: RunOptions, pool: DaskPool | None) -> int | None:
    """The workers of the run, as soon as the cases expanded so far decide them: the
    number :func:`ehbench.study.schedule.jobs_for` gives for every case to run, for it
    cannot change with more cases (more cases only add kernel time, and the count no
    longer caps it); None where that is one job, or the expansion ended first."""
    requested = pool.workers() if pool else options.n_jobs
    if requested == 1:
        return None
    while True:
        n = jobs_for(requested, len(feed.todo), feed.todo_s)
        if n > 1 and n == jobs_for(requested, feed.n_listed + 1, feed.todo_s):
            return n
        if jobs_for(requested, feed.n_listed + 1, math.inf) == 1:
            return None  # -j -2 on two cores, a one-worker cluster, ...: never more
        if not feed.pull():
            return None


def _run_early(
    spec: Spec,
    options: RunOptions,
    progress: Progress | None,
    where: tuple[Path, dict[str, Any] | None, _Feed],
    n_jobs: int,
    pool: DaskPool | None,
    git_state: GitState,
) -> RunSummary:
    """Dispatch the first tasks now, expand the rest and plan while they run (the plan
    and state of :func:`_run`, the same counts and file), then go on as :func:`_run`."""
    out, info, feed = where
    per_case = feed.todo_s / len(feed.todo)
    chunk = chunk_for(options.chunk_size, feed.n_listed, per_case, n_jobs)
    ready: dict[str, Any] = {}

    def started(check: Callable[[], None]) -> None:  # the first tasks are on the workers
        feed.finish(check)
        listings = [c.listing() for c in feed.listed]
        cases = (feed.listed, feed.unique, listings)
        plan = _plan(out, options, cases, info, 0, pool, decided=(n_jobs, chunk))
        ready.update(plan=plan, **_open_state(spec, options, plan, git_state))
        if progress is not None:
            progress.start(spec.name, plan.known["n_unique"], plan.known["n_skipped"], n_jobs)

    compile_notice(feed.todo[0].case.sim.integrator)  # the workers compile: said once here
    tasks = feed.chunks(chunk, n_jobs, options.chunk_size > 0)
    t0 = time.perf_counter()
    results = _results(options, tasks, n_jobs, pool, started)
    try:
        outcome = _drive(options, progress, ready, results)
    except BaseException:
        if "state" in ready:
            _close(ready["state"])
        raise
    return _finish(ready["plan"], ready["state"], ready["session"], outcome, t0)


def _results(
    options: RunOptions,
    tasks: Iterable[list[tuple[str, Case]]],
    n_jobs: int,
    pool: DaskPool | None,
    started: Callable[[Callable[[], None]], None] | None = None,
) -> Generator[list[RunResult], None, None]:
    """The stream of the tasks' results: in process, on loky workers, or on the cluster."""
    if pool is None:
        if started is None:
            return stream(tasks, options.traces, n_jobs)
        return stream(tasks, options.traces, n_jobs, started)
    dask_tasks = ((chunk, options.traces, False, True) for chunk in tasks)
    return pool.stream(run_chunk, dask_tasks, started)


def _plan(
    out: Path,
    options: RunOptions,
    cases: tuple[list[StudyCase], list[StudyCase], list[store.Listing]],
    info: dict[str, Any] | None,
    n_recovered: int,
    pool: DaskPool | None,
    decided: tuple[int, int] | None = None,
) -> _Plan:
    """What to run (the unique cases not done yet), on how many workers, in which chunks
    (``decided``: the workers and largest chunk of a run dispatched already)."""
    listed, unique, listings = cases
    done = reusable(info)
    todo = [c for c in unique if c.run_id not in done]
    if decided is not None:
        n_jobs, chunk = decided
    else:
        todo_cases = [c.case for c in todo]
        requested = pool.workers() if pool else options.n_jobs
        n_jobs = resolve_jobs(requested, todo_cases) if todo else 1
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


def _open_state(
    spec: Spec, options: RunOptions, plan: _Plan, git_state: GitState
) -> dict[str, Any]:
    """The session record and the run's state: its journal and the next file's writer."""
    session = session_info(spec, options, plan.n_jobs, plan.chunk, git_state)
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
    return {"state": state, "session": session}


def _run(
    spec: Spec,
    options: RunOptions,
    progress: Progress | None,
    plan: _Plan,
    pool: DaskPool | None,
    git_state: GitState,
) -> RunSummary:
    """Run the plan: stream the chunks' results into the journal and the file, commit."""
    if not plan.needed:
        return RunSummary(**plan.known, n_run=0, counts=no_counts(), errors=(),
                          interrupted=False, stopped=False, n_stored=plan.n_stored)  # fmt: skip
    ready = _open_state(spec, options, plan, git_state)
    items = [(c.run_id, c.case) for c in plan.todo]
    if plan.n_jobs > 1 or pool is not None:  # the workers compile: the parent says it once
        compile_notice(items[0][1].sim.integrator if items else "rk4")
    chunks = split(items, chunk_sizes(len(items), plan.chunk, plan.n_jobs, options.chunk_size > 0))
    if progress is not None:
        progress.start(spec.name, plan.known["n_unique"], plan.known["n_skipped"], plan.n_jobs)
    t0 = time.perf_counter()
    try:
        outcome = _drive(options, progress, ready, _results(options, chunks, plan.n_jobs, pool))
    except BaseException:
        _close(ready["state"])
        raise
    return _finish(plan, ready["state"], ready["session"], outcome, t0)


def _close(state: _State) -> None:
    state.writer.abort()  # a no-op after the commit; else the half-built file goes
    state.journal.close()  # and the journal stays on disk for the next run to recover


def _finish(
    plan: _Plan,
    state: _State,
    session: dict[str, Any],
    outcome: tuple[bool, bool, Exception | None],
    t0: float,
) -> RunSummary:
    """The final commit of a run that streamed, the journal removed, its summary."""
    interrupted, stopped, failure = outcome
    try:
        session.update(
            finished=now_iso(),
            state="interrupted" if interrupted else "done",
            counts=dict(state.counts),
            verdicts=dict(state.verdicts),
        )
        _commit(state, final=True)
    finally:
        _close(state)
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
    ready: dict[str, Any],
    results_stream: Generator[list[RunResult], None, None],
) -> tuple[bool, bool, Exception | None]:
    """Consume the results stream: journal, file, tally, progress, periodic commits.
    ``ready["state"]`` is the run's state (made by the stream's ``started`` call before
    its first result, for a run dispatched early). Returns (interrupted, stopped by
    --fail-fast, failure)."""
    last = time.perf_counter()
    interrupted = stopped = False
    failure: Exception | None = None
    try:
        for results in results_stream:
            state = ready["state"]
            _take(state, results, progress)
            if options.fail_fast and any(r.status == store.ERROR for r in results):
                stopped = True
                break
            if time.perf_counter() - last > options.commit_every:
                _commit(state)
                last = time.perf_counter()
    except KeyboardInterrupt:
        if "state" not in ready:  # during the rest of the expansion: nothing to commit
            raise
        interrupted = True
    except Exception as exc:  # a worker died (TerminatedWorkerError, ...): keep what finished
        if "state" not in ready:  # the rest of the expansion refused a case, ...: raised
            raise
        failure = exc
    finally:
        results_stream.close()
        if progress is not None and "state" in ready:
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
