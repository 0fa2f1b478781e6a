"""The ``ehbench`` script and ``python -m ehbench``: the command line of :mod:`ehbench.cli`.

Before it imports the command line (typer, click and the command modules: 0.2-0.3 s), it
reads from the arguments whether they ask for a ``run`` on loky workers
(:func:`wants_workers`) and if so starts the workers' fork server at once
(:func:`ehbench.study.worker_start.start_server`), so that the server's preload (numpy,
scipy, the compiler and its registries: about 0.9 s of CPU on the other core) begins that much
earlier. ``ehbench run`` itself calls ``start_server`` again, which then finds the server
running; with arguments this reading does not recognise, the server starts there, as it
did before.

When the command has ended (returned or raised, ``SystemExit`` included), the objects
still alive are frozen out of the garbage collector (:func:`gc.freeze`). A process that
has loaded the compiler's registries (every command that simulates) holds about 10^5
objects the collector tracks, and the interpreter's shutdown spent about 0.3 s collecting
and finalising them at every exit; frozen, they go with the process, and the exit takes
about 0.03 s (``docs/performance.md``). Still done: the exit handlers (loky's and
concurrent.futures' thread shutdowns; the ``atexit`` ones: multiprocessing's, logging's,
h5py's), the finalisers of objects freed by their reference counts, and the flush of the
standard streams. No longer done: the finalisers of objects in reference cycles. ehbench
closes the files it writes (results, journal, checksums) before its command returns, and
the HDF5 library closes any file left open at exit.
"""

from __future__ import annotations

import gc
import sys
from collections.abc import Sequence
from typing import Any


def _last(args: Sequence[str], names: tuple[str, ...]) -> str | None:
    """The value of the last of the options ``names`` (``-j N``, ``-jN``, ``--jobs N``,
    ``--jobs=N``) among ``args``: the last one given wins, as in click; ``""`` for an option
    with nothing after it; None if none is given. A plain reading: a token that is the value
    of another option (``--set -j2``) or combined short flags (``-qj1``) are read otherwise
    than click reads them, which costs nothing (see :func:`wants_workers`)."""
    value = None
    for k, tok in enumerate(args):
        if tok in names:
            value = args[k + 1] if k + 1 < len(args) else ""
        for name in names:
            if name.startswith("--") and tok.startswith(name + "="):
                value = tok[len(name) + 1 :]
            elif not name.startswith("--") and tok.startswith(name) and len(tok) > len(name):
                value = tok[len(name) :]
    return value


def wants_workers(argv: Sequence[str]) -> bool:
    """Whether ``ehbench <argv>`` is a ``run`` that may use loky workers: the condition
    under which :func:`ehbench.cli.studies.run` starts the fork server (backend ``loky``
    and ``-j`` not 1), read plainly (:func:`_last`). False whenever the arguments are not
    plain (a help request, a ``-j`` that is not an integer, a ``--``): the command then
    decides, as before. A misreading is harmless: a wrong True starts a server that idles
    (about a second of CPU on the other core; ``-j 1`` and dask runs make no loky pool), a
    wrong False leaves the start to ``ehbench run``, 0.2-0.3 s later."""
    if not argv or argv[0] != "run":
        return False
    args = list(argv[1:])
    if "--" in args or "-h" in args or "--help" in args:  # not a plain run
        return False
    jobs = _last(args, ("-j", "--jobs"))
    backend = _last(args, ("--backend",))
    try:
        n = 0 if jobs is None else int(jobs)
    except ValueError:
        return False
    return n != 1 and (backend is None or backend == "loky")


def main() -> Any:
    """Console entry point: one BLAS thread set (the fork server inherits this process's
    environment, as the workers do), the fork server started if the arguments ask for
    workers, then the command line; when it has ended, the objects left frozen out of the
    collector for a quick exit (see the module doc)."""
    from ehbench.core.threads import one_thread

    one_thread()
    if wants_workers(sys.argv[1:]):
        from ehbench.study.worker_start import start_server

        start_server()
    try:
        from ehbench.cli import main as cli_main

        return cli_main()
    finally:
        gc.freeze()  # the interpreter's shutdown collections then skip them


if __name__ == "__main__":
    raise SystemExit(main())
