"""What a run of a study is asked (:class:`RunOptions`) and what it reports: a progress
display while it runs (:class:`Progress`), a :class:`RunSummary` at the end, or a
:class:`RunError` when it cannot go on."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Protocol

from ehbench.core.errors import EhbenchError
from ehbench.sim.verdict import VERDICTS
from ehbench.store import RunResult, TraceOptions

STATUS_CLASSES = ("ok", "unstable", "error")  #: the classes of store.status_class, in order


class RunError(EhbenchError, RuntimeError):
    """The run could not go on (a worker process died, ...); finished runs are committed."""

    exit_code = 1


def no_counts() -> dict[str, int]:
    """Runs per status class before any ran: {'ok': 0, 'unstable': 0, 'error': 0}."""
    return dict.fromkeys(STATUS_CLASSES, 0)


def no_verdicts() -> dict[str, int]:
    """Runs per verdict before any ran: {'ok': 0, 'limit_cycle': 0, ..., 'error': 0}."""
    return dict.fromkeys(VERDICTS, 0)


@dataclass(frozen=True)
class RunOptions:
    """How to run: jobs (0 auto, -1 all cores), resume policy, traces, chunking, commits.

    ``prune``: drop the stored runs that the spec no longer lists; without it they stay in
    the file as stale runs (``ehbench.store.stale_runs``), ignored by the report and regress.
    """

    n_jobs: int = 0
    force: bool = False
    fail_fast: bool = False
    traces: TraceOptions = TraceOptions()
    chunk_size: int = 0  # cases per task; 0: auto
    commit_every: float = 120.0  # [s] between commits while running; the journal is kept anyway
    backend: str = "loky"  # loky | dask (ehbench.study.backends)
    scheduler: str = ""  # dask: a scheduler address; '' starts a local cluster
    prune: bool = False  # drop stored runs no longer in the spec (else kept as stale)


@dataclass(frozen=True)
class RunSummary:
    """What a run did. Times [s]: wall from the first dispatch to the end of the last commit;
    summed: kernel (evaluate, in the workers), pack (compression, in the workers), parent
    (journal, HDF5 writes and progress) and commit (tables, fsync, rename). ``verdicts``:
    the runs of this invocation per verdict (``ehbench.sim.verdict``). ``n_dropped``: stored
    runs no longer in the spec that were deleted (``--prune``, or results of an older metric
    set); ``n_stale``: those kept in the file as stale runs."""

    out: Path
    n_listed: int
    n_unique: int
    n_skipped: int
    n_recovered: int
    n_run: int
    counts: dict[str, int]
    errors: tuple[tuple[str, str, str], ...]
    interrupted: bool
    stopped: bool
    n_jobs: int
    chunk_size: int
    n_stored: int
    n_dropped: int
    wall_s: float = 0.0
    kernel_s: float = 0.0
    pack_s: float = 0.0
    parent_s: float = 0.0
    commit_s: float = 0.0
    verdicts: dict[str, int] = field(default_factory=no_verdicts)
    n_stale: int = 0

    @property
    def store_notes(self) -> list[str]:
        """What happened to the stored runs no longer in the spec, one line each (or none)."""
        notes = []
        if self.n_stale:
            notes.append(
                f"kept {self.n_stale} runs no longer in the spec (stale; --prune drops them)"
            )
        if self.n_dropped:
            notes.append(f"dropped {self.n_dropped} runs no longer in the spec")
        return notes

    @property
    def exit_code(self) -> int:
        """130 after Ctrl-C, 1 if a case errored, else 0."""
        return 130 if self.interrupted else 1 if self.counts.get("error", 0) else 0


class Progress(Protocol):
    """What the runner reports to a progress display."""

    def start(self, name: str, total: int, skipped: int, n_jobs: int) -> None: ...

    def advance(self, results: Sequence[RunResult]) -> None: ...

    def stop(self) -> None: ...
