"""Imported once by the fork server of the loky workers (:mod:`ehbench.study.loky_stream`):
what every worker needs before its first case, so that each worker forked from the server
starts with it in memory instead of importing it (about 0.5 s) and loading numba's lowering
registries (about 0.3-0.5 s), each on its own.

Single-threaded BLAS and OpenMP are set here, before numpy is imported, for the workers
inherit the server's environment (a forked worker cannot take loky's ``env``). And, as
loky's own workers, a worker forked from this server does not run the parent's main
module (multiprocessing would: a script without an ``if __name__ == "__main__"`` guard
would start its study again in every worker, and the console script would import the
command line in each): the tasks reach the workers through loky's cloudpickle, which
needs no main module.
"""

import multiprocessing.spawn

from ehbench.core.threads import one_thread

one_thread()  # before numpy is imported (ehbench.core.threads)


def _no_main(_: str) -> None:
    """A worker's stand-in for multiprocessing's re-import of the parent's main module."""


multiprocessing.spawn._fixup_main_from_path = _no_main  # type: ignore[attr-defined]
multiprocessing.spawn._fixup_main_from_name = _no_main  # type: ignore[attr-defined]

import joblib.externals.loky  # noqa: E402, F401 - the worker's own machinery
from numba.core.registry import cpu_target  # noqa: E402

import ehbench.study.loky_stream  # noqa: E402, F401 - warm_up
import ehbench.study.runner  # noqa: E402, F401 - run_chunk and what it imports

cpu_target.target_context.refresh()  # numba's load_additional_registries, done once here
