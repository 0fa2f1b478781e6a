"""Quantity strings ('850 MPa', '2.75 cm^3/(s*mA*MPa^0.5)') to SI floats, at the boundary.

Bare numbers are taken as SI. Conversion happens only here (spec parsing), never in the
kernel.
"""

from __future__ import annotations

from functools import lru_cache
from typing import Any

import pint


@lru_cache(maxsize=1)
def registry() -> pint.UnitRegistry:
    """The shared (immutable after creation) unit registry."""
    return pint.UnitRegistry()


@lru_cache(maxsize=256)
def _unit(unit: str) -> Any:
    return registry().Unit(unit) if unit else registry().dimensionless


def to_si(value: Any, unit: str) -> float:
    """A number (SI already) or quantity string converted to ``unit`` [SI]; raises
    ``ValueError`` with a short reason."""
    if isinstance(value, bool) or not isinstance(value, (int, float, str)):
        raise ValueError(
            f"expected a number or a quantity string in [{unit or '-'}], got {value!r}"
        )
    if not isinstance(value, str):
        return float(value)
    try:
        q = registry().Quantity(value)
    except Exception as exc:  # pint raises several unrelated types for bad strings
        raise ValueError(f"cannot read {value!r} as a quantity in [{unit or '-'}]") from exc
    target = _unit(unit)
    if not isinstance(q, pint.Quantity):
        q = registry().Quantity(float(q), registry().dimensionless)
    if q.dimensionality != target.dimensionality:
        raise ValueError(f"{value!r} has units of {q.units:~} but [{unit or '-'}] is expected")
    return float(q.to(target).magnitude)
