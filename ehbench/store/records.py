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

from ehbench.store.layout import CHANNEL_SETS, ERROR, TRACE_MODES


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

    def describe(self) -> dict[str, Any]:
        """channels, dtype, step and n_stored: what a reader needs (a run's ``info.traces``)."""
        return {
            "channels": list(self.channels),
            "dtype": self.dtype,
            "step": self.step,
            "n_stored": self.n_stored,
        }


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
