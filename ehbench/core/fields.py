"""Field helpers shared by every frozen parameter dataclass.

Each parameter is declared with :func:`fld`, which records its SI unit, a one-line
description, optional bounds (a hard check) and, for a dimensional field, its *plausible
range* with a display unit (a plain number without a unit is accepted only inside it, see
:func:`ehbench.core.units.plausibility_error`) in the field metadata. :func:`check_bounds`
is called from ``__post_init__`` so that a dataclass built from Python is validated exactly
like one built from a YAML spec (``ehbench.core.strict`` reads the same metadata for unit
conversion and the plausibility check, which applies to spec values only).
"""

from __future__ import annotations

import contextlib
import contextvars
import dataclasses
import functools
import math
import typing
from collections.abc import Iterator
from typing import Any

#: True while a caller builds objects whose every numeric field it has already checked
#: against its bounds (:func:`bounds_prechecked`): :func:`check_bounds` then passes them.
_PRECHECKED: contextvars.ContextVar[bool] = contextvars.ContextVar(
    "ehbench_bounds_prechecked", default=False
)


def fld(
    default: Any,
    unit: str = "",
    doc: str = "",
    lo: float | None = None,
    hi: float | None = None,
    lo_open: bool = False,
    plausible: tuple[float, float] | None = None,
    shown: str = "",
) -> Any:
    """Declare a parameter field with its unit [SI], description, bounds, plausible range
    ``(low, high)`` [SI] and display unit ``shown`` for messages
    (``default=dataclasses.MISSING`` for a required field)."""
    if plausible is not None and not plausible[0] < plausible[1]:
        raise ValueError(f"plausible range {plausible!r}: low must be < high")
    meta = {"unit": unit, "doc": doc, "lo": lo, "hi": hi, "lo_open": lo_open,
            "plausible": plausible, "shown": shown}  # fmt: skip
    if isinstance(default, (list, dict)):
        raise TypeError("mutable defaults are not allowed")
    if default is dataclasses.MISSING:  # a required field
        return dataclasses.field(metadata=meta)
    return dataclasses.field(default=default, metadata=meta)


def _bound_error(obj: Any, f: dataclasses.Field, value: float) -> str | None:
    return bound_error(f.name, f.metadata, value)


def bound_error(name: str, meta: Any, value: float) -> str | None:
    """The message if ``value`` breaks the hard bounds declared in ``meta``, else None."""
    lo, hi, lo_open = meta.get("lo"), meta.get("hi"), meta.get("lo_open")
    unit = meta.get("unit") or "-"
    if isinstance(value, float) and not math.isfinite(value):
        return f"{name}: {value!r} is not a finite number [{unit}]"
    if lo is not None and (value <= lo if lo_open else value < lo):
        op = ">" if lo_open else ">="
        return f"{name}: {value!r} is not {op} {lo} [{unit}]"
    if hi is not None and value > hi:
        return f"{name}: {value!r} is not <= {hi} [{unit}]"
    return None


@functools.cache
def _declared_bounds(cls: type) -> tuple[tuple[dataclasses.Field, str, Any, Any, Any], ...]:
    """(field, name, lo, hi, lo_open) of each field of a dataclass type (memoised)."""
    return tuple((f, f.name, f.metadata.get("lo"), f.metadata.get("hi"),
                  f.metadata.get("lo_open")) for f in dataclasses.fields(cls))  # fmt: skip


@contextlib.contextmanager
def bounds_prechecked() -> Iterator[None]:
    """Within this block :func:`check_bounds` passes every object: for a caller that builds
    objects which differ from ones that passed it only in fields whose values it has
    checked itself with :func:`in_bounds` (the study expansion, a column at a time). The
    rest of a ``__post_init__`` (cross-field checks) runs as always."""
    token = _PRECHECKED.set(True)
    try:
        yield
    finally:
        _PRECHECKED.reset(token)


def in_bounds(meta: Any, values: Any) -> Any:
    """Elementwise: whether each of ``values`` (a float64 array) passes :func:`bound_error`
    for the field metadata ``meta`` (finite, and inside lo/hi): :func:`check_bounds`'s
    verdict on one field, for a whole column at once."""
    import numpy as np

    x = np.asarray(values, dtype=np.float64)
    lo, hi, lo_open = meta.get("lo"), meta.get("hi"), meta.get("lo_open")
    ok = np.isfinite(x)
    if lo is not None:
        ok &= (x > lo) if lo_open else (x >= lo)
    if hi is not None:
        ok &= x <= hi
    return ok


def check_bounds(obj: Any) -> None:
    """Raise ``ValueError`` naming the first numeric field outside its declared bounds
    (:func:`bound_error`; a value inside them is passed by the inlined comparison, built
    every time a case is: the same verdict, without the message's work). Inside
    :func:`bounds_prechecked` it passes at once."""
    if _PRECHECKED.get():
        return
    for f, name, lo, hi, lo_open in _declared_bounds(type(obj)):
        value = getattr(obj, name)
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            continue
        x = float(value)
        if (math.isfinite(x) and (lo is None or (x > lo if lo_open else x >= lo))
                and (hi is None or x <= hi)):  # fmt: skip
            continue
        msg = _bound_error(obj, f, x)
        if msg:
            raise ValueError(msg)


def unit_of(cls: type, name: str) -> str:
    """The SI unit string declared for field ``name`` of dataclass ``cls``."""
    for f in dataclasses.fields(cls):
        if f.name == name:
            return str(f.metadata.get("unit", ""))
    raise KeyError(name)


def _dimensional(f: dataclasses.Field) -> bool:
    from ehbench.core.units import is_dimensional  # pint only when asked

    return is_dimensional(str(f.metadata.get("unit", "")))


def plausible_fields(cls: type, prefix: str) -> list[tuple[str, dataclasses.Field]]:
    """(dotted key, field) of every dimensional field of dataclass ``cls`` and of its
    nested dataclasses (by their declared types), in declaration order."""
    rows: list[tuple[str, dataclasses.Field]] = []
    hints = typing.get_type_hints(cls)
    for f in dataclasses.fields(cls):
        key = f"{prefix}.{f.name}" if prefix else f.name
        if dataclasses.is_dataclass(hints[f.name]):
            rows += plausible_fields(hints[f.name], key)
        elif f.metadata and _dimensional(f):
            rows.append((key, f))
    return rows


def implausible_declarations(cls: type, prefix: str) -> list[str]:
    """Every dimensional field of ``cls`` (nested included) without a plausible range, or
    whose default lies outside it: the walker behind tests/test_units.py."""
    bad = []
    for key, f in plausible_fields(cls, prefix):
        rng = f.metadata.get("plausible")
        if rng is None:
            bad.append(f"{key}: no plausible range")
            continue
        default = f.default
        values = default if isinstance(default, tuple) else (default,)
        if default is not dataclasses.MISSING and not all(rng[0] <= v <= rng[1] for v in values):
            bad.append(f"{key}: default {default!r} outside the plausible {rng!r}")
    return bad


def plausible_table(sections: list[tuple[str, type]]) -> str:
    """The Markdown table of the plausible ranges of ``(prefix, dataclass)`` sections
    (nested dataclasses included, a nested one listed once under the first prefix that
    reaches it); rows equal but for the class are merged. docs/spec-format.md holds it."""
    from ehbench.core.units import format_si

    rows: dict[tuple[str, ...], list[str]] = {}
    seen: set[int] = set()
    for prefix, cls in sections:
        for key, f in plausible_fields(cls, prefix):
            owner = _owner(cls, key[len(prefix) + 1 :])
            rng, unit, shown = f.metadata.get("plausible"), f.metadata["unit"], f.metadata["shown"]
            if id(f) in seen and owner is not cls:
                continue
            seen.add(id(f))
            span = "" if rng is None else "..".join(format_si(b, unit, shown) for b in rng)
            rows.setdefault((key, unit, span, shown), []).append(owner.__name__)
    lines = ["| key | unit [SI] | plausible | display unit | in |", "|---|---|---|---|---|"]
    for (key, unit, span, shown), owners in rows.items():
        lines.append(f"| `{key}` | {unit} | {span} | {shown} | {', '.join(owners)} |")
    return "\n".join(lines)


def _owner(cls: type, rest: str) -> type:
    """The dataclass that declares the dotted field ``rest`` of ``cls``."""
    *parents, _ = rest.split(".")
    for part in parents:
        cls = typing.get_type_hints(cls)[part]
    return cls
