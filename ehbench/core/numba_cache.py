"""Numba cache keyed by the compiled source, so an edited module never runs stale code.

Numba invalidates a cached function only when its *own* file changes; a kernel that inlines
functions from other modules (the closed loop calls the rig model and every controller) would
keep running the old code after those modules change. The cache therefore lives in a
sub-directory named by a hash of every ``ehbench/**/*.py`` that uses numba (an edit to the
CLI or the store does not recompile the kernels). It must run before numba compiles
anything, so ``ehbench/__init__.py`` calls :func:`configure` first. It does not import numba
(``import ehbench`` stays cheap): numba reads ``NUMBA_CACHE_DIR`` when it is first imported,
and only a numba imported before ehbench needs ``numba.config.CACHE_DIR`` set as well.

The first compile takes about 10 s; :func:`announce_compile` prints one line on stderr (a
terminal) about it, at most once per process and never in a worker (:func:`silence`), when
the simulator finds its cache for the current source hash empty
(:func:`ehbench.sim.simulate.compile_notice`).
"""

from __future__ import annotations

import hashlib
import os
import sys
from pathlib import Path


def source_hash(root: Path) -> str:
    """SHA-256 (16 hex digits) of the package's numba-using sources, in path order."""
    h = hashlib.sha256()
    for path in sorted(root.rglob("*.py")):
        text = path.read_bytes()
        if b"numba" not in text or path.name == "numba_cache.py":
            continue
        h.update(str(path.relative_to(root)).encode())
        h.update(text)
    return h.hexdigest()[:16]


def configure() -> str:
    """Point numba's cache at ``$NUMBA_CACHE_DIR/<source hash>`` (or a per-user default)."""
    base = os.environ.get("NUMBA_CACHE_DIR") or str(Path.home() / ".cache" / "ehbench" / "numba")
    digest = source_hash(Path(__file__).resolve().parents[1])
    if Path(base).name == digest:  # already configured (a child process inherits it)
        return base
    target = str(Path(base) / digest)
    os.environ["NUMBA_CACHE_DIR"] = target
    numba = sys.modules.get("numba")
    if numba is not None:  # imported before ehbench: it has read the variable already
        numba.config.CACHE_DIR = target
    return target


NOTICE = "ehbench: compiling the simulator once (about 10 s; cached afterwards)"
_said = False  # the notice was printed (or silenced) in this process


def silence() -> None:
    """No compile notice in this process (a worker: the parent says it once)."""
    global _said
    _said = True


def announce_compile() -> None:
    """Print :data:`NOTICE` on stderr, once per process (none after :func:`silence`), if
    stderr is a terminal; ``EHBENCH_COMPILE_NOTICE=1`` prints it anyway, ``=0`` never (so
    that captured stderr, in tests and pipelines, holds only what a command reports)."""
    global _said
    if _said:
        return
    _said = True
    wanted = os.environ.get("EHBENCH_COMPILE_NOTICE", "")
    if wanted == "1" or (wanted != "0" and sys.stderr.isatty()):
        print(NOTICE, file=sys.stderr, flush=True)
