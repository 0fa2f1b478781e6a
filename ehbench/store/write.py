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
from h5py import h5a, h5d, h5g, h5p, h5s, h5t, h5z

from ehbench.sim.metrics import ALL_METRIC_KEYS
from ehbench.store.atomic import put_in_place
from ehbench.store.checksum import verify
from ehbench.store.journal import Journal
from ehbench.store.layout import (
    BLOSC_FILTER,
    BLOSC_LEVEL,
    DEFLATE_LEVEL,
    LIBVER,
    STALE,
    as_str,
    beside,
    load_filters,
)
from ehbench.store.records import Listing, PackedTrace, RunResult, derived_verdict, result_verdict


class Writer:
    """The next version of a results file, built beside it in ``.NAME.h5.tmp`` as runs
    finish and put in place atomically by :meth:`commit`.

    It starts as a byte copy of the current file when that has runs to keep (a fast copy,
    not a rewrite of every run), else empty; stored runs that are not in ``keep`` are deleted
    at the start (``--prune`` or a forced run: the runner decides), kept runs that the
    listing no longer holds stay as *stale* runs (listed in ``/stale``, not in ``/index``),
    :meth:`add` writes one run (replacing a stored one of the same id), and :meth:`commit`
    writes the tables and provenance, fsyncs, renames and fsyncs the directory. The next
    :meth:`add` starts from a copy again. The temporary file is not crash-safe and need not
    be: the journal holds the runs, and the next run deletes a leftover.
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
        for item in listings:
            self.listed.setdefault(item.run_id, item)
        self.keep = set(keep)
        self.session = session
        self.stale = {x.run_id: x for x in stale if x.run_id not in self.listed}  # salvage
        self._f: h5py.File | None = None
        self._rows: dict[str, tuple] = {}  # run_id -> (status, message, metrics, verdict)
        self._stale: list[tuple] = []  # /stale rows of kept runs no longer listed
        self._runs: _RunWriter | None = None

    def _open(self) -> h5py.File:
        if self.keep and self.out.exists():
            verify(self.out)  # damage is not copied and blessed with a new checksum
            shutil.copyfile(self.out, self.tmp)
            f = h5py.File(self.tmp, "r+", libver=LIBVER)
        else:
            f = h5py.File(self.tmp, "w", libver=LIBVER, fs_strategy="fsm", fs_persist=True)
        old = {as_str(r["run_id"]): r for r in f["metrics"][()]} if "metrics" in f else {}
        where = _old_listings(f)
        runs = f.require_group("runs")
        self._rows, self._stale = {}, []
        for rid in list(runs):
            if rid in self.keep and rid in old:
                self._rows[rid] = _old_row(old[rid])
                if rid not in self.listed:
                    self._stale += where.get(rid, [("", -1, "", rid, "", "{}", "{}")])
            else:
                del runs[rid]
        self._runs = _RunWriter(self.session)
        self._f = f
        return f

    def add(self, res: RunResult) -> None:
        """Write one run (a run neither the listing nor ``stale`` holds is ignored)."""
        item = self.listed.get(res.run_id) or self.stale.get(res.run_id)
        if item is None:
            return
        f = self._f if self._f is not None else self._open()
        runs = f["runs"]
        if res.run_id in runs:
            del runs[res.run_id]
        assert self._runs is not None
        self._runs.run(runs, item, res)
        if res.run_id not in self.listed and res.run_id not in self._rows:
            i = item
            self._stale.append((i.study, i.position, i.label, i.run_id, i.controller,
                                json.dumps(i.params), json.dumps(i.given)))  # fmt: skip
        self._rows[res.run_id] = (res.status, res.message, res.metrics, result_verdict(res))

    def commit(self, root: dict[str, Any], sessions: list[dict[str, Any]]) -> int:
        """Tables and provenance written, the file put in place; returns its number of listed
        runs (stale ones not counted)."""
        try:
            f = self._f if self._f is not None else self._open()
            _write_tables(f, self.listings, self._rows, root, sessions)
            _write_stale(f, self._stale)
            f.close()
            self._f = None
            put_in_place(self.tmp, self.out, record=True)  # and its checksum sidecar
        except BaseException:
            self.abort()
            raise
        self.keep = set(self._rows)
        return sum(1 for rid in self._rows if rid in self.listed)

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


_LISTING_COLUMNS = ("study", "position", "label", "run_id", "controller", "params", "given")


def _old_listings(f: h5py.File) -> dict[str, list[tuple]]:
    """run_id -> its listings in the file (rows of /index and /stale, as plain tuples)."""
    out: dict[str, list[tuple]] = {}
    for name in ("index", STALE):
        for r in f[name][()] if name in f else ():
            row = tuple(as_str(r[k]) if k != "position" else int(r[k]) for k in _LISTING_COLUMNS)
            out.setdefault(row[3], []).append(row)
    return out


def _write_stale(f: h5py.File, rows: list[tuple]) -> None:
    """/stale: the listings of the kept runs that the spec no longer lists (none: no table)."""
    if STALE in f:
        del f[STALE]
    if rows:
        kinds = dict(zip(_LISTING_COLUMNS, "sisssss", strict=True))
        cols = {k: (kinds[k], [r[j] for r in rows]) for j, k in enumerate(_LISTING_COLUMNS)}
        _table(f, STALE, cols)


def _old_row(r: np.void) -> tuple[str, str, tuple[float, ...], str]:
    """A stored row of /metrics; a file written before verdicts gets the derived one."""
    status = as_str(r["status"])
    has_verdict = r.dtype.names is not None and "verdict" in r.dtype.names
    verdict = as_str(r["verdict"]) if has_verdict else derived_verdict(status)
    return status, as_str(r["message"]), tuple(float(r[k]) for k in ALL_METRIC_KEYS), verdict


def _write_tables(
    f: h5py.File,
    listings: Sequence[Listing],
    rows: dict[str, tuple],
    root: dict[str, Any],
    sessions: list[dict[str, Any]],
) -> None:
    """Root attributes, /provenance, /index (the listed runs) and /metrics (every run in
    ``rows``, stale ones last)."""
    for name in ("provenance", "index", "metrics"):
        if name in f:
            del f[name]
    for key, value in root.items():
        f.attrs[key] = value
    f.attrs["metric_keys"] = json.dumps(list(ALL_METRIC_KEYS))
    text = np.bytes_(json.dumps(sessions).encode())
    f.create_dataset("provenance", data=text, track_times=False)
    order = list(dict.fromkeys(item.run_id for item in listings if item.run_id in rows))
    listed = set(order)
    order += [rid for rid in rows if rid not in listed]  # stale runs, after the listed ones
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
        self.dcpls: dict[tuple[int, int, str], Any] = {}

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
            info["traces"] = res.trace.describe()
            self.traces(gid, res.trace)
        self.attr(gid, "status", res.status)
        self.attr(gid, "verdict", result_verdict(res))
        self.attr(gid, "message", res.message)
        self.attr(gid, "case", item.case_json)
        self.attr(gid, "metrics", res.metrics)
        self.attr(gid, "info", json.dumps(info))

    def traces(self, gid: Any, t: PackedTrace) -> None:
        key = (len(t.channels), t.chunk_len, t.codec)
        if key not in self.dcpls:
            dcpl = h5p.create(h5p.DATASET_CREATE)
            dcpl.set_chunk(key[:2])
            if t.codec == "lz4":  # Blosc's own shuffle and LZ4 (hdf5plugin's cd_values)
                load_filters()
                opts = (0, 0, 0, 0, BLOSC_LEVEL, 1, 1)  # typesize, chunk bytes: set_local
                dcpl.set_filter(BLOSC_FILTER, h5z.FLAG_OPTIONAL, opts)
            else:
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
        "verdict": ("s", [r[4] for r in rows]),
        "message": ("s", [r[2] for r in rows]),
    }
    for j, key in enumerate(ALL_METRIC_KEYS):
        cols[key] = ("f", [float(r[3][j]) for r in rows])
    _table(f, "metrics", cols)
