"""Imported once by the fork server of the loky workers (:mod:`ehbench.study.loky_stream`):
what every worker needs before its first case, so that each worker forked from the server
starts with it in memory instead of importing it (about 0.5 s) and loading numba's lowering
registries (about 0.3-0.5 s), each on its own.

Single-threaded BLAS and OpenMP are set here, before numpy is imported, for the workers
inherit the server's environment (a forked worker cannot take loky's ``env``).
"""

import os

for _name in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ[_name] = "1"

import joblib.externals.loky  # noqa: E402, F401 - the worker's own machinery
from numba.core.registry import cpu_target  # noqa: E402

import ehbench.study.loky_stream  # noqa: E402, F401 - warm_up
import ehbench.study.runner  # noqa: E402, F401 - run_chunk and what it imports

cpu_target.target_context.refresh()  # numba's load_additional_registries, done once here
