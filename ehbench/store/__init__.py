"""The results store: the HDF5 layout in one place, its crash-safe writing and its reading API.

Layout (``docs/results-format.md``)::

    /                       attrs: format, format_version, spec_name, spec_text, metric_keys,
                            provenance of the latest session (versions, git, host, times)
    /provenance             JSON list of every session (invocation of ``ehbench run``)
    /runs/<run_id>          one group per run: attrs status, message, case (JSON),
                            metrics (float64, metric_keys order), info (JSON)
    /runs/<run_id>/traces   (channels, samples) float64 or float32, chunked, shuffle+deflate;
                            attr channels
    /index                  one row per listed case: study, position, label, run_id,
                            controller, params (JSON), given (JSON)
    /metrics                one row per run: run_id, status, message, one column per metric

Crash safety: the results file is only ever *replaced*, never modified: a commit writes a
complete new file next to it and renames it into place (``os.replace``, atomic). Runs that
finish between commits are appended to a journal ``<out>.journal`` (length-prefixed,
CRC-checked records); a process killed at any moment leaves the last committed file intact
and the journal readable up to its last whole record, and the next ``ehbench run`` commits
the journal before it goes on. Only the parent process writes; workers return
:class:`RunResult` objects whose traces are already compressed (HDF5 direct chunk write).
"""

from __future__ import annotations

import contextlib
import dataclasses
import fcntl
import json
import math
import os
import shutil
import socket
import struct
import time
import zlib
from collections.abc import Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import h5py
import numpy as np
from h5py import h5a, h5d, h5g, h5p, h5s, h5t

from ehbench.core.errors import EhbenchError
from ehbench.sim.metrics import ALL_METRIC_KEYS
from ehbench.sim.simulate import CHANNELS

FORMAT = "ehbench-results"
FORMAT_VERSION = 1
LIBVER = ("v110", "latest")  # HDF5 >= 1.10 object formats: smaller and faster to create
CORE_CHANNELS = ("F", "F_d", "i", "x_p", "p_b", "p_t", "x_v")
ALL_CHANNELS = CHANNELS[1:]  # every channel but t (t = k Ts is rebuilt on reading)
CHANNEL_SETS = {"core": CORE_CHANNELS, "all": ALL_CHANNELS}
TRACE_MODES = ("full", "decimated", "none")
DECIMATION = 5  #: every 5th sample in 'decimated' mode
CHUNK_SAMPLES = 8192  #: samples per chunk along time
DEFLATE_LEVEL = 1  #: zlib level; the RLE strategy suits byte-shuffled floats (fast)
ERROR = "error"
_MAGIC = b"EHJ1"
_FRAME = struct.Struct("<4sIII")  # magic, meta length, payload length, crc32


class ResultsError(EhbenchError, ValueError):
    """A results file that is missing, not ours, in use, or asked for something it lacks."""


class LockedError(ResultsError):
    """Another ``ehbench run`` holds the output."""


# --- what workers return ----------------------------------------------------------------


@dataclass(frozen=True)
class TraceOptions:
    """How traces are stored: mode (full | decimated | none), channel set, precision."""

    mode: str = "full"
    channels: str = "core"
    float32: bool = False

    def __post_init__(self) -> None:
        if self.mode not in TRACE_MODES:
            raise ValueError(f"--traces: {self.mode!r} is not one of {', '.join(TRACE_MODES)}")
        if self.channels not in CHANNEL_SETS:
            raise ValueError(
                f"--channels: {self.channels!r} is not one of {', '.join(CHANNEL_SETS)}"
            )


@dataclass(frozen=True)
class PackedTrace:
    """Traces as compressed HDF5 chunks: shape (len(channels), n_stored), every step-th sample."""

    channels: tuple[str, ...]
    dtype: str
    n_stored: int
    chunk_len: int
    step: int
    chunks: tuple[bytes, ...]


@dataclass(frozen=True)
class RunResult:
    """What a worker returns for one case: status, metrics (metric_keys order), traces."""

    run_id: str
    status: str
    message: str
    metrics: tuple[float, ...]
    n_samples: int
    n_planned: int
    Ts: float
    kernel_s: float
    pack_s: float = 0.0
    trace: PackedTrace | None = None
    traceback: str = ""


def _shuffle(block: np.ndarray) -> bytes:
    """HDF5's shuffle filter: byte j of every element, then byte j + 1, ..."""
    return block.view(np.uint8).reshape(-1, block.itemsize).T.tobytes()


def _deflate(data: bytes) -> bytes:
    comp = zlib.compressobj(DEFLATE_LEVEL, zlib.DEFLATED, 15, 9, zlib.Z_RLE)
    return comp.compress(data) + comp.flush()


def pack_trace(data: np.ndarray, opts: TraceOptions) -> PackedTrace | None:
    """Select, decimate, cast and compress a trajectory ``data[k, j]`` (CHANNELS order) into
    chunks an HDF5 dataset with the shuffle and deflate filters reads directly."""
    if opts.mode == "none":
        return None
    names = CHANNEL_SETS[opts.channels]
    step = DECIMATION if opts.mode == "decimated" else 1
    dtype = np.float32 if opts.float32 else np.float64
    arr = np.ascontiguousarray(data[::step, [CHANNELS.index(c) for c in names]].T, dtype=dtype)
    n = arr.shape[1]
    chunk_len = max(1, min(n, CHUNK_SAMPLES))
    chunks = []
    for start in range(0, n, chunk_len):
        block = arr[:, start : start + chunk_len]
        if block.shape[1] < chunk_len:  # the last chunk is stored whole: pad it
            block = np.pad(block, ((0, 0), (0, chunk_len - block.shape[1])))
        chunks.append(_deflate(_shuffle(np.ascontiguousarray(block))))
    return PackedTrace(names, np.dtype(dtype).name, n, chunk_len, step, tuple(chunks))


# --- the journal --------------------------------------------------------------------------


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
            "channels": list(t.channels),
            "dtype": t.dtype,
            "n_stored": t.n_stored,
            "chunk_len": t.chunk_len,
            "step": t.step,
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
        return out.with_name(out.name + ".journal")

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
        """Drop every record (they are committed), keep the header."""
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
    tmp = path.with_name(path.name + ".new")
    with open(tmp, "wb") as fh:
        fh.write(_frame(json.dumps(header).encode(), b""))
    os.replace(tmp, path)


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


# --- the lock ----------------------------------------------------------------------------


@contextlib.contextmanager
def lock(out: Path) -> Iterator[None]:
    """Hold ``<out>.lock`` for the duration; LockedError if another live process holds it.

    The lock is an ``flock`` on the file, which the kernel releases when its holder dies,
    so a lock file left by a killed run is stale by construction and is taken over. The
    file records pid, host and start time for the message.
    """
    path = out.with_name(out.name + ".lock")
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
    path = Path(out).with_name(Path(out).name + ".lock")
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


def now_iso() -> str:
    """Local time, ISO 8601 with the UTC offset."""
    return time.strftime("%Y-%m-%dT%H:%M:%S%z")


# --- writing: the next file, built beside the old one and renamed into place ----------


@dataclass(frozen=True)
class Listing:
    """A listed case as the store records it (built from a study.StudyCase)."""

    study: str
    position: int
    label: str
    run_id: str
    controller: str
    params: dict[str, Any]
    given: dict[str, Any]
    case_json: str


def listing(sc: Any) -> Listing:
    """A :class:`Listing` from a :class:`ehbench.study.groups.StudyCase`."""
    case = json.dumps(sc.case.to_dict(), sort_keys=True, default=list)
    return Listing(
        sc.study,
        sc.position,
        sc.label,
        sc.run_id,
        sc.controller,
        dict(sc.params),
        dict(sc.given),
        case,
    )


def inspect_output(out: Path) -> dict[str, Any] | None:
    """Spec name, format and reusable runs {run_id: status} of an existing output, or None.

    Raises ResultsError if the file exists but is not a readable ehbench results file."""
    if not out.exists():
        return None
    with open_results(out) as f:
        rows: Any = f["metrics"][()] if "metrics" in f else []
        runs = {_s(r["run_id"]): _s(r["status"]) for r in rows}
        return {
            "spec_name": _s(f.attrs["spec_name"]),
            "runs": runs,
            "metric_keys": tuple(json.loads(f.attrs["metric_keys"])),
            "sessions": json.loads(f["provenance"][()]) if "provenance" in f else [],
            "index": [(_s(r["study"]), _s(r["label"]), _s(r["run_id"])) for r in f["index"][()]]
            if "index" in f
            else [],
        }


class Writer:
    """The next version of a results file, built beside it in ``.NAME.h5.tmp`` as runs
    finish and put in place atomically by :meth:`commit`.

    It starts as a byte copy of the current file when that has runs to keep (a fast copy,
    not a rewrite of every run), else empty; stored runs that are not kept or no longer
    listed are deleted at the start, :meth:`add` writes one run (replacing a stored one of
    the same id), and :meth:`commit` writes the tables and provenance, fsyncs, renames and
    fsyncs the directory. The next :meth:`add` starts from a copy again. The temporary file
    is not crash-safe and need not be: the journal holds the runs, and the next run deletes
    a leftover.
    """

    def __init__(
        self, out: Path, listings: Sequence[Listing], keep: frozenset[str], session: int
    ) -> None:
        self.out = out
        self.tmp = out.with_name(f".{out.name}.tmp")
        self.listings = listings
        self.listed: dict[str, Listing] = {}  # run_id -> its first listing
        for item in listings:
            self.listed.setdefault(item.run_id, item)
        self.keep = set(keep)
        self.session = session
        self._f: h5py.File | None = None
        self._rows: dict[str, tuple] = {}  # run_id -> (status, message, metrics)
        self._runs: _RunWriter | None = None

    def _open(self) -> h5py.File:
        if self.keep and self.out.exists():
            shutil.copyfile(self.out, self.tmp)
            f = h5py.File(self.tmp, "r+", libver=LIBVER)
        else:
            f = h5py.File(self.tmp, "w", libver=LIBVER, fs_strategy="fsm", fs_persist=True)
        old = {_s(r["run_id"]): r for r in f["metrics"][()]} if "metrics" in f else {}
        runs = f.require_group("runs")
        self._rows = {}
        for rid in list(runs):
            if rid in self.keep and rid in self.listed and rid in old:
                self._rows[rid] = _old_row(old[rid])
            else:
                del runs[rid]
        self._runs = _RunWriter(self.session)
        self._f = f
        return f

    def add(self, res: RunResult) -> None:
        """Write one run (a run the listing does not hold is ignored)."""
        if res.run_id not in self.listed:
            return
        f = self._f if self._f is not None else self._open()
        runs = f["runs"]
        if res.run_id in runs:
            del runs[res.run_id]
        assert self._runs is not None
        self._runs.run(runs, self.listed[res.run_id], res)
        self._rows[res.run_id] = (res.status, res.message, res.metrics)

    def commit(self, root: dict[str, Any], sessions: list[dict[str, Any]]) -> int:
        """Tables and provenance written, the file put in place; returns its number of runs."""
        try:
            f = self._f if self._f is not None else self._open()
            _write_tables(f, self.listings, self._rows, root, sessions)
            f.close()
            self._f = None
            _fsync(self.tmp)
            os.replace(self.tmp, self.out)
            _fsync(self.out.parent)
        except BaseException:
            self.abort()
            raise
        self.keep = set(self._rows)
        return len(self._rows)

    def abort(self) -> None:
        """Drop the temporary file (a no-op after a commit)."""
        if self._f is not None:
            self._f.close()
            self._f = None
        self.tmp.unlink(missing_ok=True)


def commit(
    out: Path,
    listings: Sequence[Listing],
    journal: Journal | None,
    keep: frozenset[str],
    root: dict[str, Any],
    sessions: list[dict[str, Any]],
) -> int:
    """Put in place, atomically, a results file holding the listed cases' runs: those of the
    old file in ``keep`` and those of the journal (which win). Returns the number of runs."""
    writer = Writer(out, listings, keep, len(sessions) - 1)
    try:
        if journal is not None:
            for rid in journal.index:
                writer.add(journal.read(rid))
    except BaseException:
        writer.abort()
        raise
    return writer.commit(root, sessions)


def _fsync(path: Path) -> None:
    fd = os.open(path, os.O_RDONLY)
    try:
        os.fsync(fd)
    finally:
        os.close(fd)


def _old_row(r: np.void) -> tuple[str, str, tuple[float, ...]]:
    return _s(r["status"]), _s(r["message"]), tuple(float(r[k]) for k in ALL_METRIC_KEYS)


def _write_tables(
    f: h5py.File,
    listings: Sequence[Listing],
    rows: dict[str, tuple],
    root: dict[str, Any],
    sessions: list[dict[str, Any]],
) -> None:
    """Root attributes, /provenance, /index and /metrics for the runs in ``rows``."""
    for name in ("provenance", "index", "metrics"):
        if name in f:
            del f[name]
    for key, value in root.items():
        f.attrs[key] = value
    f.attrs["metric_keys"] = json.dumps(list(ALL_METRIC_KEYS))
    text = np.bytes_(json.dumps(sessions).encode())
    f.create_dataset("provenance", data=text, track_times=False)
    order = list(dict.fromkeys(item.run_id for item in listings if item.run_id in rows))
    _write_index(f, [item for item in listings if item.run_id in rows])
    _write_metrics(f, [(rid, *rows[rid]) for rid in order])


_VLEN = h5py.string_dtype()


class _RunWriter:
    """Run groups through HDF5's low-level API (about half the cost of h5py's high level),
    with the property lists, types and dataspaces made once per commit."""

    def __init__(self, session: int) -> None:
        self.session = session
        self.gcpl = h5p.create(h5p.GROUP_CREATE)
        self.gcpl.set_obj_track_times(False)  # no timestamps: same content, same bytes
        self.vlen = h5t.py_create(_VLEN, logical=True)
        self.spaces: dict[tuple[int, ...], Any] = {(): h5s.create(h5s.SCALAR)}
        self.dcpls: dict[tuple[int, int], Any] = {}

    def _space(self, shape: tuple[int, ...]) -> Any:
        if shape not in self.spaces:
            self.spaces[shape] = h5s.create_simple(shape)
        return self.spaces[shape]

    def attr(self, oid: Any, name: str, value: Any) -> None:
        if isinstance(value, str):
            h5a.create(oid, name.encode(), self.vlen, self.spaces[()]).write(
                np.array(value, dtype=_VLEN)
            )
            return
        arr = np.asarray(value, dtype=np.float64)
        h5a.create(oid, name.encode(), h5t.IEEE_F64LE, self._space(arr.shape)).write(arr)

    def run(self, runs: h5py.Group, item: Listing, res: RunResult) -> None:
        gid = h5g.create(runs.id, res.run_id.encode(), gcpl=self.gcpl)
        info = {
            "n_samples": res.n_samples,
            "n_planned": res.n_planned,
            "Ts": res.Ts,
            "kernel_s": res.kernel_s,
            "session": self.session,
            "traceback": res.traceback,
            "traces": None,
        }
        if res.trace is not None:
            t = res.trace
            info["traces"] = {
                "channels": list(t.channels),
                "dtype": t.dtype,
                "step": t.step,
                "n_stored": t.n_stored,
            }
            self.traces(gid, t)
        self.attr(gid, "status", res.status)
        self.attr(gid, "message", res.message)
        self.attr(gid, "case", item.case_json)
        self.attr(gid, "metrics", res.metrics)
        self.attr(gid, "info", json.dumps(info))

    def traces(self, gid: Any, t: PackedTrace) -> None:
        key = (len(t.channels), t.chunk_len)
        if key not in self.dcpls:
            dcpl = h5p.create(h5p.DATASET_CREATE)
            dcpl.set_chunk(key)
            dcpl.set_shuffle()
            dcpl.set_deflate(DEFLATE_LEVEL)
            dcpl.set_obj_track_times(False)
            self.dcpls[key] = dcpl
        ftype = h5t.IEEE_F32LE if t.dtype == "float32" else h5t.IEEE_F64LE
        space = self._space((len(t.channels), t.n_stored))
        did = h5d.create(gid, b"traces", ftype, space, dcpl=self.dcpls[key])
        for j, chunk in enumerate(t.chunks):
            did.write_direct_chunk((0, j * t.chunk_len), chunk)
        self.attr(did, "channels", json.dumps(list(t.channels)))


def _table(f: h5py.File, name: str, columns: dict[str, tuple[str, Any]]) -> None:
    """A compound dataset from typed columns ('s' string, 'i' int64, 'f' float64). Strings
    are fixed-length UTF-8 fields: variable-length strings live in HDF5's global heap, which
    deleting a dataset does not free, and the tables are rewritten at every commit."""
    fields, data = [], []
    for key, (kind, col) in columns.items():
        if kind == "s":
            col = [v.encode() for v in col]
            fields.append((key, f"S{max([1, *map(len, col)])}"))
        else:
            fields.append((key, "<i8" if kind == "i" else "<f8"))
        data.append(col)
    table = np.empty(len(data[0]), dtype=np.dtype(fields))
    for (key, _), col in zip(fields, data, strict=True):
        table[key] = col
    f.create_dataset(name, data=table, track_times=False)


def _write_index(f: h5py.File, items: Sequence[Listing]) -> None:
    cols = {
        "study": ("s", [i.study for i in items]),
        "position": ("i", [i.position for i in items]),
        "label": ("s", [i.label for i in items]),
        "run_id": ("s", [i.run_id for i in items]),
        "controller": ("s", [i.controller for i in items]),
        "params": ("s", [json.dumps(i.params) for i in items]),
        "given": ("s", [json.dumps(i.given) for i in items]),
    }
    _table(f, "index", cols)


def _write_metrics(f: h5py.File, rows: list[tuple]) -> None:
    cols = {
        "run_id": ("s", [r[0] for r in rows]),
        "status": ("s", [r[1] for r in rows]),
        "message": ("s", [r[2] for r in rows]),
    }
    for j, key in enumerate(ALL_METRIC_KEYS):
        cols[key] = ("f", [float(r[3][j]) for r in rows])
    _table(f, "metrics", cols)


# --- reading --------------------------------------------------------------------------


@dataclass(frozen=True)
class RunRecord:
    """One listed case with its result, as the report and the regression read it."""

    run_id: str
    study: str
    position: int
    label: str
    controller: str
    params: dict[str, Any]
    given: dict[str, Any]
    status: str
    message: str
    metrics: dict[str, float]

    def to_json(self) -> dict[str, Any]:
        """{"run_id", "study", "label", "controller", "params", "given", "status",
        "message", "metrics"} with NaN metrics as null."""
        d = dataclasses.asdict(self)
        d.pop("position")
        d["metrics"] = {k: (v if math.isfinite(v) else None) for k, v in self.metrics.items()}
        return d


def _s(value: Any) -> str:
    return value.decode() if isinstance(value, bytes) else str(value)


def open_results(path: str | Path) -> h5py.File:
    """The results file, read-only; ResultsError if it is missing or not an ehbench file."""
    p = Path(path)
    if not p.is_file():
        raise ResultsError(f"{p}: no such results file")
    try:
        f = h5py.File(p, "r")
    except OSError as exc:
        raise ResultsError(f"{p}: cannot read it as HDF5 ({exc})") from None
    if f.attrs.get("format") != FORMAT:
        f.close()
        raise ResultsError(f"{p}: not an ehbench results file")
    if int(f.attrs.get("format_version", 0)) > FORMAT_VERSION:
        f.close()
        raise ResultsError(
            f"{p}: results format {f.attrs['format_version']} is newer than "
            f"this ehbench reads ({FORMAT_VERSION})"
        )
    return f


@contextlib.contextmanager
def _opened(source: str | Path | h5py.File) -> Iterator[h5py.File]:
    if isinstance(source, h5py.File):
        yield source
        return
    with open_results(source) as f:
        yield f


def read_table(source: str | Path | h5py.File, study: str | None = None) -> list[RunRecord]:
    """Every listed case (in spec order) with its status and metrics; one study if given."""
    with _opened(source) as f:
        index, metrics = f["index"][()], f["metrics"][()]
        keys = json.loads(f.attrs["metric_keys"])
    by_run = {_s(r["run_id"]): r for r in metrics}
    out = []
    for row in index:
        if study is not None and _s(row["study"]) != study:
            continue
        m = by_run[_s(row["run_id"])]
        out.append(
            RunRecord(
                _s(row["run_id"]),
                _s(row["study"]),
                int(row["position"]),
                _s(row["label"]),
                _s(row["controller"]),
                json.loads(row["params"]),
                json.loads(row["given"]),
                _s(m["status"]),
                _s(m["message"]),
                {k: float(m[k]) for k in keys},
            )
        )
    if study is not None and not out:
        raise ResultsError(
            f"--study {study}: not in the file (studies: {', '.join(studies(source)) or 'none'})"
        )
    return out


def studies(source: str | Path | h5py.File) -> list[str]:
    """Study (group) names in the order of the spec."""
    with _opened(source) as f:
        names = [_s(s) for s in f["index"]["study"]]
    return list(dict.fromkeys(names))


def _run(f: h5py.File, run_id: str) -> h5py.Group:
    if run_id not in f["runs"]:
        raise ResultsError(f"run {run_id}: not in {f.filename}")
    return f["runs"][run_id]


def read_run(source: str | Path | h5py.File, run_id: str) -> dict[str, Any]:
    """status, message, metrics {key: value} and info (samples, Ts, kernel time, traces)."""
    with _opened(source) as f:
        g = _run(f, run_id)
        keys = json.loads(f.attrs["metric_keys"])
        return {
            "run_id": run_id,
            "status": _s(g.attrs["status"]),
            "message": _s(g.attrs["message"]),
            "metrics": dict(zip(keys, map(float, g.attrs["metrics"]), strict=True)),
            **json.loads(g.attrs["info"]),
        }


def read_case(source: str | Path | h5py.File, run_id: str) -> dict[str, Any]:
    """The run's Case as the plain dict of ``Case.to_dict()`` (SI; the first listing's label)."""
    with _opened(source) as f:
        return json.loads(_run(f, run_id).attrs["case"])


def read_trajectory(source: str | Path | h5py.File, run_id: str) -> dict[str, np.ndarray]:
    """The stored channels of a run by name, with ``t`` [s] rebuilt as k Ts (SI)."""
    with _opened(source) as f:
        g = _run(f, run_id)
        info = json.loads(g.attrs["info"])
        if info["traces"] is None:
            raise ResultsError(f"run {run_id}: stored without traces (--traces none)")
        data = g["traces"][()]
    tr = info["traces"]
    t = np.arange(0, info["n_samples"], tr["step"]) * info["Ts"]
    return {"t": t, **{name: data[j] for j, name in enumerate(tr["channels"])}}


def provenance(source: str | Path | h5py.File) -> dict[str, Any]:
    """File-level provenance: the root attributes and the list of sessions."""
    with _opened(source) as f:
        attrs = {k: (v.item() if isinstance(v, np.generic) else v) for k, v in f.attrs.items()}
        attrs["sessions"] = json.loads(f["provenance"][()])
    for key in ("packages", "metric_keys", "spec_overrides"):
        if isinstance(attrs.get(key), str):
            attrs[key] = json.loads(attrs[key])
    return attrs


def status_counts(records: Sequence[RunRecord]) -> dict[str, int]:
    """Runs per status class (ok, unstable, error), each run counted once."""
    seen = {r.run_id: r.status for r in records}
    counts = {"ok": 0, "unstable": 0, ERROR: 0}
    for status in seen.values():
        counts[status_class(status)] += 1
    return counts


def status_class(status: str) -> str:
    """'ok', 'unstable' (any 'unstable: ...') or 'error'."""
    return "unstable" if status.startswith("unstable") else status if status == "ok" else ERROR


# --- tables -------------------------------------------------------------------------------


def _fmt(v: Any) -> str:
    if isinstance(v, float):
        return "" if not math.isfinite(v) else f"{v:.6g}"
    return json.dumps(v) if isinstance(v, (dict, list)) else str(v)


def metrics_json(records: Sequence[RunRecord]) -> str:
    """The records as a JSON list (NaN as null)."""
    return json.dumps([r.to_json() for r in records], indent=2)


def metrics_csv(records: Sequence[RunRecord]) -> str:
    """One row per listed case: study, label, run_id, controller, status, params, metrics."""
    import csv
    import io

    pkeys = list(dict.fromkeys(k for r in records for k in r.params))
    mkeys = list(records[0].metrics) if records else list(ALL_METRIC_KEYS)
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(["study", "label", "run_id", "controller", "status", *pkeys, *mkeys])
    for r in records:
        w.writerow(
            [
                r.study,
                r.label,
                r.run_id,
                r.controller,
                r.status,
                *[_fmt(r.params.get(k, "")) for k in pkeys],
                *[repr(r.metrics[k]) if math.isfinite(r.metrics[k]) else "" for k in mkeys],
            ]
        )
    return buf.getvalue()


def metrics_md(records: Sequence[RunRecord], keys: Sequence[str] | None = None) -> str:
    """A Markdown table per study: label, status and the metrics (``keys`` or all)."""
    keys = list(keys or (records[0].metrics if records else ALL_METRIC_KEYS))
    out = []
    for name in dict.fromkeys(r.study for r in records):
        out += [
            f"### {name}",
            "",
            "| case | status | " + " | ".join(keys) + " |",
            "|---|---|" + "---:|" * len(keys),
        ]
        for r in (r for r in records if r.study == name):
            cells = [r.label.replace("|", "\\|"), r.status, *[_fmt(r.metrics[k]) for k in keys]]
            out.append("| " + " | ".join(cells) + " |")
        out.append("")
    return "\n".join(out)
