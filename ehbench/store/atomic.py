"""The one rule by which the store changes a file: a new version is built beside it, fsynced
and renamed into place (``os.replace``, atomic), then the directory is fsynced. A process
killed at any moment leaves either the old file or the new one, never a torn one."""

from __future__ import annotations

import contextlib
import os
import shutil
from collections.abc import Iterator
from pathlib import Path


def fsync_path(path: Path) -> None:
    """fsync a file or a directory by its path."""
    fd = os.open(path, os.O_RDONLY)
    try:
        os.fsync(fd)
    finally:
        os.close(fd)


def put_in_place(tmp: Path, out: Path) -> None:
    """Make the finished ``tmp`` durable and rename it over ``out``."""
    fsync_path(tmp)
    os.replace(tmp, out)
    fsync_path(Path(out).parent)


@contextlib.contextmanager
def replace_atomically(out: Path, tmp: Path, copy: bool = False) -> Iterator[Path]:
    """Yield ``tmp`` (a byte copy of ``out`` if ``copy``, else absent) to edit; when the block
    ends without an error it is put in place over ``out``; it is removed in any case."""
    tmp.unlink(missing_ok=True)
    try:
        if copy:
            shutil.copyfile(out, tmp)
        yield tmp
        put_in_place(tmp, out)
    finally:
        tmp.unlink(missing_ok=True)
