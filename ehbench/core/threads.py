"""One BLAS/OpenMP thread: the environment every process that runs cases starts its
numerical libraries with (loky's workers through loky's ``env``, the fork server's preload,
the command's own process; dask's nanny sets the same). A BLAS library started with more
threads gives other last bits in LAPACK (scipy's Radau, the reference integrator) even when
limited to one at run time, so that a run's bits would depend on where it ran."""

import os

#: the variables and their value
ONE_THREAD = {name: "1" for name in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS")}


def one_thread() -> None:
    """Set ONE_THREAD in this process's environment (before numpy is first imported)."""
    os.environ.update(ONE_THREAD)
