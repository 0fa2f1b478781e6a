"""The journal: the runs finished since the last commit, appended beside the results file.

Runs that finish between commits are appended to ``<out>.journal`` (length-prefixed,
CRC-checked records); a process killed at any moment leaves the journal readable up to its
last whole record, and the next ``ehbench run`` commits it before it goes on.
"""

from __future__ import annotations

import dataclasses
import json
import os
import struct
import zlib
from pathlib import Path
from typing import Any

import numpy as np

from ehbench.store.atomic import replace_atomically
from ehbench.store.layout import ResultsError, beside, journal_path
from ehbench.store.records import PackedTrace, RunResult

_MAGIC = b"EHJ1"
_FRAME = struct.Struct("<4sIII")  # magic, meta length, payload length, crc32


def _encode(result: RunResult) -> tuple[bytes, bytes]:
    meta: dict[str, Any] = {
        f.name: getattr(result, f.name)
        for f in dataclasses.fields(result)
        if f.name not in ("metrics", "trace")
    }
    meta["n_metrics"] = len(result.metrics)
    payload = [np.asarray(result.metrics, dtype="<f8").tobytes()]
    if result.trace is not None:
        t = result.trace
        meta["trace"] = {
            **t.describe(),
            "chunk_len": t.chunk_len,
            "sizes": [len(c) for c in t.chunks],
        }
        payload += list(t.chunks)
    return json.dumps(meta).encode(), b"".join(payload)


def _decode(meta_bytes: bytes, payload: bytes) -> RunResult:
    meta = json.loads(meta_bytes)
    n_m = meta.pop("n_metrics")
    metrics = tuple(float(v) for v in np.frombuffer(payload[: 8 * n_m], dtype="<f8"))
    tmeta, trace = meta.pop("trace", None), None
    if tmeta is not None:
        chunks, pos = [], 8 * n_m
        for size in tmeta.pop("sizes"):
            chunks.append(payload[pos : pos + size])
            pos += size
        trace = PackedTrace(channels=tuple(tmeta.pop("channels")), chunks=tuple(chunks), **tmeta)
    return RunResult(metrics=metrics, trace=trace, **meta)


class Journal:
    """Append-only log of the runs finished since the last commit, next to the results file.

    A record is ``magic, len(meta), len(payload), crc32`` then the JSON meta and the payload
    (metrics as float64, then the compressed trace chunks). Reading stops at the first
    incomplete or corrupt record, which only a kill during an append can leave, at the end.
    """

    def __init__(self, path: Path, header: dict[str, Any], index: dict[str, int]) -> None:
        self.path = path
        self.header = header
        self.index = index  # run_id -> offset of its record
        self._fh = open(path, "ab")  # noqa: SIM115 - closed by close()

    @staticmethod
    def path_for(out: Path) -> Path:
        return journal_path(out)

    @classmethod
    def create(cls, out: Path, header: dict[str, Any]) -> Journal:
        """A new, empty journal holding ``header`` (the session it belongs to)."""
        path = cls.path_for(out)
        _write_header(path, header)
        return cls(path, header, {})

    @classmethod
    def recover(cls, out: Path) -> Journal | None:
        """The journal left by an interrupted run (torn tail cut off), or None."""
        path = cls.path_for(out)
        if not path.exists():
            return None
        header, index, end = _scan(path)
        if header is None:
            path.unlink()
            return None
        with open(path, "r+b") as fh:
            fh.truncate(end)
        return cls(path, header, index)

    def append(self, result: RunResult) -> None:
        """Write one record and hand it to the OS (survives the death of this process)."""
        meta, payload = _encode(result)
        offset = self._fh.tell()
        self._fh.write(_frame(meta, payload))
        self._fh.flush()
        self.index[result.run_id] = offset

    def read(self, run_id: str) -> RunResult:
        with open(self.path, "rb") as fh:
            fh.seek(self.index[run_id])
            rec = _read_record(fh)
        if rec is None:
            raise ResultsError(f"{self.path}: record of run {run_id} is damaged")
        return _decode(*rec)

    def sync(self) -> None:
        self._fh.flush()
        os.fsync(self._fh.fileno())

    def reset(self) -> None:
        """Drop every record (they are committed), keep the header.

        Needs no :meth:`sync` before it: the records are in the results file a commit has
        made durable (fsynced, renamed, directory fsynced) before it is called, and the
        header-only journal replaces this one atomically. A crash before the rename leaves
        this journal, whole or cut at a torn record (read up to it), whose runs the next
        run commits again, with the same results; after it, the header alone."""
        self._fh.close()
        _write_header(self.path, self.header)
        self._fh = open(self.path, "ab")  # noqa: SIM115
        self.index = {}

    def remove(self) -> None:
        self._fh.close()
        self.path.unlink(missing_ok=True)

    def close(self) -> None:
        self._fh.close()


def _write_header(path: Path, header: dict[str, Any]) -> None:
    """A journal holding only its header, put in place atomically."""
    new = beside(path, ".new")
    with replace_atomically(path, new, record=False) as tmp, open(tmp, "wb") as fh:
        fh.write(_frame(json.dumps(header).encode(), b""))


def _frame(meta: bytes, payload: bytes) -> bytes:
    crc = zlib.crc32(payload, zlib.crc32(meta))
    return _FRAME.pack(_MAGIC, len(meta), len(payload), crc) + meta + payload


def _read_record(fh: Any) -> tuple[bytes, bytes] | None:
    head = fh.read(_FRAME.size)
    if len(head) < _FRAME.size:
        return None
    magic, n_meta, n_payload, crc = _FRAME.unpack(head)
    meta, payload = fh.read(n_meta), fh.read(n_payload)
    if magic != _MAGIC or len(meta) != n_meta or len(payload) != n_payload:
        return None
    return (meta, payload) if zlib.crc32(payload, zlib.crc32(meta)) == crc else None


def _scan(path: Path) -> tuple[dict[str, Any] | None, dict[str, int], int]:
    """(header, run_id -> offset, end of the last whole record) of a journal file."""
    index: dict[str, int] = {}
    with open(path, "rb") as fh:
        first = _read_record(fh)
        if first is None:
            return None, {}, 0
        header, end = json.loads(first[0]), fh.tell()
        while (rec := _read_record(fh)) is not None:
            index[json.loads(rec[0])["run_id"]] = end
            end = fh.tell()
    return header, index, end


def pending_runs(out: Path) -> int:
    """Runs in the journal of ``out`` that are not committed yet (an interrupted run)."""
    path = Journal.path_for(Path(out))
    return len(_scan(path)[1]) if path.exists() else 0
