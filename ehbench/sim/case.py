"""A Case: everything one run needs, fully resolved, and its content hash (the run id)."""

from __future__ import annotations

import dataclasses
import hashlib
import json
from dataclasses import dataclass
from functools import cache
from typing import Any

from ehbench.core.fields import check_bounds, fld
from ehbench.rig.params import RigParams

INTEGRATORS = ("rk4", "reference")


@dataclass(frozen=True)
class SimSettings:
    """Sampling and integration settings of the closed loop."""

    Ts: float = fld(1e-3, "s", "controller sample time (1 kHz stated)", lo=0.0, lo_open=True)
    duration: float = fld(1.0, "s", "simulated time", lo=0.0, lo_open=True)
    substeps: int = fld(10, "", "RK4 steps per sample", lo=1)
    integrator: str = fld("rk4", "", "'rk4' (compiled) or 'reference' (scipy solve_ivp)")
    delay: float = fld(
        0.0,
        "",
        "computation delay [samples]: the command computed at t_k acts "
        "from t_k + delay Ts (0: at once, 1: a full sample late)",
        lo=0,
        hi=1,
    )
    seed: int = fld(-1, "", "sensor-noise seed; -1 derives it from the run id")
    rtol: float = fld(1e-9, "", "reference integrator relative tolerance", lo=0.0, lo_open=True)
    atol_scale: float = fld(
        1e-9, "", "reference integrator absolute tolerance, x state scale", lo=0.0, lo_open=True
    )

    def __post_init__(self) -> None:
        check_bounds(self)
        if self.integrator not in INTEGRATORS:
            raise ValueError(f"integrator: {self.integrator!r} is not one of {INTEGRATORS}")
        if self.duration < 2 * self.Ts:
            raise ValueError(f"duration: {self.duration!r} is shorter than two samples [s]")


@dataclass(frozen=True)
class Case:
    """One fully resolved run: rig truth, controller and its beliefs, reference, settings."""

    rig: RigParams
    controller_kind: str
    controller: Any
    reference_kind: str
    reference: Any
    sim: SimSettings = SimSettings()
    label: str = ""

    def to_dict(self) -> dict[str, Any]:
        """Plain nested dict (JSON-ready) of the full content; ``label`` included."""
        return {
            "rig": plain(self.rig),
            "controller": {"kind": self.controller_kind, **plain(self.controller)},
            "reference": {"kind": self.reference_kind, **plain(self.reference)},
            "sim": plain(self.sim),
            "label": self.label,
        }

    def run_id(self) -> str:
        """Content hash of everything that affects the result (the label excluded)."""
        content = self.to_dict()
        content.pop("label")
        return content_hash(content)

    def identity(self) -> tuple[str, str]:
        """(run id, the listing's JSON of ``to_dict()``) from one ``to_dict``: what a study
        needs of each case, the same values as ``run_id()`` and
        :func:`ehbench.store.make_listing`'s ``case_json``."""
        content = self.to_dict()
        listed = json.dumps(content, sort_keys=True, default=list)  # as make_listing
        content.pop("label")
        return content_hash(content), listed

    def noise_seed(self) -> int:
        """The sensor-noise seed: the explicit one, or derived from the run id."""
        return self.sim.seed if self.sim.seed >= 0 else int(self.run_id()[:8], 16)


def content_hash(content: dict[str, Any]) -> str:
    """The run id of a case's ``to_dict()`` without its label: sha256 of its canonical
    JSON, 16 hex digits."""
    text = json.dumps(content, sort_keys=True, separators=(",", ":"), default=_json_default)
    return hashlib.sha256(text.encode()).hexdigest()[:16]


@cache
def field_names(cls: type) -> tuple[str, ...] | None:
    """The field names of a dataclass type, None for any other type (memoised per type)."""
    if not dataclasses.is_dataclass(cls):
        return None
    return tuple(f.name for f in dataclasses.fields(cls))


def plain(obj: Any) -> Any:
    """``dataclasses.asdict`` for frozen parameter trees (the same result, without its deep
    copies: expanding a 10,000-case study spent half its time there)."""
    names = field_names(type(obj))  # a dataclass instance (a dataclass type: type(obj) is type)
    if names is not None:
        return {name: plain(getattr(obj, name)) for name in names}
    if isinstance(obj, (list, tuple)):
        return type(obj)(plain(v) for v in obj)
    return obj


def _json_default(obj: Any) -> Any:
    if isinstance(obj, tuple):
        return list(obj)
    raise TypeError(f"not JSON serialisable: {type(obj).__name__}")
