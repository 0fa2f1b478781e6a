"""Field helpers shared by every frozen parameter dataclass.

Each parameter is declared with :func:`fld`, which records its SI unit, a one-line
description and optional bounds in the field metadata. :func:`check_bounds` is called from
``__post_init__`` so that a dataclass built from Python is validated exactly like one built
from a YAML spec (``ehbench.study.spec`` reads the same metadata for unit conversion).
"""

from __future__ import annotations

import dataclasses
import math
from typing import Any


def fld(
    default: Any,
    unit: str = "",
    doc: str = "",
    lo: float | None = None,
    hi: float | None = None,
    lo_open: bool = False,
) -> Any:
    """Declare a parameter field with its unit [SI], description and bounds
    (``default=dataclasses.MISSING`` for a required field)."""
    meta = {"unit": unit, "doc": doc, "lo": lo, "hi": hi, "lo_open": lo_open}
    if isinstance(default, (list, dict)):
        raise TypeError("mutable defaults are not allowed")
    if default is dataclasses.MISSING:  # a required field
        return dataclasses.field(metadata=meta)
    return dataclasses.field(default=default, metadata=meta)


def _bound_error(obj: Any, f: dataclasses.Field, value: float) -> str | None:
    lo, hi, lo_open = f.metadata.get("lo"), f.metadata.get("hi"), f.metadata.get("lo_open")
    unit = f.metadata.get("unit") or "-"
    if isinstance(value, float) and not math.isfinite(value):
        return f"{f.name}: {value!r} is not a finite number [{unit}]"
    if lo is not None and (value <= lo if lo_open else value < lo):
        op = ">" if lo_open else ">="
        return f"{f.name}: {value!r} is not {op} {lo} [{unit}]"
    if hi is not None and value > hi:
        return f"{f.name}: {value!r} is not <= {hi} [{unit}]"
    return None


def check_bounds(obj: Any) -> None:
    """Raise ``ValueError`` naming the first numeric field outside its declared bounds."""
    for f in dataclasses.fields(obj):
        value = getattr(obj, f.name)
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            continue
        msg = _bound_error(obj, f, float(value))
        if msg:
            raise ValueError(msg)


def unit_of(cls: type, name: str) -> str:
    """The SI unit string declared for field ``name`` of dataclass ``cls``."""
    for f in dataclasses.fields(cls):
        if f.name == name:
            return str(f.metadata.get("unit", ""))
    raise KeyError(name)
