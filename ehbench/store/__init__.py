"""The results store: the HDF5 layout in one place, its crash-safe writing and its reading API.

Modules, one job each: :mod:`~ehbench.store.layout` (format, names, paths, errors),
:mod:`~ehbench.store.records` (the plain values stored and read), :mod:`~ehbench.store.pack`
(trace compression in the worker), :mod:`~ehbench.store.journal`, :mod:`~ehbench.store.lock`,
:mod:`~ehbench.store.atomic` (the one "edit a copy, fsync, rename" rule),
:mod:`~ehbench.store.write` (:class:`Writer`, :func:`commit`), :mod:`~ehbench.store.runs`
(one stored run in either format), :mod:`~ehbench.store.read`,
:mod:`~ehbench.store.tables` (metrics as JSON, CSV, Markdown),
:mod:`~ehbench.store.analysis_io` (the ``/analysis`` groups), :mod:`~ehbench.store.onset_io`
(the ``/onset`` group), :mod:`~ehbench.store.checksum` (damage found before HDF5 reads) and
:mod:`~ehbench.store.salvage` (what a damaged file still holds, into a new one).

Crash safety: the results file is only ever *replaced*, never modified: a commit writes a
complete new file next to it and renames it into place (``os.replace``, atomic). Runs that
finish between commits are appended to a journal ``<out>.journal`` (length-prefixed,
CRC-checked records); a process killed at any moment leaves the last committed file intact
and the journal readable up to its last whole record, and the next ``ehbench run`` commits
the journal before it goes on. Only the parent process writes; workers return
:class:`RunResult` objects whose traces are already compressed (HDF5 direct chunk write).

Reading a results file needs neither numba nor the spec side (pint, yaml).
"""

from ehbench.core.clock import now_iso
from ehbench.store.analysis_io import AnalysisGroup, MetricGroup, read_analyses, write_analyses
from ehbench.store.atomic import fsync_path, put_in_place, replace_atomically
from ehbench.store.frame import to_frame
from ehbench.store.journal import Journal, pending_runs
from ehbench.store.layout import (
    ALL_CHANNELS,
    ANALYSIS_GROUP,
    CHANNEL_SETS,
    CHUNK_SAMPLES,
    CORE_CHANNELS,
    DECIMATION,
    DEFLATE_LEVEL,
    ERROR,
    FORMAT,
    FORMAT_VERSION,
    LIBVER,
    TRACE_MODES,
    LockedError,
    ResultsError,
)
from ehbench.store.lock import lock, lock_holder
from ehbench.store.onset_io import OnsetResult, read_onset, write_onset
from ehbench.store.pack import pack_trace
from ehbench.store.read import (
    inspect_output,
    open_results,
    opened,
    provenance,
    read_case,
    read_run,
    read_table,
    read_trajectory,
    stale_runs,
    studies,
)
from ehbench.store.records import (
    NO_VERDICT,
    Listing,
    PackedTrace,
    RunRecord,
    RunResult,
    TraceOptions,
    derived_verdict,
    format_counts,
    make_listing,
    result_verdict,
    status_class,
    status_counts,
    verdict_counts,
)
from ehbench.store.salvage import SalvageReport, salvage
from ehbench.store.tables import metrics_csv, metrics_json, metrics_md
from ehbench.store.write import Writer, commit

__all__ = [
    "to_frame",
    "ALL_CHANNELS",
    "ANALYSIS_GROUP",
    "CHANNEL_SETS",
    "CHUNK_SAMPLES",
    "CORE_CHANNELS",
    "DECIMATION",
    "DEFLATE_LEVEL",
    "ERROR",
    "FORMAT",
    "FORMAT_VERSION",
    "LIBVER",
    "NO_VERDICT",
    "TRACE_MODES",
    "AnalysisGroup",
    "Journal",
    "Listing",
    "LockedError",
    "MetricGroup",
    "OnsetResult",
    "PackedTrace",
    "ResultsError",
    "RunRecord",
    "RunResult",
    "SalvageReport",
    "TraceOptions",
    "Writer",
    "commit",
    "derived_verdict",
    "format_counts",
    "fsync_path",
    "inspect_output",
    "lock",
    "lock_holder",
    "make_listing",
    "metrics_csv",
    "metrics_json",
    "metrics_md",
    "now_iso",
    "open_results",
    "opened",
    "pack_trace",
    "pending_runs",
    "provenance",
    "put_in_place",
    "read_analyses",
    "read_case",
    "read_onset",
    "read_run",
    "read_table",
    "read_trajectory",
    "replace_atomically",
    "result_verdict",
    "salvage",
    "status_class",
    "stale_runs",
    "status_counts",
    "studies",
    "verdict_counts",
    "write_analyses",
    "write_onset",
]
