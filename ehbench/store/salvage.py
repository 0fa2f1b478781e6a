"""Salvage: what can still be read of a damaged results file, recovered into a new one.

:func:`salvage` never modifies the damaged file. It reads it run by run (either format:
:mod:`~ehbench.store.runs`), each run's record, case, metrics and traces (decompressed, to
prove they read) inside its own ``try``, so that an HDF5 error loses that run only, and
writes the runs that read whole into a new results file (format 2) with the store's own
:class:`~ehbench.store.write.Writer`: index (or stale listing)
rebuilt from what could be read, provenance carried over plus a ``salvaged`` session, a
fresh checksum sidecar. Its checksum sidecar is not consulted (the file is known to be
damaged). A global heap that would make libhdf5 loop forever
(:func:`~ehbench.store.checksum.damaged_heaps`) is read from a temporary copy in which
that collection's signature is zeroed, so libhdf5 fails on it instead of hanging. What is
not carried over: ``/analysis`` and ``/onset`` (``ehbench run`` and ``ehbench onset``
redo them).
"""

from __future__ import annotations

import json
import shutil
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import h5py
import numpy as np

from ehbench.core.clock import now_iso
from ehbench.sim.metrics import ALL_METRIC_KEYS
from ehbench.store import runs as runs_io
from ehbench.store.checksum import damaged_heaps
from ehbench.store.layout import (
    FORMAT,
    FORMAT_VERSION,
    RUN_INFO,
    STALE,
    ResultsError,
    as_str,
    beside,
    check_writable,
)
from ehbench.store.records import Listing, RunResult
from ehbench.store.write import Writer

_ROOT_SKIP = ("metric_keys",)  # written by the Writer from this version's keys


@dataclass(frozen=True)
class SalvageReport:
    """What :func:`salvage` recovered (run ids) and lost ((what, why) pairs), with notes."""

    source: Path
    out: Path
    recovered: tuple[str, ...]
    lost: tuple[tuple[str, str], ...]
    notes: tuple[str, ...]

    @property
    def lost_runs(self) -> tuple[str, ...]:
        """The run ids that could not be recovered."""
        return tuple(what.removeprefix("run ") for what, _ in self.lost if what.startswith("run "))

    def lines(self) -> list[str]:
        """The report as text, one line each: counts, then each loss and note."""
        head = (
            f"salvaged {len(self.recovered)} runs of {self.source} into {self.out}; "
            f"{len(self.lost_runs)} runs lost"
        )
        return [head, *(f"cannot read {what}: {why}" for what, why in self.lost), *self.notes]


def salvage(path: str | Path, out: str | Path) -> SalvageReport:
    """Recover every run of the damaged results file ``path`` that can still be read into the
    new results file ``out`` (see the module doc); ResultsError if ``out`` exists or cannot
    be written, or if ``path`` cannot be opened as HDF5 at all (nothing to salvage)."""
    src, dst = Path(path), Path(out)
    if not src.is_file():
        raise ResultsError(f"{src}: no such results file")
    if dst.exists() or dst.resolve() == src.resolve():
        raise ResultsError(f"--salvage {dst}: exists; give a new file (the salvage never "
                           f"overwrites)")  # fmt: skip
    check_writable(dst, "--salvage")
    dst.parent.mkdir(parents=True, exist_ok=True)
    with _readable(src, dst) as (readable, notes):
        try:
            f = h5py.File(readable, "r")
        except OSError as exc:
            raise ResultsError(f"{src}: cannot read it as HDF5 ({exc}); nothing to salvage") \
                from None  # fmt: skip
        with f:
            return _salvage_open(f, src, dst, notes)


@contextmanager
def _readable(src: Path, dst: Path) -> Iterator[tuple[Path, list[str]]]:
    """The file to read: ``src``, or a copy whose hanging heap collections fail instead."""
    found = damaged_heaps(src)
    if not found:
        yield src, []
        return
    tmp = beside(dst, ".salvage.tmp", hidden=True)
    shutil.copyfile(src, tmp)
    try:
        with open(tmp, "r+b") as fh:
            for off, _ in found:
                fh.seek(off)
                fh.write(b"\0\0\0\0")  # "bad global heap collection signature", no loop
        yield tmp, [f"global heap at byte {off} of {src}: {why}" for off, why in found]
    finally:
        tmp.unlink(missing_ok=True)


def _salvage_open(f: h5py.File, src: Path, dst: Path, notes: list[str]) -> SalvageReport:
    lost: list[tuple[str, str]] = []
    root = _root(f, lost)
    sessions = _try(f, "/provenance", lost, lambda: json.loads(f["provenance"][()])) or []
    keys = _metric_keys(f, lost)
    listed = _listing_rows(f, "index", lost)
    stale = _listing_rows(f, STALE, lost) if STALE in f else []
    where = "/runs" if _try(f, "the format version", [], lambda: runs_io.version(f)) == 1 \
        else f"/{RUN_INFO}"  # fmt: skip
    ids = _try(f, where, lost, lambda: runs_io.stored_ids(f)) or []
    results: dict[str, tuple[RunResult, str]] = {}
    for rid in ids:
        got = _try(f, f"run {rid}", lost,
                   lambda rid=rid: runs_io.stored_result(f, rid, keys)[:2])  # fmt: skip
        if got is not None:
            results[rid] = got
    listings, stale_listings = _listings(results, listed, stale, notes)
    for rid in dict.fromkeys(as_str(r["run_id"]) for r in [*listed, *stale]):
        if rid not in ids:
            lost.append((f"run {rid}", f"listed, but not stored in {where}"))
    for name in ("analysis", "onset"):
        if _try(f, f"/{name}", [], lambda name=name: name in f):
            notes.append(f"/{name} not salvaged (ehbench {'run' if name == 'analysis' else name}"
                         f" redoes it)")  # fmt: skip
    session = {"started": now_iso(), "finished": now_iso(), "state": "salvaged",
               "salvaged_from": str(src), "lost": [w for w, _ in lost]}  # fmt: skip
    sessions = [*sessions, session]
    writer = Writer(dst, listings, frozenset(), len(sessions) - 1, stale_listings)
    for res, _ in results.values():
        writer.add(res)
    n_unique = len({x.run_id for x in listings})
    root.update(salvaged_from=str(src), n_listed=len(listings), n_unique=n_unique)
    writer.commit(root, sessions)
    return SalvageReport(src, dst, tuple(results), tuple(lost), tuple(notes))


def _try(f: h5py.File, what: str, lost: list[tuple[str, str]], read: Any) -> Any:
    """``read()``, or None with (what, why) added to ``lost`` if HDF5 cannot read it."""
    try:
        return read()
    except (OSError, KeyError, ValueError, TypeError, RuntimeError) as exc:
        lost.append((what, f"{type(exc).__name__}: {exc}"))
        return None


def _root(f: h5py.File, lost: list[tuple[str, str]]) -> dict[str, Any]:
    """The root attributes that can be read, one by one; format and version if lost."""
    root: dict[str, Any] = {}
    names = _try(f, "the root attributes", lost, lambda: list(f.attrs)) or []
    for name in names:
        if name in _ROOT_SKIP:
            continue
        value = _try(f, f"root attribute {name}", lost, lambda name=name: f.attrs[name])
        if value is not None:
            root[name] = value.item() if isinstance(value, np.generic) else value
    root.setdefault("format", FORMAT)
    root.setdefault("format_version", FORMAT_VERSION)
    root.setdefault("spec_name", "")
    return root


def _metric_keys(f: h5py.File, lost: list[tuple[str, str]]) -> list[str]:
    """The file's metric keys: its attribute, else the /metrics columns, else this version's."""
    try:
        return list(json.loads(f.attrs["metric_keys"]))
    except (OSError, KeyError, ValueError, TypeError):
        pass
    names = _try(f, "/metrics", [], lambda: f["metrics"].dtype.names) or ()
    fixed = {"run_id", "status", "verdict", "message"}
    return [k for k in names if k not in fixed] or list(ALL_METRIC_KEYS)


def _listing_rows(f: h5py.File, name: str, lost: list[tuple[str, str]]) -> list[Any]:
    """The rows of the listing table ``name`` in order ([] if it cannot be read)."""
    rows = _try(f, f"/{name}", lost, lambda: f[name][()])
    return list(rows) if rows is not None else []


def _listings(
    results: dict[str, tuple[RunResult, str]], listed: list[Any], stale: list[Any], notes: list[str]
) -> tuple[list[Listing], list[Listing]]:
    """The listings (table order) and stale listings of the recovered runs; a run that no
    readable table lists is listed under study ``salvaged``."""
    out: tuple[list[Listing], list[Listing]] = ([], [])
    named: set[str] = set()
    for which, rows in enumerate((listed, stale)):
        for r in rows:
            rid = as_str(r["run_id"])
            named.add(rid)
            if rid in results:
                out[which].append(Listing(as_str(r["study"]), int(r["position"]),
                                          as_str(r["label"]), rid, as_str(r["controller"]),
                                          json.loads(r["params"]), json.loads(r["given"]),
                                          results[rid][1]))  # fmt: skip
    orphans = [rid for rid in results if rid not in named]
    for j, rid in enumerate(orphans):
        kind = json.loads(results[rid][1]).get("controller", {}).get("kind", "")
        out[0].append(Listing("salvaged", j, f"salvaged: {rid}", rid, kind, {}, {},
                              results[rid][1]))  # fmt: skip
    if orphans:
        notes.append(f"{len(orphans)} runs listed under study 'salvaged' (their listing was "
                     f"lost)")  # fmt: skip
    return out
