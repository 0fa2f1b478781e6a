"""The cases of a sampled group (``monte_carlo``, ``sensitivity``) built from its design's
rows, and of a grid group from its values, at a fraction of the per-case cost of the general
path (:func:`ehbench.study.groups`'s ``_study_case``, kept as the reference), with the same
cases, run ids, listing JSON and errors.

The general path merges a nested dict per varied key (unit conversion, type checks, every
field's bounds, ``dataclasses.replace`` up the path) and serialises the whole case twice to
hash it. A sampled key is a real-valued field whose values are SI floats (or factors on the
group base's value), so here each column is made SI and checked against its field's bounds
once, as an array (:func:`ehbench.core.fields.in_bounds`); each case is then the group base
with its values set, object by object along each key's path in the order the general path
applies them (absolute values, then factors), each object's ``__post_init__`` run as
``dataclasses.replace`` would (its cross-field checks included; the per-field bounds it
would recheck are the ones checked above: :func:`ehbench.core.fields.bounds_prechecked`);
its run id and JSON come from a template of the base's JSON
(:class:`ehbench.sim.case.IdentityTemplate`). A group whose column fails a bounds check, or
a row whose objects refuse their values, goes the general way, which raises the error it
always did; so does a key this path does not know how to set.

A grid group (``grid``, ``zip``, ``one_at_a_time``: :func:`prepare_grid`, :func:`grid_rows`)
is made the same way from its values as written: each converted once, by the conversion
:func:`ehbench.core.strict.merge` applies to a field (:func:`~ehbench.core.strict.convert_field`;
a factor times the base's value first, as the general path computes it), checked against its
field's bounds; each row (the general path's assignments, in order) sets its absolute values,
then its factors. Its label texts and given values come from the general path's own
functions. A group with a structural key (its values have their own bases), a key that is
not a real-valued field or a value refused goes the general way whole; a row a cross-field
check refuses goes it alone. A noise block's seeds (:class:`Seeds`) are made with the rows,
the seed one more slot of the template.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable, Iterator
from dataclasses import dataclass
from typing import Any

import numpy as np

from ehbench.core.fields import bounds_prechecked, in_bounds
from ehbench.core.strict import convert_field
from ehbench.core.units import SIValue
from ehbench.sim.case import Case, IdentityTemplate
from ehbench.study.keys import Axis, Group, Scale, field_hints
from ehbench.study.noise import SEED_KEY, SEED_LABEL
from ehbench.study.sampling import Column

BLOCK = 4096  #: rows made Python floats at once (memory stays flat in the group's size)

#: (position, label, params, given, case, run id, case JSON) of one row
Row = tuple[int, str, tuple, tuple, Case, str, str]


@dataclass(frozen=True)
class _Key:
    """One sampled key: its axis, where it sits in the case and how its column is made SI."""

    axis: Axis
    section: str
    names: tuple[str, ...]  # field names from the section object down to the leaf
    base: float | None  # the group base's value a factor multiplies (None: absolute values)

    def si(self, start: int, stop: int) -> np.ndarray:
        """The SI values of rows start..stop-1 (factor times base value: elementwise,
        bitwise Python's ``f * base``)."""
        x = self.axis.values.array[start:stop]  # type: ignore[attr-defined]
        return x if self.base is None else x * self.base


def _path(base: Case, axis: Axis) -> tuple[str, tuple[str, ...], Any] | None:
    """(section, field names, leaf field metadata) of a real-valued key, else None."""
    section, *names = axis.key.split(".")
    obj: Any = getattr(base, section, None)
    for j, name in enumerate(names):
        fields = getattr(type(obj), "__dataclass_fields__", None)
        if not fields or name not in fields or not hasattr(obj, "__dict__"):
            return None
        if j == len(names) - 1:
            if field_hints(type(obj))[name] is not float or not isinstance(
                obj.__dict__[name], float
            ):
                return None
            return section, tuple(names), fields[name].metadata
        obj = obj.__dict__[name]
    return None


def prepare(base: Case, group: Group) -> list[_Key] | None:
    """The keys of a sampled group in the order the general path applies them, each column
    in SI and checked against its field's bounds; None where this path does not apply (a
    key it cannot set, a value out of bounds: the general path reports that one)."""
    axes = group.axes
    if not axes or not all(isinstance(a.values, Column) for a in axes):
        return None
    ordered = [a for a in axes if not a.values.scale] + [a for a in axes if a.values.scale]
    keys = []
    for a in ordered:
        where = _path(base, a)
        if where is None:
            return None
        section, names, meta = where
        col: Column = a.values  # type: ignore[assignment]
        scale = None
        if col.scale:
            obj: Any = getattr(base, section)
            for name in names:
                obj = obj.__dict__[name]
            scale = float(obj)
        key = _Key(a, section, names, scale)
        n = len(col)
        if not all(bool(np.all(in_bounds(meta, key.si(i, i + BLOCK)))) for i in range(0, n, BLOCK)):
            return None
        keys.append(key)
    return keys


def _set(obj: Any, name: str, value: Any) -> Any:
    """``dataclasses.replace(obj, name=value)`` for a frozen dataclass without init=False
    fields: a copy of its fields with one changed, then its ``__post_init__``."""
    cls = type(obj)
    new = object.__new__(cls)
    d = new.__dict__
    d.update(obj.__dict__)
    d[name] = value
    post = getattr(cls, "__post_init__", None)
    if post is not None:
        post(new)
    return new


def _assigned(case_dict: dict, sections: set[str], pairs: Iterable[tuple[Any, float]]) -> dict:
    """The case's sections (``case_dict``: a case's ``__dict__``) with each (key, value) of
    ``pairs`` set in turn, object by object along the key's ``section`` and ``names``, each
    object's ``__post_init__`` run as ``dataclasses.replace`` would, its per-field bounds
    passed (the caller checked every value against them); raises what a ``__post_init__``
    raises (a cross-field check)."""
    with bounds_prechecked():
        state = {s: case_dict[s] for s in sections}
        for k, v in pairs:
            chain = [state[k.section]]
            for name in k.names[:-1]:
                chain.append(chain[-1].__dict__[name])
            new = _set(chain[-1], k.names[-1], v)
            for obj, name in zip(reversed(chain[:-1]), reversed(k.names[:-1]), strict=True):
                new = _set(obj, name, new)
            state[k.section] = new
    return state


def _new_case(case_dict: dict, state: dict, label: str) -> Case:
    """``dataclasses.replace(case, **state, label=label)`` of the case whose ``__dict__`` is
    ``case_dict`` (a Case has no ``__post_init__``)."""
    case = object.__new__(Case)
    cd = case.__dict__
    cd.update(case_dict)
    cd.update(state)
    cd["label"] = label
    return case


def _label_parts(group: Group) -> tuple[list[str], list[bool]]:
    """'<leaf>=' (the full key where two axes share a leaf) of each axis, in axis order, and
    whether it shows a factor (as :func:`ehbench.study.groups._label`)."""
    leaves = [a.key.rsplit(".", 1)[-1] for a in group.axes]
    heads = [
        f"{leaf if leaves.count(leaf) == 1 else a.key}="
        for a, leaf in zip(group.axes, leaves, strict=True)
    ]
    return heads, [bool(a.values.scale) for a in group.axes]


def sampled_rows(
    base: Case, group: Group, keys: list[_Key], general: Callable[[int], Row]
) -> Iterator[Row]:
    """The rows of a prepared sampled group (:func:`prepare`), in order; ``general(row)``
    builds one the general way (it raises the error of a row whose objects refuse it)."""
    order = {k.axis.key: j for j, k in enumerate(keys)}
    axis_keys = [k.axis.key for k in keys]
    template = IdentityTemplate(base, tuple(axis_keys))
    pos_of = [order[a.key] for a in group.axes]  # axis j -> its place in keys
    heads, factor_shown = _label_parts(group)
    prefix = f"{group.name}: "
    sections = {k.section for k in keys}
    n = len(group.axes[0].values)
    case_dict = base.__dict__
    for start in range(0, n, BLOCK):
        stop = min(n, start + BLOCK)
        si = [k.si(start, stop).tolist() for k in keys]
        raw = [k.axis.values.array[start:stop].tolist() for k in keys]  # type: ignore[attr-defined]
        for r in range(stop - start):
            row = start + r
            vals = [col[r] for col in si]
            try:
                state = _assigned(case_dict, sections, zip(keys, vals, strict=True))
            except (ValueError, TypeError):  # the general path says why, as it always did
                yield general(row)
                continue
            shown = [raw[j][r] for j in pos_of]
            label = prefix + ", ".join(
                f"{h}x{x:g}" if f else f"{h}{x:g}"
                for h, f, x in zip(heads, factor_shown, shown, strict=True)
            )
            case = _new_case(case_dict, state, label)
            params = tuple((a.key, vals[p]) for a, p in zip(group.axes, pos_of, strict=True))
            given = tuple(
                (a.key, {"scale": x} if f else SIValue(x))
                for a, f, x in zip(group.axes, factor_shown, shown, strict=True)
            )
            run_id, case_json = template.identity(vals, label)
            yield row, label, params, given, case, run_id, case_json


# --- grid groups (grid, zip, one at a time) -------------------------------------------


@dataclass(frozen=True)
class GridAxis:
    """One axis of a grid group: where its key sits in the case, each value in SI (as the
    general path converts it, once), and the group base's value of the key."""

    axis: Axis
    section: str
    names: tuple[str, ...]  # field names from the section object down to the leaf
    si: tuple[float, ...]  # value j in SI: converted, or its factor times at_base
    at_base: float  # the group base's value (a factor's base; an axis a row leaves alone)
    scale: bool  # factors (applied after every absolute value, as the general path does)


def _leaf(obj: Any, names: tuple[str, ...]) -> Any:
    for name in names:
        obj = obj.__dict__[name]
    return obj


def _grid_si(obj: Any, axis: Axis, names: tuple[str, ...], meta: Any) -> list | None:
    """Each value of a grid axis in SI, converted as :func:`ehbench.core.strict.merge`
    converts it (:func:`~ehbench.core.strict.convert_field`; a factor: ``SIValue(f * base
    value)``, as the general path makes it), every one inside its field's bounds
    (:func:`~ehbench.core.fields.in_bounds`); None if one fails (the general path says
    which, where)."""
    parent = _leaf(obj, names[:-1])
    at_base = float(parent.__dict__[names[-1]])
    si = []
    for v in axis.values:
        x = SIValue(v.factor * at_base) if isinstance(v, Scale) else v
        try:
            si.append(convert_field(type(parent), names[-1], x, axis.key))
        except Exception:  # any failure: the general path raises it where it did
            return None
    if not all(type(x) is float for x in si) or not np.all(in_bounds(meta, si)):
        return None
    return si


def prepare_grid(base: Case, group: Group) -> list[GridAxis] | None:
    """The axes of a grid group in axis order, each value converted to SI once; None where
    this path does not apply (no axes, a key that is not a real-valued field, a value the
    conversion or its field's bounds refuse: the general path reports that one)."""
    if not group.axes:
        return None
    axes = []
    for a in group.axes:
        where = _path(base, a)
        if where is None:
            return None
        section, names, meta = where
        obj = getattr(base, section)
        at_base = float(_leaf(obj, names))
        si = _grid_si(obj, a, names, meta)
        if si is None:
            return None
        kinds = {isinstance(v, Scale) for v in a.values}
        if len(kinds) != 1:  # factors and absolute values on one axis: the general path
            return None
        axes.append(GridAxis(a, section, names, tuple(si), at_base, kinds == {True}))
    return axes


@dataclass(frozen=True)
class Seeds:
    """A grid group's noise block (:mod:`ehbench.study.noise`): each row repeated over
    ``values`` as :func:`~ehbench.study.noise.with_seeds` repeats a case; ``check(label,
    case)`` raises its error for a noise-free case."""

    values: tuple[int, ...]
    check: Callable[[str, Case], None]


def grid_rows(
    base: Case,
    group: Group,
    axes: list[GridAxis],
    assignments: Iterable[tuple[tuple[Axis, int], ...]],
    labels: Callable[[Axis], list[str]],
    given: Callable[[Any], Any],
    general: Callable[[int, tuple], Iterable[Row]],
    seeds: Seeds | None = None,
) -> Iterator[Row]:
    """The rows of a prepared grid group (:func:`prepare_grid`), one per assignment (the
    general path's ``(axis, value index)`` tuples, in order), or one per seed of each with
    ``seeds``; ``labels(axis)`` gives the label text of each of its values,
    ``given(value)`` a value as listed, ``general(row, assignment)`` builds an assignment's
    rows the general way (it raises the error of a refused one)."""
    place = {id(g.axis): p for p, g in enumerate(axes)}
    texts = [labels(g.axis) for g in axes]
    keys = tuple(g.axis.key for g in axes) + ((SEED_KEY,) if seeds else ())
    template = IdentityTemplate(base, keys)
    sections = {g.section for g in axes}
    prefix, case_dict, orders = f"{group.name}: ", base.__dict__, {}
    for row, assign in enumerate(assignments):
        idx = [(place[id(a)], j) for a, j in assign]
        present = tuple(p for p, _ in idx)
        if present not in orders:  # absolute values first, then factors, as the general path
            orders[present] = [p for p in present if not axes[p].scale] + [
                p for p in present if axes[p].scale
            ]
        values = [g.at_base for g in axes]
        for p, j in idx:
            values[p] = axes[p].si[j]
        try:
            state = _assigned(case_dict, sections, ((axes[p], values[p]) for p in orders[present]))
        except (ValueError, TypeError):  # the general path says why, as it always did
            yield from general(row, assign)
            continue
        label = prefix + ", ".join(texts[p][j] for p, j in idx)
        params = tuple((a.key, values[p]) for (a, _), (p, _) in zip(assign, idx, strict=True))
        shown = tuple((a.key, given(a.values[j])) for a, j in assign)
        case = _new_case(case_dict, state, label)
        if seeds:
            yield from _seeded(seeds, template, (row, label, params, shown, case), values)
            continue
        run_id, case_json = template.identity(values, label)
        yield row, label, params, shown, case, run_id, case_json


def _seeded(seeds: Seeds, template: IdentityTemplate, family: tuple, values: list) -> Iterator:
    """The rows of one family, as :func:`ehbench.study.noise.with_seeds` makes them: the
    case with ``sim.seed`` set (``dataclasses.replace`` of its sim) and the label, position,
    params and given of each seed; the run id and JSON from the template, the seed cut in."""
    row, label, params, given, case = family
    seeds.check(label, case)
    n = len(seeds.values)
    for k, s in enumerate(seeds.values):
        name = f"{label}{SEED_LABEL}{s}"
        new = _new_case(case.__dict__, {"sim": _set(case.sim, "seed", s)}, name)
        run_id, case_json = template.identity([*values, s], name)
        seed = ((SEED_KEY, s),)
        yield row * n + k, name, (*params, *seed), (*given, *seed), new, run_id, case_json
