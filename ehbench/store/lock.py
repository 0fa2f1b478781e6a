"""The lock on an output: one ``ehbench run`` (or ``ehbench analyse``) writes it at a time."""

from __future__ import annotations

import contextlib
import fcntl
import json
import os
import socket
from collections.abc import Iterator
from pathlib import Path

from ehbench.core.clock import now_iso
from ehbench.store.layout import LockedError, lock_path


@contextlib.contextmanager
def lock(out: Path) -> Iterator[None]:
    """Hold ``<out>.lock`` for the duration; LockedError if another live process holds it.

    The lock is an ``flock`` on the file, which the kernel releases when its holder dies,
    so a lock file left by a killed run is stale by construction and is taken over. The
    file records pid, host and start time for the message.
    """
    path = lock_path(out)
    fd = _acquire(path)
    try:
        info = {"pid": os.getpid(), "host": socket.gethostname(), "since": now_iso()}
        os.ftruncate(fd, 0)
        os.write(fd, json.dumps(info).encode())
        yield
    finally:
        with contextlib.suppress(FileNotFoundError):
            path.unlink()  # while still holding it, so no one locks a file we then delete
        os.close(fd)


def _acquire(path: Path) -> int:
    while True:
        fd = os.open(path, os.O_RDWR | os.O_CREAT, 0o644)
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            holder = _lock_holder(fd)
            os.close(fd)
            raise LockedError(
                f"{path.with_suffix('')}: in use by another ehbench run "
                f"({holder}); wait for it or use another -o"
            ) from None
        try:
            same = os.fstat(fd).st_ino == os.stat(path).st_ino
        except FileNotFoundError:
            same = False
        if same:
            return fd
        os.close(fd)  # its holder removed it as we opened it: take the new one


def lock_holder(out: Path) -> str | None:
    """'pid N on HOST since T' if the lock file names a live process of this host, else None.

    Reads only (no flock), so it never gets in the way of a run that is starting."""
    path = lock_path(out)
    try:
        info = json.loads(path.read_text() or "{}")
        pid, host = int(info["pid"]), info["host"]
    except (OSError, ValueError, KeyError, TypeError):
        return None
    if host != socket.gethostname():
        return f"pid {pid} on {host} since {info.get('since')}"
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return None  # a killed run's stale lock file
    except PermissionError:
        pass
    return f"pid {pid} on {host} since {info.get('since')}"


def _lock_holder(fd: int) -> str:
    try:
        info = json.loads(os.pread(fd, 4096, 0) or b"{}")
        return f"pid {info['pid']} on {info['host']} since {info['since']}"
    except (ValueError, KeyError, OSError):
        return "pid unknown"
