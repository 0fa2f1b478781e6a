"""The one encoding of non-finite numbers in ehbench's JSON files (baselines, history,
``--json`` output): a finite float is itself (its repr round-trips exactly); NaN and the
infinities are the strings ``"NaN"``, ``"Infinity"`` and ``"-Infinity"`` (the tokens that
Python's json module writes for them, as strings, so that the file stays strict JSON)."""

from __future__ import annotations

import math
from typing import Any

NONFINITE = {"NaN": math.nan, "Infinity": math.inf, "-Infinity": -math.inf}


def encode_float(v: float) -> float | str:
    """A float for strict JSON: itself, or "NaN" / "Infinity" / "-Infinity"."""
    if math.isnan(v):
        return "NaN"
    return v if math.isfinite(v) else ("Infinity" if v > 0 else "-Infinity")


def decode_float(v: Any) -> float:
    """Inverse of :func:`encode_float`; ValueError (saying what was expected) otherwise."""
    if isinstance(v, (int, float)) and not isinstance(v, bool):
        return float(v)
    if isinstance(v, str) and v in NONFINITE:
        return NONFINITE[v]
    raise ValueError(f'expected a number, "NaN", "Infinity" or "-Infinity", got {v!r}')


def format_float(v: float, digits: int = 4) -> str:
    """A float for a table: ``digits`` significant digits, "NaN", "inf" or "-inf"."""
    if math.isnan(v):
        return "NaN"
    if not math.isfinite(v):
        return "inf" if v > 0 else "-inf"
    return f"{v:.{digits}g}"
