"""A group's base case: the spec's document with the group's controller kind block
(``controllers.<kind>``), its ``set:`` and its structural values applied, built strictly; an
error names where in the spec its cause is written.
"""

from __future__ import annotations

import copy
from typing import Any

from ehbench.control import CONTROLLERS
from ehbench.core.strict import SpecError, merge
from ehbench.sim.case import Case
from ehbench.study.keys import Group
from ehbench.study.spec import Spec, apply_override, build_case, with_line


def parse_controllers(spec: Spec) -> dict[str, dict[str, Any]]:
    """The spec's ``controllers`` blocks (kind -> fields), each validated against its kind."""
    raw = spec.doc.get("controllers", {})
    if not isinstance(raw, dict):
        raise spec.error("controllers", f"expected a mapping of kind -> fields, got {raw!r}")
    blocks: dict[str, dict[str, Any]] = {}
    for kind, block in raw.items():
        path = f"controllers.{kind}"
        if kind not in CONTROLLERS:
            raise spec.error(path, f"{kind!r} is not one of {', '.join(CONTROLLERS)}")
        block = {} if block is None else block
        if not isinstance(block, dict) or "kind" in block:
            raise spec.error(
                path, f"expected a mapping of {kind} fields (without kind), got {block!r}"
            )
        try:
            merge(CONTROLLERS[kind].params_cls, block, path)
        except SpecError as exc:
            raise with_line(exc, spec.lines) from None
        blocks[kind] = block
    return blocks


def group_base(spec: Spec, blocks: dict, group: Group, struct: tuple) -> Case:
    """The group's base case for given structural values: kind block, ``set``, structure."""
    doc = {k: copy.deepcopy(v) for k, v in spec.doc.items() if k not in ("groups", "controllers")}
    fixed = dict(group.fixed)
    values = {a.key: a.values[j] for a, j in struct}
    kind = values.get("controller.kind", fixed.get("controller.kind", spec.base.controller_kind))
    if isinstance(kind, str) and kind != spec.base.controller_kind:
        doc["controller"] = {"kind": kind, **copy.deepcopy(blocks.get(kind, {}))}
    try:
        for key, value in [*fixed.items(), *values.items()]:
            apply_override(doc, key, copy.deepcopy(value))
        return build_case(doc)
    except SpecError as exc:
        raise _locate(spec, group, struct, kind, exc) from None


def _locate(spec: Spec, group: Group, struct: tuple, kind: Any, exc: SpecError) -> SpecError:
    """Prefix an error of a group's base case with where in the spec its cause is written."""
    epath = str(exc).split(": ", 1)[0]

    def under(key: str) -> bool:
        return epath == key or epath.startswith((key + ".", key + "["))

    where = next((f"groups.{group.name}.set.{k}" for k, _ in group.fixed if under(k)), "")
    where = where or next((a.value_path(j) for a, j in struct if under(a.key)), "")
    if not where and kind != spec.base.controller_kind and under("controller"):
        where = f"controllers.{kind}" + epath[len("controller") :]
    where = where or f"groups.{group.name}"
    return SpecError(f"{where}: {exc}{spec.where(where)}")
