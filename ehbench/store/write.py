"""Writing: the next version of a results file, built beside the old one as runs finish
and put in place atomically (:mod:`ehbench.store.atomic`). Only the parent process writes;
workers return :class:`RunResult` objects whose traces are already compressed (HDF5 direct
chunk write)."""

from __future__ import annotations

import json
import shutil
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import h5py
import numpy as np
from h5py import h5d, h5p, h5s, h5t, h5z

from ehbench.sim.metrics import ALL_METRIC_KEYS
from ehbench.store import runs as runs_io
from ehbench.store.atomic import put_in_place
from ehbench.store.checksum import verify
from ehbench.store.journal import Journal
from ehbench.store.layout import (
    BLOSC_FILTER,
    BLOSC_LEVEL,
    DEFLATE_LEVEL,
    FORMAT,
    FORMAT_VERSION,
    LIBVER,
    RUN_INFO,
    RUNS_V1,
    STALE,
    TEXT,
    TEXT_CHUNK,
    TRACES,
    as_str,
    beside,
    load_filters,
)
from ehbench.store.records import Listing, PackedTrace, RunResult, derived_verdict, result_verdict


class Writer:
    """The next version of a results file, built beside it in ``.NAME.h5.tmp`` as runs
    finish and put in place atomically by :meth:`commit`.

    It starts as a byte copy of the current file when that has runs to keep (a fast copy,
    not a rewrite of every run; a format-1 file is migrated instead: a new file with its
    kept runs' traces copied chunk by chunk, compressed as they were), else empty; stored
    runs that are not in ``keep`` are dropped at the start (``--prune`` or a forced run: the
    runner decides), kept runs that the listing no longer holds stay as *stale* runs (listed
    in ``/stale``, not in ``/index``), :meth:`add` writes one run (replacing a stored one of
    the same id), and :meth:`commit` writes the tables and provenance, fsyncs, renames and
    fsyncs the directory. The next :meth:`add` starts from a copy again. The temporary file
    is not crash-safe and need not be: the journal holds the runs, and the next run deletes
    a leftover.
    """

    def __init__(
        self,
        out: Path,
        listings: Sequence[Listing],
        keep: frozenset[str],
        session: int,
        stale: Sequence[Listing] = (),
    ) -> None:
        self.out = out
        self.tmp = beside(out, ".tmp", hidden=True)
        self.listings = listings
        self.listed: dict[str, Listing] = {}  # run_id -> its first listing
        self._where: dict[str, list[int]] = {}  # run_id -> its places in the listing
        for j, item in enumerate(listings):
            self.listed.setdefault(item.run_id, item)
            self._where.setdefault(item.run_id, []).append(j)
        # the /index rows of the listing, made as their runs are added (while the workers
        # run) rather than all at the commit that follows the last result
        self._index_rows: list[tuple | None] = [None] * len(listings)
        self.keep = set(keep)
        self.session = session
        self.stale = {x.run_id: x for x in stale if x.run_id not in self.listed}  # salvage
        self._f: h5py.File | None = None
        self._rows: dict[str, tuple] = {}  # run_id -> (status, message, metrics, verdict)
        self._stale: list[tuple] = []  # /stale rows of kept runs no longer listed
        self._runs: _Runs | None = None

    def _open(self) -> h5py.File:
        if self.keep and self.out.exists():
            verify(self.out)  # damage is not copied and blessed with a new checksum
            with h5py.File(self.out, "r") as old:  # format 1 is migrated, waste reclaimed
                v1 = runs_io.version(old) < 2
                waste, used = (0.0, 0.0) if v1 else _waste(old, self.keep)
            if v1 or waste > max(used, REWRITE_WASTE):
                f, self._runs = _rewrite(self.out, self.tmp, self.keep, self.session)
            else:
                shutil.copyfile(self.out, self.tmp)
                f = h5py.File(self.tmp, "r+", libver=LIBVER)
                self._runs = _Runs(f, self.session)
        else:
            f = _new_file(self.tmp)
            self._runs = _Runs(f, self.session)
        old = {as_str(r["run_id"]): r for r in f["metrics"][()]} if "metrics" in f else {}
        where = _old_listings(f)
        self._rows, self._stale = {}, []
        for rid in list(self._runs.rows):
            if rid in self.keep and rid in old:
                self._rows[rid] = _old_row(old[rid])
                if rid not in self.listed:
                    self._stale += where.get(rid, [("", -1, "", rid, "", "{}", "{}")])
            else:
                self._runs.drop(rid)
        self._f = f
        return f

    def add(self, res: RunResult) -> None:
        """Write one run (a run neither the listing nor ``stale`` holds is ignored)."""
        item = self.listed.get(res.run_id) or self.stale.get(res.run_id)
        if item is None:
            return
        if self._f is None:
            self._open()
        assert self._runs is not None
        self._runs.add(res, item.case_json, self.session)
        for j in self._where.get(res.run_id, ()):
            if self._index_rows[j] is None:
                self._index_rows[j] = _listing_row(self.listings[j])
        if res.run_id not in self.listed and res.run_id not in self._rows:
            self._stale.append(_listing_row(item))
        self._rows[res.run_id] = (res.status, res.message, res.metrics, result_verdict(res))

    def commit(self, root: dict[str, Any], sessions: list[dict[str, Any]]) -> int:
        """Tables and provenance written, the file put in place; returns its number of listed
        runs (stale ones not counted)."""
        try:
            f = self._f if self._f is not None else self._open()
            order = _write_tables(f, self._listed_rows(), self._rows, root, sessions)
            assert self._runs is not None
            self._runs.finish(order)
            _write_stale(f, self._stale)
            f.close()
            self._f = None
            put_in_place(self.tmp, self.out, record=True)  # and its checksum sidecar
        except BaseException:
            self.abort()
            raise
        self.keep = set(self._rows)
        return sum(1 for rid in self._rows if rid in self.listed)

    def _listed_rows(self) -> list[tuple]:
        """The /index rows (:func:`_listing_row`) of the listed cases whose runs the file
        holds, in listing order."""
        rows = self._index_rows
        out = []
        for j, item in enumerate(self.listings):
            if item.run_id in self._rows:
                if rows[j] is None:
                    rows[j] = _listing_row(item)
                out.append(rows[j])
        return out

    def abort(self) -> None:
        """Drop the temporary file (a no-op after a commit)."""
        if self._f is not None:
            self._f.close()
            self._f = None
        self.tmp.unlink(missing_ok=True)


def _new_file(path: Path) -> h5py.File:
    """An empty file, with persistent free-space management (rewritten tables reuse space)."""
    return h5py.File(path, "w", libver=LIBVER, fs_strategy="fsm", fs_persist=True)


#: A format-2 file whose unreferenced trace chunks and text (of replaced or dropped runs)
#: exceed both this many bytes and its referenced ones is rewritten at the next commit that
#: keeps runs, not copied (format 1 always is: migrated).
REWRITE_WASTE = 1 << 24

#: what a rewrite does not copy as it is, by format (the runs, moved run by run)
_RUN_OBJECTS = {1: (RUNS_V1,), 2: (RUN_INFO, TRACES, TEXT)}


def _waste(f: h5py.File, keep: set[str]) -> tuple[float, float]:
    """(unreferenced, referenced) bytes of the trace datasets and /text of a format-2 file:
    those of the replaced and dropped runs, and those of the runs in ``keep``; a trace
    column's and a text byte's stored (compressed) size are estimated as their dataset's
    mean."""
    if RUN_INFO not in f:
        return 0.0, 0.0
    rows = f[RUN_INFO][()]
    rows = rows[np.isin(rows["run_id"].astype(str), list(keep))]
    text = float(rows["case_len"].sum() + rows["traceback_len"].sum())  # uncompressed
    total = used = 0.0
    if TEXT in f:  # referenced text at the compression /text has on average
        total = float(f[TEXT].id.get_storage_size())
        used = total * text / max(1, f[TEXT].shape[0])
    for name, ds in f[TRACES].items() if TRACES in f else ():
        size, n = float(ds.id.get_storage_size()), int(ds.chunks[1])
        mine = rows[rows["traces"] == name.encode()]["n_stored"]
        columns = int((-(-mine // n) * n).sum())  # with each run's padding
        total += size
        used += size * columns / max(1, ds.shape[1])
    return total - used, used


def _rewrite(out: Path, tmp: Path, keep: set[str], session: int) -> tuple[h5py.File, _Runs]:
    """The file ``out`` rewritten as a new format-2 file in ``tmp``, with only its kept runs:
    every object but the runs' own copied, each kept run's record, case and compressed trace
    chunks (as they are, no recompression) moved into the tables, the trace datasets and
    ``/text`` (each run keeps its session). It migrates a format-1 file and reclaims the
    space of the replaced and dropped runs of a format-2 one."""
    f = _new_file(tmp)
    try:
        with h5py.File(out, "r") as src:
            for key, value in src.attrs.items():
                f.attrs[key] = value
            skip = _RUN_OBJECTS[min(2, runs_io.version(src))]
            for name in src:
                if name not in skip:
                    src.copy(src[name], f, name=name)
            keys = json.loads(src.attrs["metric_keys"])
            runs = _Runs(f, session)
            for rid in runs_io.stored_ids(src):
                if rid in keep:
                    res, case, old_session = runs_io.stored_result(src, rid, keys, check=False)
                    runs.add(res, case, old_session)
    except BaseException:
        f.close()
        raise
    return f, runs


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


_LISTING_COLUMNS = ("study", "position", "label", "run_id", "controller", "params", "given")


def _old_listings(f: h5py.File) -> dict[str, list[tuple]]:
    """run_id -> its listings in the file (rows of /index and /stale, as plain tuples)."""
    out: dict[str, list[tuple]] = {}
    for name in ("index", STALE):
        for r in f[name][()] if name in f else ():
            row = tuple(as_str(r[k]) if k != "position" else int(r[k]) for k in _LISTING_COLUMNS)
            out.setdefault(row[3], []).append(row)
    return out


def _listing_row(item: Listing) -> tuple:
    """A listed case as a row of /index or /stale (the order of _LISTING_COLUMNS)."""
    return (item.study, item.position, item.label, item.run_id, item.controller,
            json.dumps(item.params), json.dumps(item.given))  # fmt: skip


def _write_listing(f: h5py.File, name: str, rows: Sequence[tuple]) -> None:
    """/index or /stale from rows of _LISTING_COLUMNS."""
    kinds = dict(zip(_LISTING_COLUMNS, "sisssss", strict=True))
    cols = {k: (kinds[k], [r[j] for r in rows]) for j, k in enumerate(_LISTING_COLUMNS)}
    _table(f, name, cols)


def _write_stale(f: h5py.File, rows: list[tuple]) -> None:
    """/stale: the listings of the kept runs that the spec no longer lists (none: no table)."""
    if STALE in f:
        del f[STALE]
    if rows:
        _write_listing(f, STALE, rows)


def _old_row(r: np.void) -> tuple[str, str, tuple[float, ...], str]:
    """A stored row of /metrics; a file written before verdicts gets the derived one."""
    status = as_str(r["status"])
    has_verdict = r.dtype.names is not None and "verdict" in r.dtype.names
    verdict = as_str(r["verdict"]) if has_verdict else derived_verdict(status)
    return status, as_str(r["message"]), tuple(float(r[k]) for k in ALL_METRIC_KEYS), verdict


def _write_tables(
    f: h5py.File,
    listed: Sequence[tuple],
    rows: dict[str, tuple],
    root: dict[str, Any],
    sessions: list[dict[str, Any]],
) -> list[str]:
    """Root attributes, /provenance, /index (``listed``: the :func:`_listing_row` of each
    listed case whose run is in ``rows``, in listing order) and /metrics (every run in
    ``rows``, stale ones last); returns the run ids in the order of /metrics."""
    for name in ("provenance", "index", "metrics"):
        if name in f:
            del f[name]
    for key, value in root.items():
        f.attrs[key] = value
    f.attrs["metric_keys"] = json.dumps(list(ALL_METRIC_KEYS))
    text = np.bytes_(json.dumps(sessions).encode())
    f.create_dataset("provenance", data=text, track_times=False)
    order = list(dict.fromkeys(row[3] for row in listed))
    seen = set(order)
    order += [rid for rid in rows if rid not in seen]  # stale runs, after the listed ones
    _write_listing(f, "index", listed)
    _write_metrics(f, [(rid, *rows[rid]) for rid in order])
    f.attrs["format"], f.attrs["format_version"] = FORMAT, FORMAT_VERSION  # what is written
    return order


class _TraceSet:
    """One dataset of ``/traces``: a trace layout (channels, dtype, codec, chunk length),
    grown by doubling and cut to its used length at the commit."""

    def __init__(self, ds: h5py.Dataset) -> None:
        self.did = ds.id
        self.n_rows = int(ds.shape[0])
        self.chunk_len = int(ds.chunks[1])
        self.used = self.capacity = int(ds.shape[1])

    def add(self, t: PackedTrace) -> int:
        """Write the trace's chunks from the next chunk boundary; returns its start."""
        start, step = self.used, self.chunk_len
        need = start + len(t.chunks) * step
        if need > self.capacity:
            self.capacity = max(need, 2 * self.capacity, 64 * step)
            self.did.set_extent((self.n_rows, self.capacity))
        for j, chunk in enumerate(t.chunks):
            self.did.write_direct_chunk((0, start + j * step), chunk)
        self.used = need
        return start

    def finish(self) -> None:
        if self.capacity != self.used:
            self.did.set_extent((self.n_rows, self.used))
            self.capacity = self.used


class _Runs:
    """The runs of a format-2 file being written: ``/run_info`` rows (kept in memory,
    written by :meth:`finish`), the trace datasets (chunks written at once by direct chunk
    writes) and ``/text`` (case JSON and tracebacks, appended in blocks)."""

    _FLUSH = 1 << 22  #: bytes of text buffered before they are appended

    def __init__(self, f: h5py.File, session: int) -> None:
        self.f = f
        self.session = session
        self.rows: dict[str, tuple] = {}
        if RUN_INFO in f:
            for r in f[RUN_INFO][()]:
                self.rows[as_str(r["run_id"])] = tuple(r.item())
        self.sets: dict[tuple, tuple[str, _TraceSet]] = {}
        for name, ds in f.require_group(TRACES).items():
            key = (tuple(json.loads(ds.attrs["channels"])), ds.dtype.name,
                   as_str(ds.attrs["codec"]), int(ds.chunks[1]))  # fmt: skip
            self.sets[key] = (name, _TraceSet(ds))
        if TEXT not in f:
            f.create_dataset(TEXT, shape=(0,), maxshape=(None,), dtype=np.uint8,
                             chunks=(TEXT_CHUNK,), compression="gzip",
                             compression_opts=DEFLATE_LEVEL, track_times=False)  # fmt: skip
        self.text = f[TEXT]
        self.text_end = int(self.text.shape[0])
        self.pending: list[bytes] = []
        self.pending_n = 0

    def _put_text(self, text: str) -> tuple[int, int]:
        if not text:
            return 0, 0
        b = text.encode()
        at = self.text_end + self.pending_n
        self.pending.append(b)
        self.pending_n += len(b)
        if self.pending_n >= self._FLUSH:
            self._flush()
        return at, len(b)

    def _flush(self) -> None:
        if not self.pending_n:
            return
        data = np.frombuffer(b"".join(self.pending), dtype=np.uint8)
        end = self.text_end + len(data)
        self.text.resize((end,))
        self.text[self.text_end : end] = data
        self.text_end, self.pending, self.pending_n = end, [], 0

    def _set(self, t: PackedTrace) -> tuple[str, _TraceSet]:
        key = (tuple(t.channels), t.dtype, t.codec, t.chunk_len)
        if key not in self.sets:
            group = self.f[TRACES]
            name = f"{len(t.channels)}x{t.chunk_len}-{t.dtype}-{t.codec}"
            name = next(n for n in (name, *(f"{name}-{j}" for j in range(1, 99)))
                        if n not in group)  # fmt: skip
            dcpl = h5p.create(h5p.DATASET_CREATE)
            dcpl.set_chunk((len(t.channels), t.chunk_len))
            if t.codec == "lz4":  # Blosc's own shuffle and LZ4 (hdf5plugin's cd_values)
                load_filters()
                opts = (0, 0, 0, 0, BLOSC_LEVEL, 1, 1)  # typesize, chunk bytes: set_local
                dcpl.set_filter(BLOSC_FILTER, h5z.FLAG_OPTIONAL, opts)
            else:
                dcpl.set_shuffle()
                dcpl.set_deflate(DEFLATE_LEVEL)
            dcpl.set_obj_track_times(False)
            ftype = h5t.IEEE_F32LE if t.dtype == "float32" else h5t.IEEE_F64LE
            space = h5s.create_simple((len(t.channels), 0), (len(t.channels), h5s.UNLIMITED))
            did = h5d.create(group.id, name.encode(), ftype, space, dcpl=dcpl)
            ds = h5py.Dataset(did)
            ds.attrs["channels"] = json.dumps(list(t.channels))
            ds.attrs["codec"] = t.codec
            self.sets[key] = (name, _TraceSet(ds))
        return self.sets[key]

    def add(self, res: RunResult, case_json: str, session: int) -> None:
        """One run: its traces written, its text buffered, its row kept (a stored run of
        the same id is replaced: its old chunks and text stay, unreferenced)."""
        name, start, n_stored, step = b"", 0, 0, 1
        if res.trace is not None:
            t = res.trace
            label, traces = self._set(t)
            name, start, n_stored, step = label.encode(), traces.add(t), t.n_stored, t.step
        case_at, case_len = self._put_text(case_json)
        tb_at, tb_len = self._put_text(res.traceback)
        self.rows[res.run_id] = (res.run_id.encode(), res.n_samples, res.n_planned, res.Ts,
                                 res.kernel_s, session, name, start, n_stored, step, case_at,
                                 case_len, tb_at, tb_len)  # fmt: skip

    def drop(self, run_id: str) -> None:
        self.rows.pop(run_id, None)

    def finish(self, order: list[str]) -> None:
        """Text appended, trace datasets cut to their used length, /run_info written in
        ``order`` (that of /metrics)."""
        self._flush()
        for _, traces in self.sets.values():
            traces.finish()
        rows = [self.rows[rid] for rid in order]
        fields = []
        for j, (key, kind) in enumerate(runs_io.RUN_INFO_FIELDS):
            if kind == "S":
                kind = f"S{max([1, *(len(r[j]) for r in rows)])}"
            fields.append((key, kind))
        table = np.array(rows, dtype=np.dtype(fields)) if rows else np.empty(0, fields)
        if RUN_INFO in self.f:
            del self.f[RUN_INFO]
        self.f.create_dataset(RUN_INFO, data=table, track_times=False)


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


def _write_metrics(f: h5py.File, rows: list[tuple]) -> None:
    cols = {
        "run_id": ("s", [r[0] for r in rows]),
        "status": ("s", [r[1] for r in rows]),
        "verdict": ("s", [r[4] for r in rows]),
        "message": ("s", [r[2] for r in rows]),
    }
    values = np.array([r[3] for r in rows], dtype=np.float64).reshape(
        len(rows), len(ALL_METRIC_KEYS)
    )
    for j, key in enumerate(ALL_METRIC_KEYS):
        cols[key] = ("f", values[:, j])
    _table(f, "metrics", cols)
