"""What the store holds, as plain values: how traces are stored (:class:`TraceOptions`), what
a worker returns (:class:`RunResult`, :class:`PackedTrace`), a listed case
(:class:`Listing`) and a case with its result as read back (:class:`RunRecord`)."""

from __future__ import annotations

import dataclasses
import json
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

from ehbench.sim.verdict import UNSTABLE, VERDICTS
from ehbench.store.layout import CHANNEL_SETS, CODECS, DEFAULT_CODEC, ERROR, TRACE_MODES

#: The verdict of a run stored before verdicts existed, neither unstable nor error.
NO_VERDICT = "n/a"


@dataclass(frozen=True)
class TraceOptions:
    """How traces are stored: mode (full | decimated | none), channel set, precision, codec
    (lz4 | zlib: :data:`ehbench.store.layout.CODECS`)."""

    mode: str = "full"
    channels: str = "core"
    float32: bool = False
    codec: str = DEFAULT_CODEC

    def __post_init__(self) -> None:
        if self.mode not in TRACE_MODES:
            raise ValueError(f"--traces: {self.mode!r} is not one of {', '.join(TRACE_MODES)}")
        if self.channels not in CHANNEL_SETS:
            raise ValueError(
                f"--channels: {self.channels!r} is not one of {', '.join(CHANNEL_SETS)}"
            )
        if self.codec not in CODECS:
            raise ValueError(f"--codec: {self.codec!r} is not one of {', '.join(CODECS)}")


@dataclass(frozen=True)
class PackedTrace:
    """Traces as compressed HDF5 chunks: shape (len(channels), n_stored), every step-th sample."""

    channels: tuple[str, ...]
    dtype: str
    n_stored: int
    chunk_len: int
    step: int
    chunks: tuple[bytes, ...]
    codec: str = "zlib"  #: the chunks' codec (records written before codecs: zlib)

    def describe(self) -> dict[str, Any]:
        """channels, dtype, step, n_stored and codec: what a reader needs (a run's
        ``info.traces``)."""
        return {
            "channels": list(self.channels),
            "dtype": self.dtype,
            "step": self.step,
            "n_stored": self.n_stored,
            "codec": self.codec,
        }


@dataclass(frozen=True)
class RunResult:
    """What a worker returns for one case: status, metrics (metric_keys order), traces, and
    the run's verdict (``ehbench.sim.verdict``; '' in a journal written before verdicts)."""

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
    verdict: str = ""


@dataclass(frozen=True)
class Listing:
    """A listed case as the store records it (the case as its JSON text)."""

    study: str
    position: int
    label: str
    run_id: str
    controller: str
    params: dict[str, Any]
    given: dict[str, Any]
    case_json: str


def make_listing(
    study: str,
    position: int,
    label: str,
    run_id: str,
    controller: str,
    params: Mapping[str, Any],
    given: Mapping[str, Any],
    case: Mapping[str, Any],
) -> Listing:
    """A :class:`Listing` from plain values; ``case`` is the dict of ``Case.to_dict()``."""
    case_json = json.dumps(case, sort_keys=True, default=list)
    return Listing(study, position, label, run_id, controller, dict(params), dict(given), case_json)


@dataclass(frozen=True)
class RunRecord:
    """One listed case with its result, as the report and the regression read it.

    ``verdict`` is the run's closed-loop verdict (``ehbench.sim.verdict.VERDICTS``); for a
    file written before verdicts existed it is derived from the status
    (:func:`derived_verdict`).
    """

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
    verdict: str = NO_VERDICT

    def to_json(self) -> dict[str, Any]:
        """{"run_id", "study", "label", "controller", "params", "given", "status",
        "verdict", "message", "metrics"} with NaN metrics as null."""
        fields = dataclasses.asdict(self)
        fields.pop("position")
        fields.pop("verdict")
        d: dict[str, Any] = {}
        for key, value in fields.items():
            d[key] = value
            if key == "status":
                d["verdict"] = self.verdict
        d["metrics"] = {k: (v if math.isfinite(v) else None) for k, v in self.metrics.items()}
        return d


def derived_verdict(status: str) -> str:
    """The verdict of a run stored without one: 'unstable', 'error', else 'n/a'."""
    cls = status_class(status)
    return UNSTABLE if cls == "unstable" else ERROR if cls == ERROR else NO_VERDICT


def result_verdict(result: RunResult) -> str:
    """The verdict of a worker's result ('' from an old journal: derived from its status)."""
    return result.verdict or derived_verdict(result.status)


def status_class(status: str) -> str:
    """'ok', 'unstable' (any 'unstable: ...') or 'error'."""
    return "unstable" if status.startswith("unstable") else status if status == "ok" else ERROR


def status_counts(records: Sequence[RunRecord]) -> dict[str, int]:
    """Runs per status class (ok, unstable, error), each run counted once."""
    seen = {r.run_id: r.status for r in records}
    counts = {"ok": 0, "unstable": 0, ERROR: 0}
    for status in seen.values():
        counts[status_class(status)] += 1
    return counts


def verdict_counts(records: Sequence[RunRecord]) -> dict[str, int]:
    """Runs per verdict, each run counted once: every verdict of ``VERDICTS`` (0 if none)
    in order, then ``n/a`` (runs stored before verdicts) only if there are any."""
    seen = {r.run_id: r.verdict for r in records}
    counts = dict.fromkeys(VERDICTS, 0)
    for verdict in seen.values():
        counts[verdict] = counts.get(verdict, 0) + 1
    return counts


def format_counts(counts: Mapping[str, int]) -> str:
    """``ok 44, limit_cycle 2, ...``: counts as one line of text."""
    return ", ".join(f"{k} {v}" for k, v in counts.items())
