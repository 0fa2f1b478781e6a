"""The one rule by which the store changes a file: a new version is built beside it, fsynced
and renamed into place (``os.replace``, atomic), then the directory is fsynced. A process
killed at any moment leaves either the old file or the new one, never a torn one.

A results file's checksum sidecar (:mod:`ehbench.store.checksum`) is kept in step with it
here: a commit records one, and any later replacement of a file that has one updates it."""

from __future__ import annotations

import contextlib
import os
import shutil
import threading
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


def _fsync_into(path: Path, errors: list[BaseException]) -> None:
    """:func:`fsync_path` in a thread: its error kept for the caller to raise."""
    try:
        fsync_path(path)
    except BaseException as exc:  # noqa: BLE001 - raised again by the thread's owner
        errors.append(exc)


def put_in_place(tmp: Path, out: Path, record: bool | None = None) -> None:
    """Make the finished ``tmp`` durable and rename it over ``out``.

    The checksum of a recorded file is computed and its sidecar staged while the file's
    fsync runs (in a thread: the wait for the disk releases the GIL, and so does hashing);
    the rename waits for both.

    ``record``: True records the checksum of the new file in ``out``'s sidecar (a commit),
    None does so if ``out`` has a sidecar already, False never (the journal)."""
    out = Path(out)
    if record is None:
        record = checksum.sidecar_path(out).exists()
    if record:  # hashed (from the page cache) and staged while the file goes to the disk
        flush = threading.Thread(target=_fsync_into, args=(tmp, errors := []))
        flush.start()
        try:
            new = checksum.file_digest(tmp)
            checksum.stage(out, new)
        finally:
            flush.join()
        if errors:
            raise errors[0]
    else:
        new = None
        fsync_path(tmp)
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
