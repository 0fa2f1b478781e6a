"""The parts a study group is made of, shared by the grid groups (:mod:`ehbench.study.groups`)
and the sampled ones (:mod:`ehbench.study.sampling`): dotted keys of a case, the ``set:`` of a
group, scale factors, axes and the parsed group record.
"""

from __future__ import annotations

import typing
from dataclasses import dataclass
from functools import cache
from typing import Any

from ehbench.study.spec import Spec

SECTIONS = ("rig", "controller", "reference", "sim")
STRUCTURAL = ("controller.kind", "reference.kind", "rig.preset")


@dataclass(frozen=True)
class Scale:
    """A factor on the case's own value of a key, after unit conversion [-]."""

    factor: float


@dataclass(frozen=True)
class Axis:
    """One varied key of a group: its values as written (or Scale factors)."""

    key: str
    values: tuple[Any, ...]
    path: str  # spec path of the key, e.g. 'groups.ko.vary.controller.k_o'
    form: str = ""  # '' (a plain list), 'values' or 'scale'

    def value_path(self, j: int) -> str:
        """Spec path of value ``j``."""
        return f"{self.path}.{self.form}[{j}]" if self.form else f"{self.path}[{j}]"


@dataclass(frozen=True)
class Group:
    """A parsed group: mode, varied axes and fixed overrides (``set``)."""

    name: str
    mode: str
    axes: tuple[Axis, ...]
    fixed: tuple[tuple[str, Any], ...] = ()
    description: str = ""
    design: Any = None  # a sampled group's ehbench.study.sampling.Design (None for a grid)


def check_key(spec: Spec, path: str, key: Any) -> None:
    parts = key.split(".") if isinstance(key, str) else []
    if not parts or parts[0] not in SECTIONS or not all(parts):
        raise spec.error(
            path, f"expected a dotted key starting with one of {', '.join(SECTIONS)}, got {key!r}"
        )


def parse_set(spec: Spec, path: str, body: dict[str, Any], axes: tuple[Axis, ...]) -> tuple:
    fixed = body.get("set", {})
    if not isinstance(fixed, dict):
        raise spec.error(f"{path}.set", f"expected a mapping of key -> value, got {fixed!r}")
    absolute = {a.key for a in axes if a.form != "scale"}
    for key in fixed:
        check_key(spec, f"{path}.set.{key}", key)
        if key in absolute:  # a scale factor on a set value is fine: it scales that value
            raise spec.error(f"{path}.set.{key}", f"is also varied in {path}.vary")
    return tuple(fixed.items())


def nested(key: str, value: Any) -> tuple[str, Any]:
    """'controller.model.beta_e', v -> ('controller', {'model': {'beta_e': v}})."""
    section, *parts = key.split(".")
    for part in reversed(parts):
        value = {part: value}
    return section, value


@cache
def field_hints(cls: type) -> dict[str, Any]:
    return typing.get_type_hints(cls)
