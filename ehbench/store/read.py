"""Reading a results file: the tables, a run, its case and traces, the provenance."""

from __future__ import annotations

import contextlib
import json
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import h5py
import numpy as np

from ehbench.store import runs as runs_io
from ehbench.store.checksum import check_heaps, verify
from ehbench.store.journal import pending_runs
from ehbench.store.layout import (
    FORMAT,
    FORMAT_VERSION,
    STALE,
    ResultsError,
    as_str,
    journal_path,
)
from ehbench.store.records import RunRecord, derived_verdict


def open_results(path: str | Path) -> h5py.File:
    """The results file, read-only; ResultsError if it is missing, not an ehbench file, or
    damaged (its checksum sidecar, :mod:`ehbench.store.checksum`, is checked first)."""
    p = Path(path)
    if p.is_dir():
        raise ResultsError(f"{p}: is a directory, expected a results file (.h5)")
    if not p.is_file():
        raise ResultsError(_missing(p))
    if not verify(p):  # no checksum sidecar: at least no heap that hangs libhdf5
        check_heaps(p)
    try:
        f = h5py.File(p, "r")
    except OSError as exc:
        raise ResultsError(f"{p}: cannot read it as HDF5 ({exc})") from None
    try:
        fmt, version = f.attrs.get("format"), int(f.attrs.get("format_version", 0))
    except (OSError, TypeError, ValueError) as exc:
        f.close()
        raise ResultsError(f"damaged results file {p}: cannot read its root attributes "
                           f"({exc})") from None  # fmt: skip
    if fmt != FORMAT:
        f.close()
        raise ResultsError(f"{p}: not an ehbench results file")
    if version > FORMAT_VERSION:
        f.close()
        raise ResultsError(
            f"{p}: results format {version} is newer than this ehbench reads ({FORMAT_VERSION})"
        )
    return f


def _missing(p: Path) -> str:
    """'no such results file', or how many finished runs wait in its journal."""
    if not journal_path(p).exists():
        return f"{p}: no such results file"
    n = pending_runs(p)
    return (
        f"{p}: no results file yet; {n} finished runs wait in its journal "
        f"{journal_path(p).name} (an interrupted run): `ehbench run` again commits them"
    )


@contextlib.contextmanager
def opened(source: str | Path | h5py.File) -> Iterator[h5py.File]:
    """The file itself if it is open, else :func:`open_results` closed after the block; an
    HDF5 read that fails inside the block (a damaged file) is a ResultsError naming it."""
    if isinstance(source, h5py.File):
        yield source
        return
    with open_results(source) as f:
        try:
            yield f
        except OSError as exc:
            raise ResultsError(f"damaged results file {source}: {exc}") from None


@contextlib.contextmanager
def reading(f: h5py.File, what: str) -> Iterator[None]:
    """An HDF5 read of ``what`` (a group, dataset or run) that fails is a ResultsError
    ``damaged results file <path>: cannot read <what> (<HDF5's message>)``."""
    try:
        yield
    except OSError as exc:
        raise ResultsError(
            f"damaged results file {f.filename}: cannot read {what} ({exc})"
        ) from None


def read_table(source: str | Path | h5py.File, study: str | None = None) -> list[RunRecord]:
    """Every listed case (in spec order) with its status and metrics; one study if given.
    Stale runs (stored, no longer in the spec: :func:`stale_runs`) are not among them."""
    with opened(source) as f, reading(f, "/index and /metrics"):
        index, metrics = f["index"][()], f["metrics"][()]
        keys = json.loads(f.attrs["metric_keys"])
    out = _records(index, metrics, keys, study)
    if study is not None and not out:
        raise ResultsError(
            f"--study {study}: not in the file (studies: {', '.join(studies(source)) or 'none'})"
        )
    return out


def stale_runs(source: str | Path | h5py.File) -> list[RunRecord]:
    """The stored runs that the spec no longer lists (kept by ``ehbench run`` unless
    ``--prune``), with the study and label they had; [] if there are none. The report and
    the regression ignore them (:func:`read_table` does not list them)."""
    with opened(source) as f, reading(f, "/stale and /metrics"):
        if STALE not in f:
            return []
        index, metrics = f[STALE][()], f["metrics"][()]
        keys = json.loads(f.attrs["metric_keys"])
    return _records(index, metrics, keys, None)


def _strs(column: Any) -> list[str]:
    """A string column of a table as str (fixed-length bytes, or h5py's str or bytes)."""
    if column.dtype.kind == "S":
        return [v.decode() for v in column.tolist()]
    return [as_str(v) for v in column.tolist()]


_DECODER = json.JSONDecoder()


def _json_column(texts: list[str]) -> list[Any]:
    """Each JSON text of a column decoded, as ``json.loads`` decodes it (the decoder's own
    scan, without the wrapper per text; a text with surrounding whitespace or anything
    after its value goes through ``json.loads``, which raises as it always did)."""
    out = []
    for t in texts:
        try:
            value, end = _DECODER.raw_decode(t)
        except ValueError:
            end = -1
        out.append(value if end == len(t) else json.loads(t))
    return out


def _records(index: Any, metrics: Any, keys: list[str], study: str | None) -> list[RunRecord]:
    """RunRecords of the listing rows ``index`` joined with the ``metrics`` rows (column by
    column: a table of 1e4 runs is read in tens of milliseconds, not row by row)."""
    names = metrics.dtype.names or ()
    at = {rid: j for j, rid in enumerate(_strs(metrics["run_id"]))}
    status, message = _strs(metrics["status"]), _strs(metrics["message"])
    if "verdict" in names:
        verdict = _strs(metrics["verdict"])
    else:
        verdict = [derived_verdict(s) for s in status]
    values = list(zip(*(metrics[k].tolist() for k in keys), strict=True))
    run_ids, studies_, labels, controllers, params, given = (
        _strs(index[k]) for k in ("run_id", "study", "label", "controller", "params", "given")
    )
    rows = [i for i, s in enumerate(studies_) if study is None or s == study]
    params = _json_column([params[i] for i in rows])
    given = _json_column([given[i] for i in rows])
    positions = index["position"].tolist()
    out = []
    for n, i in enumerate(rows):
        j = at[run_ids[i]]
        out.append(
            RunRecord(
                run_ids[i],
                studies_[i],
                int(positions[i]),
                labels[i],
                controllers[i],
                params[n],
                given[n],
                status[j],
                message[j],
                dict(zip(keys, values[j] if values else (), strict=True)),
                verdict[j],
            )
        )
    return out


def studies(source: str | Path | h5py.File) -> list[str]:
    """Study (group) names in the order of the spec."""
    with opened(source) as f, reading(f, "/index"):
        names = [as_str(s) for s in f["index"]["study"]]
    return list(dict.fromkeys(names))


def read_run(source: str | Path | h5py.File, run_id: str) -> dict[str, Any]:
    """status, verdict, message, metrics {key: value} and info (samples, Ts, kernel time,
    traces); the verdict of a run stored before verdicts is derived from its status."""
    with opened(source) as f, reading(f, f"run {run_id}"):
        return runs_io.run_record(f, run_id, json.loads(f.attrs["metric_keys"]))


def read_case(source: str | Path | h5py.File, run_id: str) -> dict[str, Any]:
    """The run's Case as the plain dict of ``Case.to_dict()`` (SI; the first listing's label)."""
    with opened(source) as f, reading(f, f"run {run_id}"):
        return json.loads(runs_io.case_json(f, run_id))


def read_trajectory(source: str | Path | h5py.File, run_id: str) -> dict[str, np.ndarray]:
    """The stored channels of a run by name, with ``t`` [s] rebuilt as k Ts (SI)."""
    with opened(source) as f, reading(f, f"the traces of run {run_id}"):
        tr, n_samples, Ts, data = runs_io.trace_data(f, run_id)
    t = np.arange(0, n_samples, tr["step"]) * Ts
    return {"t": t, **{name: data[j] for j, name in enumerate(tr["channels"])}}


def provenance(source: str | Path | h5py.File) -> dict[str, Any]:
    """File-level provenance: the root attributes and the list of sessions."""
    with opened(source) as f, reading(f, "the root attributes and /provenance"):
        attrs = {k: (v.item() if isinstance(v, np.generic) else v) for k, v in f.attrs.items()}
        attrs["sessions"] = json.loads(f["provenance"][()])
    for key in ("packages", "metric_keys", "spec_overrides"):
        if isinstance(attrs.get(key), str):
            attrs[key] = json.loads(attrs[key])
    return attrs


def inspect_output(out: Path) -> dict[str, Any] | None:
    """Spec name, format, stored runs {run_id: status} (stale ones too), the listing and
    the stale run ids of an existing output, or None.

    Raises ResultsError if the file exists but is not a readable ehbench results file."""
    if not out.exists():
        return None
    with open_results(out) as f:
        rows: Any = f["metrics"][()] if "metrics" in f else []
        runs = {as_str(r["run_id"]): as_str(r["status"]) for r in rows}
        return {
            "spec_name": as_str(f.attrs["spec_name"]),
            "runs": runs,
            "metric_keys": tuple(json.loads(f.attrs["metric_keys"])),
            "sessions": json.loads(f["provenance"][()]) if "provenance" in f else [],
            "index": [
                (as_str(r["study"]), as_str(r["label"]), as_str(r["run_id"]))
                for r in f["index"][()]
            ]
            if "index" in f
            else [],
            "stale": sorted({as_str(r["run_id"]) for r in f[STALE][()]}) if STALE in f else [],
        }
