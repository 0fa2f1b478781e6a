"""How the loky workers start (ehbench.study.loky_stream): forked from a fork server that
preloaded what a chunk needs (POSIX), or each a fresh interpreter with
EHBENCH_WORKER_START=loky; the results are bitwise those of one process either way
(tests/test_backends.py and tests/test_runner.py run -j 2 through the default)."""

from __future__ import annotations

import multiprocessing
import os
import sys

import pytest

from ehbench.study import loky_stream


def _origin() -> tuple[int, bool, str]:
    """In a worker: its parent's pid, whether numba's lowering registries were already
    loaded, and BLAS's thread setting."""
    return os.getppid(), "numba.np.arraymath" in sys.modules, os.environ.get("OMP_NUM_THREADS", "")


@pytest.mark.skipif(
    "forkserver" not in multiprocessing.get_all_start_methods(), reason="no fork server"
)
def test_workers_are_forked_from_a_preloaded_server():
    assert loky_stream._context() is not None
    executor = loky_stream._executor(2)
    ppid, preloaded, omp = executor.submit(_origin).result(timeout=120)
    assert ppid != os.getpid()  # a child of the fork server, not of this process
    assert preloaded and omp == "1"


def test_the_start_method_can_be_loky(monkeypatch):
    monkeypatch.setenv(loky_stream.START_ENV, "loky")
    assert loky_stream._context.__wrapped__() is None
    monkeypatch.setenv(loky_stream.START_ENV, "forkserver")
    ctx = loky_stream._context.__wrapped__()
    assert ctx is None or ctx.get_start_method() == "forkserver"
