"""Strict construction of frozen parameter dataclasses from plain dicts (YAML, JSON).

One generic function, :func:`merge`, walks a dataclass's fields: nested dataclasses recurse,
floats go through :func:`ehbench.core.units.to_si` with the field's declared unit (a plain
number without a unit must lie in the field's plausible range, if it declares one), ints,
bools, strings and tuples are type-checked. Unknown keys are errors. Every error is a
:class:`SpecError` whose message starts with the dotted key path.
"""

from __future__ import annotations

import dataclasses
import typing
from functools import cache
from typing import Any

from ehbench.core.errors import EhbenchError
from ehbench.core.fields import bound_error
from ehbench.core.units import SIValue, plain_number, plausibility_error, to_si


class SpecError(EhbenchError, ValueError):
    """A bad spec or override: the message names the key path and what was expected."""


@cache
def _hints(cls: type) -> dict[str, Any]:
    return typing.get_type_hints(cls)


def _join(path: str, key: str) -> str:
    return f"{path}.{key}" if path else key


def _convert_scalar(tp: Any, value: Any, meta: Any, path: str) -> Any:
    if tp is bool:
        if not isinstance(value, bool):
            raise SpecError(f"{path}: expected true or false, got {value!r}")
        return value
    if tp is int:
        if isinstance(value, bool) or not isinstance(value, int):
            raise SpecError(f"{path}: expected an integer, got {value!r}")
        return value
    if tp is str:
        if not isinstance(value, str):
            raise SpecError(f"{path}: expected a string, got {value!r}")
        return value
    unit = meta.get("unit", "")
    try:
        x = to_si(value, unit)
    except ValueError as exc:
        raise SpecError(f"{path}: {exc}") from None
    _check_plausible(value, x, meta, path)
    return x


def _check_plausible(value: Any, x: float, meta: Any, path: str) -> None:
    """A plain number (no unit) outside the field's plausible range is an error; values
    with a unit, computed ones (:class:`SIValue`) and ones breaking the hard bounds (which
    ``__post_init__`` reports in its own words) are left alone."""
    plausible = meta.get("plausible")
    if plausible is None or isinstance(value, SIValue) or plain_number(value) is None:
        return
    if bound_error("", meta, x) is not None:
        return
    msg = plausibility_error(value, x, meta.get("unit", ""), plausible, meta.get("shown", ""))
    if msg:
        raise SpecError(f"{path}: {msg}")


def _convert(tp: Any, value: Any, meta: Any, path: str) -> Any:
    if typing.get_origin(tp) is tuple:
        if not isinstance(value, (list, tuple)) or not value:
            raise SpecError(f"{path}: expected a non-empty list, got {value!r}")
        (item,) = {a for a in typing.get_args(tp) if a is not Ellipsis}
        return tuple(_convert(item, v, meta, f"{path}[{j}]") for j, v in enumerate(value))
    return _convert_scalar(tp, value, meta, path)


@cache
def _fields_of(cls: type) -> dict[str, dataclasses.Field]:
    """name -> field of a dataclass type (memoised; read only)."""
    return {f.name: f for f in dataclasses.fields(cls)}


def convert_field(cls: type, name: str, value: Any, path: str) -> Any:
    """The value :func:`merge` stores in the (non-dataclass) field ``name`` of dataclass
    ``cls`` for ``value``: its units converted and its type and plausibility checked, as
    there (the same function); SpecError naming ``path``. The field's bounds and the
    class's cross-field checks are its ``__post_init__``'s, not checked here."""
    return _convert(_hints(cls)[name], value, _fields_of(cls)[name].metadata, path)


def merge(base: Any, data: Any, path: str = "") -> Any:
    """A new instance of ``base``'s dataclass (``base`` an instance or a class) with the
    fields given in ``data`` replaced; nested dataclass fields merge recursively."""
    cls = base if isinstance(base, type) else type(base)
    if not isinstance(data, dict):
        raise SpecError(f"{path or '<top>'}: expected a mapping of {cls.__name__} fields, "
                        f"got {data!r}")  # fmt: skip
    fields = _fields_of(cls)
    unknown = sorted(set(data) - set(fields))
    if unknown:
        raise SpecError(f"{_join(path, str(unknown[0]))}: unknown key (expected one of "
                        f"{', '.join(fields)})")  # fmt: skip
    values: dict[str, Any] = {}
    for name, value in data.items():
        f, tp, sub = fields[name], _hints(cls)[name], _join(path, name)
        if dataclasses.is_dataclass(tp):
            inner = tp if isinstance(base, type) else getattr(base, name)
            values[name] = merge(inner, value, sub)
        else:
            values[name] = _convert(tp, value, f.metadata, sub)
    return _instantiate(cls, base, values, path)


def _instantiate(cls: type, base: Any, values: dict[str, Any], path: str) -> Any:
    try:
        return cls(**values) if isinstance(base, type) else dataclasses.replace(base, **values)
    except TypeError as exc:  # a required field is missing
        missing = [f.name for f in dataclasses.fields(cls) if f.name not in values and
                   f.default is dataclasses.MISSING]  # fmt: skip
        what = f"missing key {_join(path, missing[0])}" if missing else str(exc)
        raise SpecError(f"{path or '<top>'}: {what}") from None
    except ValueError as exc:  # bounds checked in __post_init__ name the field
        raise SpecError(f"{_join(path, str(exc))}" if path else str(exc)) from None
