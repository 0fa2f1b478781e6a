"""The regression baseline: what it holds and its file (``baselines/NAME.json``,
``docs/regression.md``).

A baseline holds the status and every metric of each run of a study, at full precision,
and the tolerances they are compared with: a default :class:`Tolerance` per metric and
partial overrides per study and per run. The file is strict JSON: floats written with
``repr`` so they round-trip exactly; NaN and infinities as the strings ``"NaN"``,
``"Infinity"``, ``"-Infinity"`` (:mod:`ehbench.core.codec`). Reading is strict: a
malformed file is a :class:`BaselineError` naming the key path.
"""

from __future__ import annotations

import json
import math
import os
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from ehbench.core.codec import decode_float, encode_float
from ehbench.core.errors import EhbenchError
from ehbench.core.fields import check_bounds, fld
from ehbench.sim.metrics import ALL_METRIC_KEYS

FORMAT = "ehbench-baseline"
FORMAT_VERSION = 1
DEFAULT_REL = 1e-6  #: relative band of every metric [-]: far above rounding, far below 1 % nudges
#: absolute band per metric [the metric's unit]; counts (oscillations, sign changes) get 0
DEFAULT_ABS: Mapping[str, float] = {
    "overshoot_pct": 1e-6,
    "rise_time_s": 1e-9,
    "settling_time_s": 1e-9,
    "steady_state_error_N": 1e-6,
    "peak_current_mA": 1e-9,
    "max_travel_mm": 1e-9,
    "iae_Ns": 1e-9,
    "rms_error_N": 1e-6,
    "oscillation_count": 0.0,
    "chatter_rate_hz": 0.0,
    "lag_s": 1e-9,
    "lag_10_s": 1e-9,
    "lag_90_s": 1e-9,
    "peak_time_s": 1e-9,
    "ref_rise_time_s": 1e-9,
    "iae_transition_Ns": 1e-9,
    "overshoot_target_pct": 1e-6,
    "undershoot_pct": 1e-6,
    "max_error_N": 1e-6,
    "oscillates": 0.0,
    "band_exits": 0.0,
}
WILDCARD = "*"  #: in a study or run override: every metric
_TOL_KEYS = ("abs", "rel")


class BaselineError(EhbenchError, ValueError):
    """A baseline file that is missing or malformed (the message names the key path)."""


# --- data -------------------------------------------------------------------------------


@dataclass(frozen=True)
class Tolerance:
    """A comparison band: ``max(abs, rel |baseline|)``."""

    abs: float = fld(0.0, "", "absolute band [the metric's unit]", lo=0.0)
    rel: float = fld(DEFAULT_REL, "", "relative band, fraction of |baseline| [-]", lo=0.0)

    def __post_init__(self) -> None:
        check_bounds(self)

    def band(self, baseline: float) -> float:
        """The allowed |new - baseline| [the metric's unit]."""
        return max(self.abs, self.rel * abs(baseline)) if math.isfinite(baseline) else self.abs


@dataclass(frozen=True)
class Tolerances:
    """Defaults per metric, and partial overrides ({"abs"?, "rel"?}) per study and per run
    (keyed by run id or label); a metric key or ``"*"`` inside each override."""

    default: Mapping[str, Tolerance]
    studies: Mapping[str, Mapping[str, Mapping[str, float]]] = field(default_factory=dict)
    runs: Mapping[str, Mapping[str, Mapping[str, float]]] = field(default_factory=dict)


def default_tolerances(keys: Sequence[str] = ALL_METRIC_KEYS) -> Tolerances:
    """DEFAULT_ABS and DEFAULT_REL for each key (a ``_down`` key takes its plain key's)."""
    tol = {k: Tolerance(DEFAULT_ABS.get(k.removesuffix("_down"), 0.0), DEFAULT_REL) for k in keys}
    return Tolerances(tol)


@dataclass(frozen=True)
class Run:
    """One unique run (run id) with the listed cases it stands for."""

    run_id: str
    listings: tuple[tuple[str, str], ...]  # (study, label), spec order
    controller: str
    status: str
    metrics: Mapping[str, float]

    @property
    def label(self) -> str:
        """The first listing's label."""
        return self.listings[0][1] if self.listings else ""

    @property
    def studies(self) -> tuple[str, ...]:
        return tuple(dict.fromkeys(s for s, _ in self.listings))


@dataclass(frozen=True)
class Baseline:
    """A baseline file: the runs of a study and the tolerances to compare them with."""

    spec_name: str
    metric_keys: tuple[str, ...]
    tolerances: Tolerances
    runs: tuple[Run, ...]
    source: Mapping[str, Any] = field(default_factory=dict)


def runs_from_records(records: Iterable[Any]) -> tuple[Run, ...]:
    """Unique runs from ``store.read_table`` records (a run listed in several studies once)."""
    first: dict[str, Any] = {}
    listings: dict[str, list[tuple[str, str]]] = {}
    for r in records:
        first.setdefault(r.run_id, r)
        listings.setdefault(r.run_id, []).append((r.study, r.label))
    return tuple(Run(rid, tuple(listings[rid]), r.controller, r.status, dict(r.metrics))
                 for rid, r in first.items())  # fmt: skip


# --- the baseline file ------------------------------------------------------------------


def _decode(v: Any, path: str) -> float:
    """:func:`~ehbench.core.codec.decode_float`; BaselineError naming ``path`` otherwise."""
    try:
        return decode_float(v)
    except ValueError:
        raise BaselineError(
            f'{path}: expected a number, "NaN", "Infinity" or "-Infinity", got {v!r}'
        ) from None


def _tol_json(t: Tolerance) -> dict[str, float]:
    return {"abs": float(t.abs), "rel": float(t.rel)}


def baseline_to_json(b: Baseline) -> str:
    """The baseline file's text (sorted nowhere: runs in spec order, metrics in key order)."""
    doc = {
        "format": FORMAT,
        "format_version": FORMAT_VERSION,
        "about": "ehbench regression baseline; metrics are generated by `ehbench baseline "
        "update`, tolerances may be edited (docs/regression.md)",
        "spec_name": b.spec_name,
        "source": dict(b.source),
        "metric_keys": list(b.metric_keys),
        "tolerances": {
            "default": {k: _tol_json(t) for k, t in b.tolerances.default.items()},
            "studies": {s: dict(o) for s, o in b.tolerances.studies.items()},
            "runs": {s: dict(o) for s, o in b.tolerances.runs.items()},
        },
        "runs": {
            r.run_id: {
                "listings": [list(x) for x in r.listings],
                "controller": r.controller,
                "status": r.status,
                "metrics": {k: encode_float(v) for k, v in r.metrics.items()},
            }
            for r in b.runs
        },  # fmt: skip
    }
    return json.dumps(doc, indent=2, allow_nan=False) + "\n"


def write_baseline(path: Path, b: Baseline) -> None:
    """Write the baseline file atomically (a complete new file renamed into place)."""
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(path.name + ".new")
    tmp.write_text(baseline_to_json(b))
    os.replace(tmp, path)


def _need(doc: Mapping[str, Any], key: str, kind: type | tuple[type, ...], path: str) -> Any:
    if key not in doc:
        raise BaselineError(f"{path}{key}: missing")
    if not isinstance(doc[key], kind):
        name = kind.__name__ if isinstance(kind, type) else " or ".join(k.__name__ for k in kind)
        raise BaselineError(f"{path}{key}: expected {name}, got {doc[key]!r}")
    return doc[key]


def _parse_tol(v: Any, path: str, partial: bool) -> dict[str, float]:
    if not isinstance(v, dict):
        raise BaselineError(f"{path}: expected a mapping with abs and rel, got {v!r}")
    for k in v:
        if k not in _TOL_KEYS:
            raise BaselineError(f"{path}.{k}: unknown key (expected abs, rel)")
    if not partial:
        for k in _TOL_KEYS:
            _need(v, k, (int, float), f"{path}.")
    out = {k: _decode(v[k], f"{path}.{k}") for k in _TOL_KEYS if k in v}
    for k, x in out.items():
        if not (math.isfinite(x) and x >= 0):
            raise BaselineError(f"{path}.{k}: {x!r} is not a finite number >= 0")
    return out


def _parse_overrides(v: Any, path: str, keys: Sequence[str]) -> dict[str, dict[str, Any]]:
    if not isinstance(v, dict):
        raise BaselineError(f"{path}: expected a mapping, got {v!r}")
    out: dict[str, dict[str, Any]] = {}
    for name, table in v.items():
        if not isinstance(table, dict):
            raise BaselineError(f"{path}.{name}: expected a mapping of metric -> {{abs, rel}}")
        for metric, tol in table.items():
            if metric != WILDCARD and metric not in keys:
                raise BaselineError(f"{path}.{name}.{metric}: not a metric of this baseline")
            out.setdefault(name, {})[metric] = _parse_tol(tol, f"{path}.{name}.{metric}", True)
    return out


def _parse_tolerances(doc: Any, keys: Sequence[str]) -> Tolerances:
    if not isinstance(doc, dict):
        raise BaselineError(f"tolerances: expected a mapping, got {doc!r}")
    for k in doc:
        if k not in ("default", "studies", "runs"):
            raise BaselineError(f"tolerances.{k}: unknown key (expected default, studies, runs)")
    default = _need(doc, "default", dict, "tolerances.")
    for k in keys:
        if k not in default:
            raise BaselineError(f"tolerances.default.{k}: missing (every metric needs one)")
    tol = {k: Tolerance(**_parse_tol(v, f"tolerances.default.{k}", False))
           for k, v in default.items()}  # fmt: skip
    return Tolerances(tol, _parse_overrides(doc.get("studies", {}), "tolerances.studies", keys),
                      _parse_overrides(doc.get("runs", {}), "tolerances.runs", keys))  # fmt: skip


def _parse_run(rid: str, v: Any) -> Run:
    path = f"runs.{rid}."
    if not isinstance(v, dict):
        raise BaselineError(f"runs.{rid}: expected a mapping, got {v!r}")
    listings = _need(v, "listings", list, path)
    if not all(isinstance(x, list) and len(x) == 2 and all(isinstance(s, str) for s in x)
               for x in listings):  # fmt: skip
        raise BaselineError(f"{path}listings: expected a list of [study, label] pairs")
    metrics = _need(v, "metrics", dict, path)
    return Run(rid, tuple((s, lbl) for s, lbl in listings), str(v.get("controller", "")),
               _need(v, "status", str, path),
               {k: _decode(x, f"{path}metrics.{k}") for k, x in metrics.items()})  # fmt: skip


def parse_baseline(text: str, source: str) -> Baseline:
    """A Baseline from the file's text; BaselineError (key path) if it is malformed."""
    try:
        doc = json.loads(text)
    except json.JSONDecodeError as exc:
        raise BaselineError(f"{source}: not valid JSON (line {exc.lineno}: {exc.msg})") from None
    if not isinstance(doc, dict) or doc.get("format") != FORMAT:
        raise BaselineError(f"{source}: not an ehbench baseline (format != {FORMAT!r})")
    if _need(doc, "format_version", int, "") > FORMAT_VERSION:
        raise BaselineError(f"format_version: {doc['format_version']} is newer than this "
                            f"ehbench reads ({FORMAT_VERSION})")  # fmt: skip
    keys = tuple(_need(doc, "metric_keys", list, ""))
    tols = _parse_tolerances(_need(doc, "tolerances", dict, ""), keys)
    runs = tuple(_parse_run(rid, v) for rid, v in _need(doc, "runs", dict, "").items())
    for r in runs:
        extra = [k for k in r.metrics if k not in keys]
        if extra:
            raise BaselineError(f"runs.{r.run_id}.metrics.{extra[0]}: not in metric_keys")
    return Baseline(str(doc.get("spec_name", "")), keys, tols, runs, dict(doc.get("source", {})))


def load_baseline(path: Path) -> Baseline:
    """Read a baseline file; BaselineError starting with the path if missing or malformed."""
    if not path.is_file():
        raise BaselineError(f"{path}: no such baseline file (make one with `ehbench baseline "
                            f"update RESULTS --baseline {path}`)")  # fmt: skip
    try:
        return parse_baseline(path.read_text(), str(path))
    except BaselineError as exc:
        msg = str(exc)
        raise BaselineError(msg if msg.startswith(str(path)) else f"{path}: {msg}") from None


# --- update -----------------------------------------------------------------------------


def updated(old: Baseline | None, runs: Sequence[Run], spec_name: str,
            metric_keys: Sequence[str], source: Mapping[str, Any]) -> Baseline:  # fmt: skip
    """The new baseline: these runs, the old file's tolerances (defaults for new metrics)."""
    base = default_tolerances(metric_keys)
    if old is None:
        return Baseline(spec_name, tuple(metric_keys), base, tuple(runs), dict(source))
    default = {k: old.tolerances.default.get(k, base.default[k]) for k in metric_keys}
    tols = Tolerances(default, old.tolerances.studies, old.tolerances.runs)
    return Baseline(spec_name, tuple(metric_keys), tols, tuple(runs), dict(source))
