"""How the loky workers of this machine start, decided without importing joblib or the
compiler: from a fork server that preloads :mod:`ehbench.study.worker_preload`, or loky's
own way (a fresh interpreter per worker); see :mod:`ehbench.study.loky_stream`.

The ``ehbench`` script (:mod:`ehbench.__main__`) calls :func:`start_server` before it
imports its command line when its arguments ask for a ``run`` on loky workers, and
``ehbench run`` calls it again first thing (before joblib, h5py and the compiler are
imported), so that the server's preload runs on the other core while this process imports,
reads and expands.
"""

from __future__ import annotations

import multiprocessing
import os
import sys
from typing import Any

START_ENV = "EHBENCH_WORKER_START"  #: "forkserver", "loky", or unset (see loky_stream)
PRELOAD = "ehbench.study.worker_preload"  #: what the fork server imports for its workers
_owned = {"process": False}  # set by start_server: ehbench run owns this process


def context() -> Any:
    """The multiprocessing context of the workers: a fork server preloading PRELOAD, or
    None (loky's own start method: a fresh interpreter per worker); see the doc of
    :mod:`ehbench.study.loky_stream`."""
    method = os.environ.get(START_ENV, "")
    wanted = method == "forkserver" or (
        method != "loky" and _owned["process"] and sys.platform.startswith("linux")
    )
    if not wanted or "forkserver" not in multiprocessing.get_all_start_methods():
        return None
    ctx = multiprocessing.get_context("forkserver")
    ctx.set_forkserver_preload([PRELOAD])
    return ctx


def start_server() -> None:
    """Called by the ``ehbench`` script and ``ehbench run`` first thing when they may use
    loky workers (a second call finds the server running): the command owns this process,
    so its workers may come from the fork server (:func:`context`), which starts now: its
    preload (about 0.9 s of CPU on another core) then runs while this process imports,
    reads and expands the spec instead of after it. If the run then stays
    in this process, the idle server exits with it."""
    _owned["process"] = True
    if context() is not None:
        from multiprocessing import forkserver

        forkserver.ensure_running()
