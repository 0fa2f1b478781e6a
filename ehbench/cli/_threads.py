"""One BLAS/OpenMP thread in the command's process, set before numpy is first imported (this
module is the first that :mod:`ehbench.cli` imports), as in the workers (loky's env, the
fork server's preload, dask's nanny): a BLAS library started with more threads gives other
last bits in LAPACK (scipy's Radau, the reference integrator) even when limited to one at
run time, so that ``-j 1`` and ``-j 2`` would differ in those runs."""

import os

for _name in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ[_name] = "1"
