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


#: marker strings placed in a case's dict where a template's values go (JSON-encoded they
#: are found and cut out of the text: no parameter value or name contains them)
_SLOT = "\x00ehbench-slot-{}\x00"


class IdentityTemplate:
    """:meth:`Case.identity` of cases that differ from ``base`` only in given real- or
    integer-valued fields (dotted keys of ``to_dict()``: ``rig.actuator.beta_e``,
    ``sim.seed``) and their label, without a ``to_dict`` per case: both JSON texts of the
    base with the slots cut out, joined around each case's values (``float.__repr__`` or
    ``int.__repr__``, what :mod:`json` writes for a finite float or an int).
    :meth:`identity` gives the same strings as ``Case.identity`` of the built case when
    every value is a finite float (an int for an integer field); the caller guarantees that
    (the study expansion validates its values first) and tests/test_sampling.py,
    tests/test_expand_fast.py compare the two."""

    def __init__(self, base: Case, keys: tuple[str, ...]) -> None:
        content = base.to_dict()
        reprs: list = []
        for j, key in enumerate(keys):
            *parents, leaf = key.split(".")
            node = content
            for part in parents:
                node = node[part]
            value = node.get(leaf)
            if isinstance(value, bool) or not isinstance(value, (float, int)):
                raise ValueError(f"{key}: not a real- or integer-valued field of the case")
            reprs.append(float.__repr__ if isinstance(value, float) else int.__repr__)
            node[leaf] = _SLOT.format(j)
        content["label"] = _SLOT.format(len(keys))
        listed = json.dumps(content, sort_keys=True, default=list)
        content.pop("label")
        hashed = json.dumps(content, sort_keys=True, separators=(",", ":"), default=_json_default)
        self.n = len(keys)
        self._reprs = tuple(reprs)
        self._floats = all(r is float.__repr__ for r in reprs)
        self._listed = _cut(listed, len(keys) + 1)
        self._hashed = _cut(hashed, len(keys))

    def identity(self, values: list[float], label: str) -> tuple[str, str]:
        """(run id, listing JSON) of the base with ``values`` (in ``keys`` order) and
        ``label``; the values must be finite floats (ints for integer fields)."""
        if self._floats:
            texts = [float.__repr__(v) for v in values]
        else:
            texts = [r(v) for r, v in zip(self._reprs, values, strict=True)]
        parts, order = self._hashed
        out = [parts[0]]
        for k, slot in enumerate(order):
            out += (texts[slot], parts[k + 1])
        run_id = hashlib.sha256("".join(out).encode()).hexdigest()[:16]
        texts.append(json.dumps(label))
        parts, order = self._listed
        out = [parts[0]]
        for k, slot in enumerate(order):
            out += (texts[slot], parts[k + 1])
        return run_id, "".join(out)


def _cut(text: str, n: int) -> tuple[list[str], list[int]]:
    """The literal parts of ``text`` around the JSON-encoded slots 0..n-1 and the slot
    number of each gap, in text order; ValueError unless each slot occurs exactly once."""
    marks = {json.dumps(_SLOT.format(j)): j for j in range(n)}
    found = sorted((text.find(m), m) for m in marks)
    if any(pos < 0 or text.count(m) != 1 for pos, m in found):
        raise ValueError("a template slot is missing or repeated")
    parts, order, at = [], [], 0
    for pos, m in found:
        parts.append(text[at:pos])
        order.append(marks[m])
        at = pos + len(m)
    parts.append(text[at:])
    return parts, order
