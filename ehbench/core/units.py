"""Quantity strings ('850 MPa', '2.75 cm^3/(s*mA*MPa^0.5)') to SI floats, at the boundary.

A plain number (a YAML int or float, or a string in any float notation: ``'1e3'``,
``'4e-5'``, ``'-2.5E+06'``) is taken as SI. Where a field declares a *plausible range*, a
plain number outside it is refused with a suggestion (:func:`plausibility_error`): a bare
``850`` for a bulk modulus is 850 Pa, which nobody means. Conversion happens only here (spec
parsing), never in the kernel.
"""

from __future__ import annotations

import math
import re
from functools import lru_cache
from typing import Any

from ehbench.core import unit_cache

#: A plain number in any float notation (no unit, no 'nan'/'inf', no '_' separators).
_PLAIN = re.compile(r"[+-]?(?:\d+\.?\d*|\.\d+)(?:[eE][+-]?\d+)?")
#: SI prefixes tried for a suggestion, smallest first (ASCII 'u' for micro: pint reads it).
_PREFIXES = (("n", 1e-9), ("u", 1e-6), ("m", 1e-3), ("k", 1e3), ("M", 1e6), ("G", 1e9))
#: A unit whose leading symbol takes a prefix: 'Pa', 'm^3', 'N/m', 'N*s/m', 'm^3/(s*Pa)'.
_LEADING = re.compile(r"([A-Za-z]+)(?:\^([23]))?([*/].*)?")


@lru_cache(maxsize=1)
def registry() -> Any:
    """The shared (immutable after creation) unit registry: pint's default definitions,
    built at the first quantity string (pint is imported then, not before) from pint's
    cache of their parsed form where one can be kept (:mod:`ehbench.core.unit_cache`: 0.05
    s instead of 0.2 s); built from the text whenever the cache cannot be read or written."""
    import pint

    folder = unit_cache.folder()
    if folder is not None:
        try:
            folder.mkdir(parents=True, exist_ok=True)
            return pint.UnitRegistry(cache_folder=folder)
        except Exception:  # unwritable, or a torn file of a concurrent writer
            pass
    return pint.UnitRegistry()


@lru_cache(maxsize=256)
def _unit(unit: str) -> Any:
    return registry().Unit(unit) if unit and unit != "-" else registry().dimensionless


class SIValue(float):
    """A number already in SI that the program computed (a scale factor times a base, a
    sampled draw), not one a user typed: exempt from the plausibility check."""


def plain_number(value: Any) -> float | None:
    """``value`` as a float if it is a plain number without a unit (an int, a float or a
    string in float notation), else None (a quantity string, a bool, anything else)."""
    if isinstance(value, bool):
        return None
    if isinstance(value, (int, float)):
        return float(value)
    if isinstance(value, str) and _PLAIN.fullmatch(value.strip()):
        return float(value.strip())
    return None


@lru_cache(maxsize=256)
def is_dimensional(unit: str) -> bool:
    """True if ``unit`` has a physical dimension ('rad', '-' and '' have none)."""
    return bool(_unit(unit).dimensionality)


def to_si(value: Any, unit: str) -> float:
    """A number (SI already) or quantity string converted to ``unit`` [SI]; raises
    ``ValueError`` with a short reason."""
    if isinstance(value, bool) or not isinstance(value, (int, float, str)):
        raise ValueError(
            f"expected a number or a quantity string in [{unit or '-'}], got {value!r}"
        )
    plain = plain_number(value)
    if plain is not None:
        return plain
    return _quantity_si(value, unit)


@lru_cache(maxsize=4096)
def _quantity_si(value: str, unit: str) -> float:
    """A quantity string in ``unit`` [SI] (memoised: a spec's strings are parsed by pint once
    per process, not once per case, and not at all when an earlier process converted them:
    :mod:`ehbench.core.unit_cache`; an error is raised, and never cached, every time)."""
    known = unit_cache.recall(value, unit)
    if known is not None:
        return known
    x = _pint_si(value, unit)
    unit_cache.remember(value, unit, x)
    return x


def _pint_si(value: str, unit: str) -> float:
    """A quantity string in ``unit`` [SI], by pint."""
    try:
        q = registry().Quantity(value)
    except Exception as exc:  # pint raises several unrelated types for bad strings
        raise ValueError(f"cannot read {value!r} as a quantity in [{unit or '-'}]") from exc
    import pint  # imported by registry() above

    target = _unit(unit)
    if not isinstance(q, pint.Quantity):
        q = registry().Quantity(float(q), registry().dimensionless)
    if q.dimensionality != target.dimensionality:
        raise ValueError(f"{value!r} has units of {q.units:~} but [{unit or '-'}] is expected")
    return float(q.to(target).magnitude)


@lru_cache(maxsize=256)
def prefixed_units(unit: str) -> tuple[tuple[str, float], ...]:
    """(unit, factor to SI) for the SI-prefixed forms of ``unit``'s leading symbol:
    'Pa' -> kPa, MPa, ...; 'm^3' -> cm^3 (1e-6), mm^3 (1e-9), ...; () if it takes none."""
    m = _LEADING.fullmatch(unit)
    if not m or m.group(1) == "kg":
        return ()
    symbol, power, rest = m.group(1), int(m.group(2) or 1), m.group(3) or ""
    tail = f"^{power}" if power > 1 else ""
    prefixes = [(p, f) for p, f in _PREFIXES if f < 1 or symbol != "s"]  # no 'ks'
    if power > 1 and symbol == "m":
        prefixes.insert(3, ("c", 1e-2))
    return tuple((f"{p}{symbol}{tail}{rest}", f**power) for p, f in prefixes)


@lru_cache(maxsize=256)
def factor(shown: str, unit: str) -> float:
    """How many [unit] one [shown] is (1 MPa -> 1e6 Pa)."""
    return float(registry().Quantity(1.0, shown).to(_unit(unit)).magnitude)


def _num(x: float) -> str:
    return f"{x:.6g}"


def format_si(x: float, unit: str, shown: str = "") -> str:
    """``x`` [unit] for a message: a compound unit ('N/m', 'A/N') in the display unit
    ``shown`` if given; a simple one with the SI prefix that gives a mantissa in [1, 1000)
    ('100 MPa', '5 GPa'), else in ``shown``, else in ``unit``."""
    compound = any(c in unit for c in "*/")
    if x != 0 and not (shown and compound):
        for label, f in prefixed_units(unit) + ((unit, 1.0),):
            if 1 <= abs(x / f) < 1000 and not label.startswith("c"):
                return f"{_num(x / f)} {label}"
    if shown and (x != 0 or compound):
        return f"{_num(x / factor(shown, unit))} {shown}"
    return f"{_num(x)} {unit}"


def _suggestion(raw: float, unit: str, plausible: tuple[float, float], shown: str) -> str:
    """The unit (the display unit first, then the SI prefix nearest the range's middle)
    that puts ``raw`` inside ``plausible``, or '' if none does."""
    lo, hi = plausible
    cands = [(shown, factor(shown, unit))] if shown and shown != unit else []
    fits = [(u, f) for u, f in cands + list(prefixed_units(unit)) if lo <= raw * f <= hi]
    if not fits:
        return ""
    if cands and fits[0] == cands[0]:
        return fits[0][0]
    mags = [abs(b) for b in (lo, hi) if b != 0]
    middle = math.sqrt(mags[0] * mags[-1]) if len(mags) == 2 else max(mags) / 10
    return min(fits, key=lambda uf: abs(math.log10(abs(raw * uf[1]) / middle)))[0]


def plausibility_error(
    value: Any, x: float, unit: str, plausible: tuple[float, float], shown: str = ""
) -> str | None:
    """None if the plain number ``value`` (= ``x`` [unit]) lies in the plausible range (or
    is 0, which no unit changes), else the reason with a suggested unit:
    ``850 is 850 Pa, outside the plausible 100 MPa..5 GPa; did you mean '850 MPa'?``."""
    lo, hi = plausible
    if x == 0 or lo <= x <= hi:
        return None
    raw = value.strip() if isinstance(value, str) else _num(float(value))
    span = f"{format_si(lo, unit, shown)}..{format_si(hi, unit, shown)}"
    msg = f"{raw} is {_num(x)} {unit}, outside the plausible {span}"
    unit_hint = _suggestion(x, unit, plausible, shown)
    return f"{msg}; did you mean '{raw} {unit_hint}'?" if unit_hint else msg
