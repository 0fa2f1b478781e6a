"""Loky worker processes of this machine: started early (:func:`prestart`, while the parent
expands and validates the cases) and fed chunks of cases (:func:`loky_stream`).

A worker costs about a second to start (the interpreter, numpy, scipy, numba and ehbench
imported, then the compiled kernels loaded from numba's cache). :func:`prestart` asks
joblib's reusable executor for the workers and gives each a warm-up task that does just
that (imports, then simulates a few samples of the study's base case, which loads the
kernels), so that the workers get ready in parallel with the parent's expansion instead of
after it. :func:`loky_stream` then reuses the same executor (same arguments: no restart).
"""

from __future__ import annotations

import concurrent.futures
import dataclasses
import functools
import signal
from collections.abc import Callable, Generator, Iterable
from typing import Any

from ehbench.sim.case import Case
from ehbench.study.backends import windowed

_ONE_THREAD = {v: "1" for v in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS")}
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
        env=_ONE_THREAD,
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


def prestart(n_jobs: int, case: Case | None = None) -> list[concurrent.futures.Future]:
    """Start ``n_jobs`` loky workers now and give each a warm-up task (:func:`warm_up` on
    ``case``); returns the warm-up futures (nothing needs to wait for them)."""
    if n_jobs < 2:
        return []
    executor = _executor(n_jobs)
    return [executor.submit(warm_up, case) for _ in range(n_jobs)]


def loky_stream(
    fn: Callable[..., Any], tasks: Iterable[tuple[Any, ...]], n_jobs: int
) -> Generator[Any, None, None]:
    """``fn(*task)`` on ``n_jobs`` loky worker processes of this machine (joblib's reusable
    executor, single-threaded BLAS, kept warm between runs), results as they finish, at
    most two tasks per worker in flight; ``tasks`` may be a lazy iterable (it is consumed
    as the window opens). A stream closed early (Ctrl-C, --fail-fast, a dead worker) kills
    the workers."""
    executor = _executor(n_jobs)
    complete = False
    try:
        submit = functools.partial(executor.submit, fn)
        yield from windowed(submit, _wait_cf, tasks, 2 * n_jobs)
        complete = True
    finally:
        if not complete:
            executor.shutdown(wait=True, kill_workers=True)
