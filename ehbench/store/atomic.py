"""The one rule by which the store changes a file: a new version is built beside it, fsynced
and renamed into place (``os.replace``, atomic), then the directory is fsynced. A process
killed at any moment leaves either the old file or the new one, never a torn one.

A results file's checksum sidecar (:mod:`ehbench.store.checksum`) is kept in step with it
here: a commit records one, and any later replacement of a file that has one updates it."""

from __future__ import annotations

import contextlib
import os
import shutil
from collections.abc import Iterator
from pathlib import Path

from ehbench.store import checksum


def fsync_path(path: Path) -> None:
    """fsync a file or a directory by its path."""
    fd = os.open(path, os.O_RDONLY)
    try:
        os.fsync(fd)
    finally:
        os.close(fd)


def put_in_place(tmp: Path, out: Path, record: bool | None = None) -> None:
    """Make the finished ``tmp`` durable and rename it over ``out``.

    ``record``: True records the checksum of the new file in ``out``'s sidecar (a commit),
    None does so if ``out`` has a sidecar already, False never (the journal)."""
    out = Path(out)
    fsync_path(tmp)
    if record is None:
        record = checksum.sidecar_path(out).exists()
    new = checksum.file_digest(tmp) if record else None
    if new is not None:
        checksum.stage(out, new)
    os.replace(tmp, out)
    fsync_path(out.parent)
    if new is not None:
        checksum.settle(out, new)


@contextlib.contextmanager
def replace_atomically(
    out: Path, tmp: Path, copy: bool = False, record: bool | None = None
) -> Iterator[Path]:
    """Yield ``tmp`` (a byte copy of ``out`` if ``copy``, verified first against its
    checksum) to edit; when the block ends without an error it is put in place over ``out``
    (``record``: see :func:`put_in_place`); it is removed in any case."""
    tmp.unlink(missing_ok=True)
    try:
        if copy:
            checksum.verify(out)  # damage is not copied and blessed with a new checksum
            shutil.copyfile(out, tmp)
        yield tmp
        put_in_place(tmp, out, record)
    finally:
        tmp.unlink(missing_ok=True)
