"""The HDF5 layout of a results file in one place: format, object names, trace storage
constants, the paths of the files beside it, and the store's errors.

Layout of format 2 (``docs/results-format.md``; format 1 in the next block)::

    /                       attrs: format, format_version, spec_name, spec_text, metric_keys,
                            provenance of the latest session (versions, git, host, times)
    /provenance             JSON list of every session (invocation of ``ehbench run``)
    /index                  one row per listed case: study, position, label, run_id,
                            controller, params (JSON), given (JSON)
    /stale                  (only if any) the same columns for the stored runs the spec no
                            longer lists: kept until ``ehbench run --prune``
    /metrics                one row per stored run (stale ones too): run_id, status,
                            verdict, message, one column per metric
    /run_info               one row per stored run, in the order of /metrics: run_id,
                            n_samples, n_planned, Ts, kernel_s, session, traces (the name of
                            its dataset in /traces, '' for none), start, n_stored, step,
                            case_at, case_len, traceback_at, traceback_len
    /traces/<name>          one chunked, extendable dataset (channels, samples) per trace
                            layout (channels, dtype, codec, chunk length): attrs channels
                            (JSON), codec; a run's samples start on a chunk boundary
    /text                   uint8, append-only (deflate): the case JSON and traceback of
                            every run, at (case_at, case_len) and (traceback_at, ...)
    /analysis/<study>       the analysis of a sampled study (:mod:`ehbench.store.analysis_io`)

Format 1 (still read; continued files are migrated to format 2 at their next commit)::

    /runs/<run_id>          one group per run: attrs status, verdict, message, case (JSON),
                            metrics (float64, metric_keys order), info (JSON)
    /runs/<run_id>/traces   (channels, samples) float64 or float32, chunked, Blosc-LZ4 (the
                            default) or shuffle+deflate (``--codec zlib``); attr channels
    /index, /stale, /metrics as in format 2 (files written before verdicts: no verdict column)
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

from ehbench.core.errors import EhbenchError
from ehbench.sim.trajectory import CHANNELS

FORMAT = "ehbench-results"
FORMAT_VERSION = 2  #: 1: one HDF5 group per run; 2: tables and one dataset per trace layout
RUNS_V1 = "runs"  #: format 1: the group of run groups
RUN_INFO = "run_info"  #: format 2: the table of where each run is
TRACES = "traces"  #: format 2: the group of trace datasets
TEXT = "text"  #: format 2: the append-only text (case JSON, tracebacks)
TEXT_CHUNK = 1 << 16  #: bytes per chunk of /text
LIBVER = ("v110", "latest")  # HDF5 >= 1.10 object formats: smaller and faster to create
CORE_CHANNELS = ("F", "F_d", "i", "x_p", "p_b", "p_t", "x_v")
ALL_CHANNELS = CHANNELS[1:]  # every channel but t (t = k Ts is rebuilt on reading)
CHANNEL_SETS = {"core": CORE_CHANNELS, "all": ALL_CHANNELS}
TRACE_MODES = ("full", "decimated", "none")
DECIMATION = 5  #: every 5th sample in 'decimated' mode
CHUNK_SAMPLES = 8192  #: samples per chunk along time
DEFLATE_LEVEL = 1  #: zlib level; the RLE strategy suits byte-shuffled floats (fast)
#: Trace codecs: ``lz4`` (the default) is Blosc with LZ4 and byte shuffle, HDF5 filter 32001
#: (``hdf5plugin``: plain h5py reads it after ``import hdf5plugin``), about 15 times cheaper
#: to compress than ``zlib`` for 5 % more bytes; ``zlib`` is shuffle + deflate, HDF5's own
#: filters, readable by any HDF5 tool (docs/results-format.md, "Trace codecs").
CODECS = ("lz4", "zlib")
DEFAULT_CODEC = "lz4"
BLOSC_FILTER = 32001  #: the registered HDF5 filter id of Blosc
BLOSC_LEVEL = 5  #: Blosc clevel (LZ4's acceleration is barely affected by it)
ERROR = "error"
ANALYSIS_GROUP = "analysis"
STALE = "stale"  #: the table of stored runs that the spec no longer lists
SUFFIXES = (".h5", ".hdf5")  #: what a results file's name ends with


class ResultsError(EhbenchError, ValueError):
    """A results file that is missing, not ours, in use, or asked for something it lacks."""


class LockedError(ResultsError):
    """Another ``ehbench run`` holds the output."""


def load_filters() -> None:
    """Register hdf5plugin's HDF5 filters (Blosc: traces of codec ``lz4``) with h5py;
    ResultsError with the command to install it if it is missing."""
    try:
        import hdf5plugin  # noqa: F401 - importing registers the filters
    except ImportError:
        raise ResultsError(
            "traces compressed with Blosc-LZ4 (codec lz4) need hdf5plugin: "
            "pip install hdf5plugin (or write with --codec zlib)"
        ) from None


def beside(out: Path, suffix: str, hidden: bool = False) -> Path:
    """``<out><suffix>`` (``.<out><suffix>`` if hidden) in the directory of ``out``."""
    out = Path(out)
    return out.with_name(f"{'.' if hidden else ''}{out.name}{suffix}")


def journal_path(out: Path) -> Path:
    return beside(out, ".journal")


def lock_path(out: Path) -> Path:
    return beside(out, ".lock")


def check_suffix(out: Path, what: str = "output") -> None:
    """ResultsError if ``out`` does not end in ``.h5`` or ``.hdf5`` (``run -o x.csv`` would
    otherwise write HDF5 under a CSV name)."""
    out = Path(out)
    if out.suffix.lower() not in SUFFIXES:
        raise ResultsError(
            f"{what} {out}: a results file is HDF5, its name must end in .h5 or .hdf5"
        )


def check_writable(out: Path, what: str = "output") -> None:
    """ResultsError, before anything is written, if ``out`` cannot become a results file: it
    is a directory, its name does not end in ``.h5``/``.hdf5``, a parent on its path is a
    regular file, or the nearest existing parent directory is not writable (permissions, a
    read-only file system, an immutable directory: ``os.access``, which also holds for root)."""
    out = Path(out)
    if out.is_dir():
        raise ResultsError(f"{what} {out}: is a directory, expected a results file (.h5)")
    check_suffix(out, what)
    probe = out.parent
    while not probe.exists() and probe != probe.parent:
        probe = probe.parent
    if not probe.is_dir():
        raise ResultsError(f"{what} {out}: {probe} is a file, not a directory")
    if not os.access(probe, os.W_OK | os.X_OK):
        raise ResultsError(f"{what} {out}: cannot write in {probe} (no write permission)")


def as_str(value: Any) -> str:
    """An HDF5 string (bytes or str) as str."""
    return value.decode() if isinstance(value, bytes) else str(value)
