"""Checksums of committed results files, so that external damage is found before any HDF5
call (libhdf5 can fail on a damaged file, or loop forever inside a damaged global heap).

Each commit records the SHA-256 of the file it renames into place in a sidecar
``<file>.sum`` (one line of JSON: the algorithm and the accepted ``[digest, size]`` pairs),
written atomically in two steps around the rename: before it, the sidecar accepts the new
file and the current one; after it, the new one alone. A process killed at any moment leaves
a sidecar that accepts the file in place. Readers call :func:`verify` first: a file whose
bytes do not match is a :class:`~ehbench.store.layout.ResultsError` ``damaged results file
<path>: checksum mismatch (...)``; a file without a sidecar (written before checksums, or
copied without it) is read as before. A verified file is remembered by its size, mtime and
inode (and its sidecar's), so repeated reads in one process hash it once.

Cost (``docs/results-format.md``): SHA-256 runs at about 0.5 to 2 GB/s on one core; a commit
hashes the file it has just written (in the page cache).
"""

from __future__ import annotations

import hashlib
import json
import os
from pathlib import Path
from typing import Any

from ehbench.store.layout import ResultsError, beside

ALGORITHM = "sha256"
SUFFIX = ".sum"
_BLOCK = 1 << 20  # bytes read at a time
_KEEP = 3  # accepted versions at most (the new one and those a kill may have left)
_verified: dict[str, tuple[Any, Any]] = {}  # resolved path -> (file stat key, sidecar's)


def sidecar_path(out: Path) -> Path:
    """``<out>.sum``, the checksum sidecar of a results file."""
    return beside(out, SUFFIX)


def file_digest(path: Path) -> tuple[str, int]:
    """(hex SHA-256, size [bytes]) of a file's bytes."""
    h = hashlib.new(ALGORITHM)
    size = 0
    with open(path, "rb") as fh:
        while block := fh.read(_BLOCK):
            h.update(block)
            size += len(block)
    return h.hexdigest(), size


def _read_sidecar(path: Path) -> list[tuple[str, int]]:
    """The accepted (digest, size) pairs of a sidecar; ResultsError if it cannot be read."""
    try:
        doc = json.loads(path.read_text())
        if doc["algorithm"] != ALGORITHM:
            raise ValueError(doc["algorithm"])
        accepted = [(str(d), int(n)) for d, n in doc["accepted"]]
        if not accepted:
            raise ValueError("no accepted version")
        return accepted
    except (OSError, ValueError, KeyError, TypeError) as exc:
        raise ResultsError(
            f"{path}: damaged checksum file ({type(exc).__name__}: {exc}); expected "
            f'{{"algorithm": "{ALGORITHM}", "accepted": [[digest, size], ...]}}'
        ) from None


def _write_sidecar(out: Path, accepted: list[tuple[str, int]]) -> None:
    """The sidecar of ``out`` accepting ``accepted``, put in place atomically."""
    path, tmp = sidecar_path(out), beside(out, SUFFIX + ".tmp", hidden=True)
    text = json.dumps({"algorithm": ALGORITHM, "accepted": [list(a) for a in accepted]})
    with open(tmp, "w") as fh:
        fh.write(text + "\n")
        fh.flush()
        os.fsync(fh.fileno())
    os.replace(tmp, path)


def stage(out: Path, new: tuple[str, int]) -> None:
    """Before ``out`` is replaced: a sidecar accepting the new file and the current one."""
    path = sidecar_path(out)
    try:
        current = _read_sidecar(path) if path.exists() else []
    except ResultsError:
        current = []  # a damaged sidecar is replaced by the new one
    accepted = list(dict.fromkeys([new, *current]))[:_KEEP]
    _write_sidecar(out, accepted)


def settle(out: Path, new: tuple[str, int]) -> None:
    """After ``out`` was replaced (and its directory fsynced): a sidecar of the new file."""
    _write_sidecar(out, [new])
    _verified.pop(str(Path(out).resolve()), None)


def _stat_key(path: Path) -> tuple[int, int, int, int]:
    st = path.stat()
    return st.st_size, st.st_mtime_ns, st.st_ino, st.st_dev


def verify(path: Path) -> bool:
    """Check a results file against its sidecar before anything else reads it.

    Returns True if it was checked (now or earlier in this process, unchanged since), False
    if it has no sidecar. Raises ResultsError ``damaged results file <path>: checksum
    mismatch (...)`` if its bytes differ from every accepted version."""
    path = Path(path)
    side = sidecar_path(path)
    if not side.exists():
        return False
    key = (_stat_key(path), _stat_key(side))
    name = str(path.resolve())
    if _verified.get(name) == key:
        return True
    accepted = _read_sidecar(side)
    size = key[0][0]
    if size not in {n for _, n in accepted}:
        raise ResultsError(
            f"damaged results file {path}: checksum mismatch (size {size} bytes, recorded "
            f"{accepted[0][1]} in {side.name})"
        )
    digest = file_digest(path)
    if digest not in accepted:
        raise ResultsError(
            f"damaged results file {path}: checksum mismatch ({ALGORITHM} {digest[0][:12]}..., "
            f"recorded {accepted[0][0][:12]}... in {side.name})"
        )
    _verified[name] = key
    return True


_GCOL = b"GCOL"  # signature of an HDF5 global heap collection
_GCOL_MIN = 4096  # the smallest collection libhdf5 writes [bytes]


def _heap_damage(data: Any, off: int) -> str | None:
    """What is wrong with the global heap collection at ``off``, None if it is sound or is
    not a collection (a chance match of the signature inside compressed data)."""
    size = int.from_bytes(data[off + 8 : off + 16], "little")
    if data[off + 4] != 1 or data[off + 5 : off + 8] != b"\0\0\0" or size < _GCOL_MIN:
        return None
    end = off + size
    if end > len(data):
        return f"global heap collection at byte {off} runs past the end of the file"
    pos = off + 16
    while pos + 16 <= end:
        index = int.from_bytes(data[pos : pos + 2], "little")
        n = int.from_bytes(data[pos + 8 : pos + 16], "little")
        if index == 0:  # the free space, the last object: its size reaches the end
            return None if n == end - pos else f"bad free space in the global heap at byte {pos}"
        pos += 16 + -(-n // 8) * 8
    return None if pos <= end else f"global heap object past its collection at byte {off}"


def damaged_heaps(path: Path) -> list[tuple[int, str]]:
    """(byte offset, problem) of every global heap collection of an HDF5 file that is
    damaged in a way that makes libhdf5 loop forever (a free-space object that does not reach
    the end of its collection, an object past it); a structural scan, no HDF5 call."""
    import mmap

    found: list[tuple[int, str]] = []
    with open(path, "rb") as fh:
        if os.fstat(fh.fileno()).st_size == 0:
            return found
        with mmap.mmap(fh.fileno(), 0, access=mmap.ACCESS_READ) as data:
            off = data.find(_GCOL)
            while off >= 0:
                problem = _heap_damage(data, off) if off + 16 <= len(data) else None
                if problem:
                    found.append((off, problem))
                off = data.find(_GCOL, off + 1)
    return found


def check_heaps(path: Path) -> None:
    """ResultsError if a global heap collection of an HDF5 file is damaged in a way that
    makes libhdf5 loop forever (:func:`damaged_heaps`); for the files that have no checksum
    sidecar."""
    found = damaged_heaps(path)
    if found:
        raise ResultsError(f"damaged results file {path}: {found[0][1]}")
