"""Where the cases run: loky processes on this machine (the default; joblib's reusable
executor) or a dask.distributed cluster (its futures API).

``--backend dask`` without ``--scheduler`` starts a local cluster (one single-threaded worker
process per job, dashboard on a free port) for the run and closes it after; with ``--scheduler
tcp://host:8786`` it connects to a running cluster, whose workers decide the parallelism
(``-j`` is ignored). Either way each task, a chunk of ``(run_id, Case)`` and the trace
options, goes to a worker as a future, at most two per worker in flight, and the
:class:`ehbench.store.RunResult` lists stream back as they finish (:func:`windowed`); only
the parent writes the results file (the loky side: :mod:`ehbench.study.loky_stream`). While
they stream, Ctrl-C and SIGTERM only set a flag that the stream checks between waits
(:class:`Interrupts`), so that the KeyboardInterrupt is raised in ehbench's own code and
nowhere else. The workers must run the same
ehbench: :meth:`DaskPool.start` compares a hash of every ``ehbench/**/*.py`` on each worker
with the parent's and refuses a mismatch. ``docs/distributed.md`` shows how to run on a
cluster.
"""

from __future__ import annotations

import contextlib
import hashlib
import itertools
import logging
import signal
import threading
import warnings
from collections.abc import Callable, Generator, Iterable, Iterator
from pathlib import Path
from typing import Any

import joblib

from ehbench.core.errors import EhbenchError

BACKENDS = ("loky", "dask")
CONNECT_TIMEOUT_S = 20.0  #: waiting for a scheduler, or for the first worker [s]
_INSTALL = "pip install 'ehbench[dask]'"


class BackendError(EhbenchError, RuntimeError):
    """A backend that cannot be used: not installed, no scheduler, workers that differ."""


def check(name: str, scheduler: str = "") -> None:
    """Validate ``--backend`` / ``--scheduler``; BackendError with a one-line reason."""
    if name not in BACKENDS:
        raise BackendError(f"--backend {name!r}: not one of {', '.join(BACKENDS)}")
    if scheduler and name != "dask":
        raise BackendError(f"--scheduler {scheduler}: needs --backend dask")
    if name == "dask":
        try:
            import dask.distributed  # noqa: F401
        except ImportError:
            raise BackendError(
                f"--backend dask: dask.distributed is not installed ({_INSTALL})"
            ) from None


def code_hash() -> str:
    """SHA-256 (16 hex digits) of every ``ehbench/**/*.py`` in path order: the same code."""
    root = Path(__file__).resolve().parents[1]
    h = hashlib.sha256()
    for path in sorted(root.rglob("*.py")):
        h.update(str(path.relative_to(root)).encode())
        h.update(path.read_bytes())
    return h.hexdigest()[:16]


class DaskPool:
    """A dask.distributed client for one run, started on first use and closed by
    :func:`open_pool`: a local cluster of ``n_workers`` processes, or ``scheduler``'s."""

    name = "dask"

    def __init__(self, scheduler: str = "", n_workers: int = 0) -> None:
        self.scheduler = scheduler
        self.n_workers = n_workers
        self._cluster: Any = None
        self._client: Any = None

    @property
    def client(self) -> Any:
        if self._client is None:
            self.start()
        return self._client

    def start(self) -> None:
        """Connect (or start the local cluster), wait for a worker, check the workers' code."""
        from dask.distributed import Client, LocalCluster

        try:
            if self.scheduler:
                self._client = Client(self.scheduler, timeout=CONNECT_TIMEOUT_S)
            else:
                n = self.n_workers if self.n_workers > 0 else joblib.cpu_count()
                # The workers inherit SIGINT ignored: Ctrl-C stops the parent only. Their logs
                # are CRITICAL only: a worker whose heartbeat is in flight while the cluster
                # closes logs a CommClosedError traceback at ERROR (a benign race inside
                # distributed); every real failure reaches ehbench through the futures.
                with _sigint_ignored():
                    self._cluster = LocalCluster(
                        n_workers=n, threads_per_worker=1, processes=True,
                        dashboard_address=":0", silence_logs=logging.CRITICAL,
                    )  # fmt: skip
                self._client = Client(self._cluster)
            self._client.wait_for_workers(1, timeout=CONNECT_TIMEOUT_S)
        except (OSError, TimeoutError) as exc:  # no scheduler there, or no worker came
            self.close()
            where = f"--scheduler {self.scheduler}" if self.scheduler else "--backend dask"
            raise BackendError(f"{where}: no dask cluster to run on ({exc})") from None
        self.check_code(code_hash())

    def check_code(self, mine: str) -> None:
        """BackendError (and the pool closed) unless every worker's code_hash() is ``mine``."""
        try:
            theirs = self._client.run(code_hash)
        except Exception as exc:  # a worker without ehbench cannot unpickle code_hash
            self.close()
            raise BackendError(
                f"dask workers cannot run ehbench ({exc}); install it on every node"
            ) from None
        bad = sorted(addr for addr, h in theirs.items() if h != mine)
        if bad:
            self.close()
            raise BackendError(
                f"dask worker {bad[0]} runs other ehbench code than this process "
                f"({len(bad)} of {len(theirs)} workers); install the same version on every node"
            )

    def workers(self) -> int:
        """Tasks the cluster runs at once: the sum of its workers' threads."""
        return max(1, sum(self.client.nthreads().values()))

    def stream(
        self,
        fn: Callable[..., Any],
        tasks: Iterable[tuple[Any, ...]],
        started: Callable[[Callable[[], None]], None] | None = None,
    ) -> Generator[Any, None, None]:
        """``fn(*task)`` for each task on the cluster, results as they finish (unordered),
        at most two tasks per worker in flight (``started``: :func:`windowed`). Closing
        the generator cancels the rest."""
        from distributed import wait

        def wait_any(pending: list[Any], timeout: float) -> None:
            with contextlib.suppress(TimeoutError):
                wait(pending, timeout=timeout, return_when="FIRST_COMPLETED")

        client = self.client
        yield from windowed(
            lambda *task: client.submit(fn, *task, pure=False), wait_any, tasks,
            2 * self.workers(), started,
        )  # fmt: skip

    def close(self) -> None:
        """Close the client and the local cluster (if this pool started them)."""
        client, cluster = self._client, self._cluster
        self._client = self._cluster = None
        with warnings.catch_warnings():  # closing a cluster with tasks in flight is noisy
            warnings.simplefilter("ignore")
            if client is not None:
                client.close()
            if cluster is not None:
                cluster.close()


@contextlib.contextmanager
def _sigint_ignored() -> Iterator[None]:
    """SIGINT ignored meanwhile (in the main thread), so that processes started inherit it."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    old = signal.signal(signal.SIGINT, signal.SIG_IGN)
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, old)


class Interrupts:
    """Ctrl-C (SIGINT) and SIGTERM deferred while results stream in from a pool: the handler
    only remembers the signal, and :meth:`check` raises KeyboardInterrupt where the stream
    polls. Raised from the handler itself, the exception would land wherever the main thread
    happens to be, for instance in a weak-reference callback of the distributed client, where
    Python prints it as "Exception ignored in ..." with a traceback and drops it. Outside the
    main thread (where handlers cannot be set) nothing is deferred."""

    SIGNALS = (signal.SIGINT, signal.SIGTERM)

    def __init__(self) -> None:
        self.seen = False
        self._old: dict[int, Any] = {}

    def check(self) -> None:
        """KeyboardInterrupt if a signal came since the start."""
        if self.seen:
            raise KeyboardInterrupt

    def _remember(self, signum: int, frame: Any) -> None:
        self.seen = True

    def __enter__(self) -> Interrupts:
        if threading.current_thread() is threading.main_thread():
            for sig in self.SIGNALS:
                if callable(signal.getsignal(sig)):  # ignored or default ones stay as they are
                    self._old[sig] = signal.signal(sig, self._remember)
        return self

    def __exit__(self, *exc: object) -> None:
        for sig, old in self._old.items():
            signal.signal(sig, old)


POLL_S = 0.1  #: longest wait for a result before looking for a Ctrl-C [s]


def windowed(
    submit: Callable[..., Any],
    wait_any: Callable[[list[Any], float], None],
    tasks: Iterable[tuple[Any, ...]],
    window: int,
    started: Callable[[Callable[[], None]], None] | None = None,
    cancel: bool = True,
) -> Generator[Any, None, None]:
    """Results of ``submit(*task)`` futures as they finish, at most ``window`` in flight.
    ``wait_any(pending, timeout)`` returns when one is done or the timeout passed. A Ctrl-C
    is raised as KeyboardInterrupt between waits (:class:`Interrupts`); a task's exception
    is raised at its result; closing the generator cancels the futures not yet done
    (unless not ``cancel``: the caller stops them otherwise).
    ``started(check)``, if given, is called once, as soon as the first tasks are submitted
    (the caller's work while they run: the rest of a study's expansion); ``check()``
    raises the KeyboardInterrupt of a Ctrl-C that came meanwhile. An exception of
    ``started`` ends the stream once the tasks in flight have ended (their results
    dropped; nothing cancelled, the pool left as it was), unless a Ctrl-C comes first."""
    queue = iter(tasks)
    pending: list[Any] = []
    with Interrupts() as ctrl_c:
        try:
            while True:
                ctrl_c.check()
                pending.extend(submit(*t) for t in itertools.islice(queue, window - len(pending)))
                if started is not None:
                    call, started = started, None
                    try:
                        call(ctrl_c.check)
                    except Exception:
                        while pending:  # let them end: cancelling is the pool's stop
                            ctrl_c.check()
                            wait_any(pending, POLL_S)
                            pending = [f for f in pending if not f.done()]
                        raise
                    continue  # the window again: tasks may have become known meanwhile
                if not pending:
                    return
                wait_any(pending, POLL_S)
                done = [f for f in pending if f.done()]
                for f in done:
                    pending.remove(f)
                    ctrl_c.check()
                    yield f.result()
        finally:
            for f in pending if cancel else ():
                f.cancel()


@contextlib.contextmanager
def open_pool(name: str, scheduler: str = "", n_jobs: int = 0) -> Iterator[DaskPool | None]:
    """The pool of a run: None for loky (the runner schedules on this machine), else a
    :class:`DaskPool` (started lazily, closed at the end)."""
    check(name, scheduler)
    if name == "loky":
        yield None
        return
    pool = DaskPool(scheduler, n_jobs)
    try:
        yield pool
    except BaseException:
        with Interrupts():  # a second Ctrl-C while closing is the same stop
            pool.close()
        raise
    with Interrupts() as ctrl_c:
        pool.close()
    ctrl_c.check()
