"""One stored run, in either format: its record, case, traces and compressed chunks.

Format 1 keeps a run in a group ``/runs/<run_id>`` (attributes and a ``traces`` dataset);
format 2 in rows of ``/metrics`` and ``/run_info``, a slice of a shared dataset in
``/traces`` and two slices of ``/text`` (``ehbench.store.layout``). The readers
(:mod:`~ehbench.store.read`), the salvage and the writer's migration of a format-1 file go
through these functions, so that the two layouts are known here and in ``write.py`` only.
The tables of a format-2 file are read once per version of a file opened read-only
(remembered by path, inode, size and mtime), so that reading every run of a file one by one
costs one table read, not one per run.
"""

from __future__ import annotations

import json
import math
import os
from typing import Any

import h5py
import numpy as np

from ehbench.sim.metrics import ALL_METRIC_KEYS
from ehbench.store.layout import (
    RUN_INFO,
    RUNS_V1,
    TEXT,
    TRACES,
    ResultsError,
    as_str,
    load_filters,
)
from ehbench.store.records import PackedTrace, RunResult, derived_verdict

#: the columns of ``/run_info`` (format 2), with their numpy types ('S' = fixed-length bytes)
RUN_INFO_FIELDS = (
    ("run_id", "S"),
    ("n_samples", "<i8"),
    ("n_planned", "<i8"),
    ("Ts", "<f8"),
    ("kernel_s", "<f8"),
    ("session", "<i8"),
    ("traces", "S"),
    ("start", "<i8"),
    ("n_stored", "<i8"),
    ("step", "<i8"),
    ("case_at", "<i8"),
    ("case_len", "<i8"),
    ("traceback_at", "<i8"),
    ("traceback_len", "<i8"),
)

#: What was read of recently read files, by (device, inode, size, mtime) of the file the
#: handle has open (fstat of its descriptor, not stat of its name: a handle opened before a
#: commit replaced the file still reads the old version): a committed file is replaced,
#: never modified (a new inode), so the key names one version of it.
_views: dict[tuple[Any, ...], dict[str, Any]] = {}
_KEEP = 8  # files remembered at most


def _view(f: h5py.File) -> dict[str, Any]:
    """The memo of a file opened read-only (a fresh one for a file open for writing)."""
    key: tuple[Any, ...] | None = None
    if f.mode == "r":
        try:
            st = os.fstat(f.id.get_vfd_handle())
            key = (st.st_dev, st.st_ino, st.st_size, st.st_mtime_ns)
        except (OSError, TypeError, ValueError):  # no descriptor (another driver): no memo
            key = None
    got = _views.get(key) if key is not None else None
    if got is None:
        got = {}
        if key is not None:
            while len(_views) >= _KEEP:
                _views.pop(next(iter(_views)))
            _views[key] = got
    return got


def version(f: h5py.File) -> int:
    """The file's layout: 1 (a group per run, ``/runs``) or 2 (tables, ``/run_info``), told
    by its objects rather than by its ``format_version`` attribute (which, in a file ehbench
    wrote, only restates them, and which a damaged file may not have)."""
    memo = _view(f)
    if "version" not in memo:
        memo["version"] = 1 if RUNS_V1 in f and RUN_INFO not in f else 2
    return memo["version"]


def _rows(f: h5py.File, name: str) -> dict[str, Any]:
    """run_id -> row of the table ``name`` (/run_info or /metrics) of a format-2 file,
    read once per version of a file opened read-only."""
    memo = _view(f)
    if name not in memo:
        memo[name] = {as_str(r["run_id"]): r for r in (f[name][()] if name in f else [])}
    return memo[name]


def _layout(f: h5py.File, name: str) -> tuple[list[str], str, str, int]:
    """(channels, dtype, codec, chunk length) of the trace dataset ``name``."""
    memo = _view(f).setdefault("layouts", {})
    if name not in memo:
        ds = f[TRACES][name]
        memo[name] = (json.loads(ds.attrs["channels"]), ds.dtype.name,
                      as_str(ds.attrs["codec"]), int(ds.chunks[1]))  # fmt: skip
    return memo[name]


def stored_ids(f: h5py.File) -> list[str]:
    """The run ids stored in the file (stale ones too), in storage order."""
    if version(f) < 2:
        return list(f[RUNS_V1]) if RUNS_V1 in f else []
    return list(_rows(f, RUN_INFO))


def _need(f: h5py.File, run_id: str) -> Any:
    """The run's group (format 1) or its /run_info row (format 2); ResultsError if absent."""
    if version(f) < 2:
        if RUNS_V1 not in f or run_id not in f[RUNS_V1]:
            raise ResultsError(f"run {run_id}: not in {f.filename}")
        return f[RUNS_V1][run_id]
    row = _rows(f, RUN_INFO).get(run_id)
    if row is None:
        raise ResultsError(f"run {run_id}: not in {f.filename}")
    return row


def _text(f: h5py.File, at: int, n: int) -> str:
    return f[TEXT][at : at + n].tobytes().decode() if n else ""


def _describe(f: h5py.File, row: Any) -> dict[str, Any] | None:
    """A format-2 run's ``info.traces``: channels, dtype, step, n_stored, codec (or None)."""
    name = as_str(row["traces"])
    if not name:
        return None
    channels, dtype, codec, _ = _layout(f, name)
    return {
        "channels": list(channels),
        "dtype": dtype,
        "step": int(row["step"]),
        "n_stored": int(row["n_stored"]),
        "codec": codec,
    }


def run_record(f: h5py.File, run_id: str, keys: list[str]) -> dict[str, Any]:
    """status, verdict, message, metrics {key: value} and the info fields (n_samples,
    n_planned, Ts, kernel_s, session, traceback, traces) of one run, as format 1's group
    held them."""
    got = _need(f, run_id)
    if version(f) < 2:
        status = as_str(got.attrs["status"])
        verdict = got.attrs.get("verdict")
        return {
            "run_id": run_id,
            "status": status,
            "verdict": derived_verdict(status) if verdict is None else as_str(verdict),
            "message": as_str(got.attrs["message"]),
            "metrics": dict(zip(keys, map(float, got.attrs["metrics"]), strict=True)),
            **json.loads(got.attrs["info"]),
        }
    m = _rows(f, "metrics")[run_id]
    status = as_str(m["status"])
    return {
        "run_id": run_id,
        "status": status,
        "verdict": as_str(m["verdict"]),
        "message": as_str(m["message"]),
        "metrics": {k: float(m[k]) for k in keys},
        "n_samples": int(got["n_samples"]),
        "n_planned": int(got["n_planned"]),
        "Ts": float(got["Ts"]),
        "kernel_s": float(got["kernel_s"]),
        "session": int(got["session"]),
        "traceback": _text(f, int(got["traceback_at"]), int(got["traceback_len"])),
        "traces": _describe(f, got),
    }


def case_json(f: h5py.File, run_id: str) -> str:
    """The run's case as its stored JSON text."""
    got = _need(f, run_id)
    if version(f) < 2:
        return as_str(got.attrs["case"])
    return _text(f, int(got["case_at"]), int(got["case_len"]))


def _needs_filters(desc: dict[str, Any]) -> None:
    if desc.get("codec", "zlib") != "zlib":  # files written before codecs: zlib
        load_filters()


def trace_data(f: h5py.File, run_id: str) -> tuple[dict[str, Any], int, float, np.ndarray]:
    """(info.traces, n_samples, Ts, data (channels, n_stored)) of a run stored with traces;
    ResultsError if it has none."""
    got = _need(f, run_id)
    if version(f) < 2:
        info = json.loads(got.attrs["info"])
        desc = info["traces"]
        n_samples, Ts = info["n_samples"], info["Ts"]
    else:
        desc = _describe(f, got)
        n_samples, Ts = int(got["n_samples"]), float(got["Ts"])
    if desc is None:
        raise ResultsError(f"run {run_id}: stored without traces (--traces none)")
    _needs_filters(desc)
    if version(f) < 2:
        data = got["traces"][()]
    else:
        start = int(got["start"])
        data = f[TRACES][as_str(got["traces"])][:, start : start + int(got["n_stored"])]
    return desc, n_samples, Ts, data


def packed_trace(f: h5py.File, run_id: str, check: bool = True) -> PackedTrace | None:
    """The run's traces as their stored compressed chunks (None without traces), after a
    full decompressing read if ``check`` (a damaged chunk raises here)."""
    if not _has_traces(f, run_id):
        return None
    got = _need(f, run_id)
    if check:
        desc = trace_data(f, run_id)[0]
    elif version(f) < 2:
        desc = json.loads(got.attrs["info"])["traces"]
    else:
        desc = _describe(f, got)
    assert desc is not None
    if version(f) < 2:
        d, start = got["traces"], 0
    else:
        d, start = f[TRACES][as_str(got["traces"])], int(got["start"])
    chunk_len, n = int(d.chunks[1]), int(desc["n_stored"])
    chunks = tuple(_raw_chunk(d, start + j) for j in range(0, n, chunk_len))
    return PackedTrace(tuple(desc["channels"]), str(desc["dtype"]), n, chunk_len,
                       int(desc["step"]), chunks, str(desc.get("codec", "zlib")))  # fmt: skip


def _raw_chunk(d: h5py.Dataset, at: int) -> bytes:
    """A stored chunk's bytes, as its dataset's filters made them (ehbench writes every
    chunk filtered; one stored with a filter skipped would be garbage in another dataset)."""
    mask, data = d.id.read_direct_chunk((0, at))
    if mask:
        raise ResultsError(f"{d.name}: chunk at {at} stored with filter mask {mask}, not 0")
    return bytes(data)


def _has_traces(f: h5py.File, run_id: str) -> bool:
    got = _need(f, run_id)
    if version(f) < 2:
        return json.loads(got.attrs["info"]).get("traces") is not None
    return bool(as_str(got["traces"]))


def stored_result(
    f: h5py.File, run_id: str, keys: list[str], check: bool = True
) -> tuple[RunResult, str, int]:
    """(the run as a worker would return it, its case JSON, its session) with every part
    read, its traces decompressed if ``check`` (raises if any part fails: the salvage's test
    of a run)."""
    rec = run_record(f, run_id, keys)
    metrics = tuple(rec["metrics"].get(k, math.nan) for k in ALL_METRIC_KEYS)
    res = RunResult(run_id, rec["status"], rec["message"], metrics, int(rec["n_samples"]),
                    int(rec["n_planned"]), float(rec["Ts"]), float(rec.get("kernel_s", 0.0)),
                    trace=packed_trace(f, run_id, check), traceback=str(rec.get("traceback", "")),
                    verdict=rec["verdict"])  # fmt: skip
    return res, case_json(f, run_id), int(rec.get("session", 0))
