"""Loky worker processes of this machine: started early (:func:`prestart`, while the parent
expands and validates the cases) and fed chunks of cases (:func:`loky_stream`).

A worker costs about a second to start (the interpreter, numpy, scipy, numba and ehbench
imported, then the compiled kernels loaded from numba's cache). :func:`prestart` asks
joblib's reusable executor for the workers and gives each a warm-up task that does just
that (imports, then simulates a few samples of the study's base case, which loads the
kernels), so that the workers get ready in parallel with the parent's expansion instead of
after it. :func:`loky_stream` then reuses the same executor (same arguments: no restart).

When ``ehbench run`` owns the process (:func:`~ehbench.study.worker_start.start_server`)
on Linux, the workers are forked from a fork server that has imported
:mod:`ehbench.study.worker_preload` (the modules a chunk needs, numba's lowering registries
loaded): the server pays those 0.8-0.9 s of CPU once, each worker forked from it almost
nothing. multiprocessing has one fork server per process, and the preload (with its stub of
the main-module fix-up) would reach any other forkserver pool of the process, so a library
call (``run_study`` from a script or a notebook) keeps loky's own start method: each worker
a fresh interpreter.
``EHBENCH_WORKER_START=loky`` asks for loky's start in the command too, ``forkserver`` for
the fork server anywhere (on another POSIX system, or in a script that starts no
forkserver pool of its own).
"""

from __future__ import annotations

import concurrent.futures
import dataclasses
import functools
import queue
import signal
from collections.abc import Callable, Generator, Iterable
from pathlib import Path
from typing import TYPE_CHECKING, Any

from ehbench.core.threads import ONE_THREAD
from ehbench.sim.case import Case
from ehbench.study.backends import windowed
from ehbench.study.worker_start import context

if TYPE_CHECKING:  # the spec side (pint, yaml)
    from ehbench.study.options import RunOptions
    from ehbench.study.spec import Spec

EXECUTOR_TIMEOUT_S = 300  #: idle loky workers exit after this long [s]
WARMUP_SAMPLES = 20  #: samples of the base case a warm-up task simulates


def _worker_init() -> None:
    """A loky worker ignores Ctrl-C from its first instant: the parent stops the pool."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)


def _wait_cf(pending: list[Any], timeout: float) -> None:
    concurrent.futures.wait(pending, timeout=timeout, return_when="FIRST_COMPLETED")


def _executor(n_jobs: int) -> Any:
    from joblib.externals.loky import get_reusable_executor

    return get_reusable_executor(
        max_workers=n_jobs, timeout=EXECUTOR_TIMEOUT_S, initializer=_worker_init,
        env=ONE_THREAD, context=context(),
    )  # fmt: skip


def warm_up(case: Case | None) -> bool:
    """In a worker: import what a chunk needs and load the kernels by simulating
    WARMUP_SAMPLES samples of ``case``; True if that ran (a failure is no error here: the
    real cases report their own)."""
    from ehbench import store  # noqa: F401 - with evaluate, what run_chunk imports
    from ehbench.core import numba_cache
    from ehbench.sim import evaluate  # noqa: F401

    numba_cache.silence()
    if case is None:
        return False
    try:
        from ehbench.sim.simulate import simulate

        short = dataclasses.replace(case.sim, duration=WARMUP_SAMPLES * case.sim.Ts)
        simulate(dataclasses.replace(case, sim=short))
    except Exception:  # noqa: BLE001 - e.g. a duration the case's reference refuses
        return False
    return True


_warming: dict[str, Any] = {}  # the executor last warmed up and its warm-up futures


def prestart(n_jobs: int, case: Case | None = None) -> list[concurrent.futures.Future]:
    """Start ``n_jobs`` loky workers now and give each a warm-up task (:func:`warm_up` on
    ``case``); returns the warm-up futures (nothing needs to wait for them). A second call
    for the same executor while its warm-ups are still going adds none."""
    if n_jobs < 2:
        return []
    executor = _executor(n_jobs)
    if _warming.get("executor") is executor and not all(f.done() for f in _warming["futures"]):
        return list(_warming["futures"])
    futures = [executor.submit(warm_up, case) for _ in range(n_jobs)]
    _warming.update(executor=executor, futures=futures)
    return futures


def prestart_for(spec: Spec, out: Path, options: RunOptions) -> None:
    """Start the loky workers of a run of ``spec`` into ``out`` now if it will likely want
    them: the auto -j of the spec's case count at its base case's estimated kernel time
    (:func:`ehbench.study.schedule.jobs_for`), unless the output seems to hold every case
    already (a resume with nothing to do starts no pool). Called by ``ehbench run`` right
    after the spec is read (before the runner and numba are imported) and by
    :func:`ehbench.study.runner.run_study`; the run decides again from its real cases."""
    from ehbench import store
    from ehbench.study.groups import check_size
    from ehbench.study.schedule import estimate_s, jobs_for

    if options.backend != "loky" or options.n_jobs == 1:
        return
    n = check_size(spec)
    if not options.force and out.is_file():
        try:
            info = store.inspect_output(out)
        except store.ResultsError:
            info = None  # the run itself reports what is wrong with the file
        if info is not None and len(info["runs"]) >= n:
            return
    prestart(jobs_for(options.n_jobs, n, n * estimate_s(spec.base)), spec.base)


def kill(executor: Any) -> None:
    """Stop a loky executor now: the workers killed, every future not done failed.

    loky 3.x's manager thread, on a kill-shutdown, drops every pending work item and then
    moves the work ids still in its queue into the call queue, looking each one up among
    the items it has just dropped: a KeyError, printed as a thread traceback at exit,
    whenever a task was submitted but not yet moved (the instant after a submit, or any
    time the call queue is full). Those ids are taken out of its queue first; their futures
    are failed by the shutdown like the others."""
    try:  # loky's own attribute: if another version has no such queue, nothing is drained
        ids = getattr(executor, "_work_ids", None)
        while ids is not None:
            try:
                ids.get(block=False)
            except queue.Empty:
                break
    except Exception:  # noqa: BLE001, S110 - the shutdown below must happen whatever this did
        pass
    finally:
        executor.shutdown(wait=True, kill_workers=True)


def loky_stream(
    fn: Callable[..., Any],
    tasks: Iterable[tuple[Any, ...]],
    n_jobs: int,
    started: Callable[[Callable[[], None]], None] | None = None,
) -> Generator[Any, None, None]:
    """``fn(*task)`` on ``n_jobs`` loky worker processes of this machine (joblib's reusable
    executor, single-threaded BLAS, kept warm between runs), results as they finish, at
    most n_jobs + 1 tasks in flight; ``tasks`` may be a lazy iterable (it is consumed
    as the window opens; ``started``: :func:`ehbench.study.backends.windowed`). A stream
    closed early (Ctrl-C, --fail-fast, a dead worker) kills the workers."""
    executor = _executor(n_jobs)
    complete = False
    if started is not None:
        caller = started

        def started(check: Callable[[], None]) -> None:
            nonlocal complete
            try:
                caller(check)
            except Exception:
                complete = True  # windowed lets the tasks in flight end: the pool is intact
                raise

    try:
        submit = functools.partial(executor.submit, fn)
        # not cancelled by windowed: the shutdown below fails every pending future, and
        # loky's manager thread dies of a future cancelled before it (InvalidStateError
        # in flag_executor_shutting_down; the next run then hangs on the dead executor)
        # at most n_jobs + 1 in flight: one task waiting per worker is enough (loky's call
        # queue holds 2 n_jobs + 1 items, the prestart's n_jobs warm-ups among them at
        # first); a kill-shutdown with tasks not yet moved into it is made safe by kill()
        yield from windowed(submit, _wait_cf, tasks, n_jobs + 1, started, cancel=False)
        complete = True
    finally:
        if not complete:
            kill(executor)
