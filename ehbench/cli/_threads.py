"""One BLAS/OpenMP thread in the command's process (:mod:`ehbench.core.threads`), set before
numpy is first imported: this module is the first that :mod:`ehbench.cli` imports."""

from ehbench.core.threads import one_thread

one_thread()
