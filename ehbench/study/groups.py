"""Study expansion: a spec's ``groups`` -> the cases to run (pure functions): one at a time
(:func:`iter_expand`, a generator) or as a list (:func:`expand`).

A study is the spec's base case plus named groups. Each group varies dotted keys of the case
(``controller.k_o``, ``controller.model.beta_e``, ``rig.specimen.K_s``, ``sim.Ts``, ...)

- ``mode: grid`` (default): the cartesian product of the value lists, first key slowest;
- ``mode: zip``: lists of equal length taken together;
- ``mode: one_at_a_time``: each key varied alone, the others at the group's base.

A value list is either absolute values (numbers in SI or quantity strings, as anywhere in a
spec) or ``{scale: [f, ...]}``: factors that multiply the case's own value of that key
after unit conversion. ``set:`` fixes keys for every case of the group; ``noise: {seeds:
N}`` repeats every case over N sensor-noise seeds (:mod:`ehbench.study.noise`). Changing
``controller.kind`` (in ``vary`` or ``set``) replaces the controller section with the
spec's top-level ``controllers.<kind>`` block (or that kind's defaults). The order of
resolution of one case: the base document, the kind block, ``set``, the structural keys
(``controller.kind``, ``reference.kind``, ``rig.preset``), the absolute values, then the
scale factors. ``docs/spec-format.md`` describes the format; every error names its key path
and line.
"""

from __future__ import annotations

import dataclasses
import functools
import itertools
import json
import math
import os
import re
from collections.abc import Iterable, Iterator
from dataclasses import dataclass
from typing import Any

from ehbench.core.strict import SpecError, merge
from ehbench.core.units import SIValue
from ehbench.sim.case import Case, field_names
from ehbench.store import Listing, make_listing
from ehbench.study import frequency, rows
from ehbench.study.bases import group_base, parse_controllers
from ehbench.study.keys import (
    STRUCTURAL,
    Axis,
    Group,
    Scale,
    check_key,
    field_hints,
    nested,
    parse_set,
)
from ehbench.study.noise import Noise, check_noisy, parse_noise, seed_count, with_seeds
from ehbench.study.sampling import parse_sampled_group, sampled_count
from ehbench.study.spec import MAX_CASES, Spec  # noqa: F401 - MAX_CASES: re-exported

MODES = ("grid", "zip", "one_at_a_time")
GROUP_KEYS = ("description", "mode", "vary", "set", "kind", "noise")
BASE_STUDY = "base"  #: study name of the base case of a spec without groups
_NAME = re.compile(r"^[A-Za-z0-9_][A-Za-z0-9_.@-]*$")


@dataclass(frozen=True)
class StudyCase:
    """One listed case of a study: which group, its label and varied values, the Case.

    ``params`` maps each varied dotted key to its resolved value (SI for quantities; the
    name for kinds); ``given`` to the value as written (``{"scale": f}`` for a factor).
    """

    study: str
    position: int
    label: str
    params: tuple[tuple[str, Any], ...]
    given: tuple[tuple[str, Any], ...]
    case: Case
    run_id: str
    #: the listing's JSON of ``case.to_dict()``, computed with the run id (``Case.identity``)
    case_json: str = dataclasses.field(default="", repr=False, compare=False)

    @classmethod
    def build(
        cls, study: str, position: int, label: str, params: tuple, given: tuple, case: Case
    ) -> StudyCase:
        """A StudyCase with its run id and listing JSON from one ``case.to_dict()``."""
        run_id, case_json = case.identity()
        return cls(study, position, label, params, given, case, run_id, case_json)  # fmt: skip

    @property
    def controller(self) -> str:
        """The controller kind of the case."""
        return self.case.controller_kind

    def listing(self) -> Listing:
        """This case as the results file lists it (:func:`ehbench.store.make_listing`)."""
        if not self.case_json:
            return make_listing(self.study, self.position, self.label, self.run_id,
                                self.controller, dict(self.params), dict(self.given),
                                self.case.to_dict())  # fmt: skip
        return Listing(self.study, self.position, self.label, self.run_id, self.controller,
                       dict(self.params), dict(self.given), self.case_json)  # fmt: skip


# --- parsing --------------------------------------------------------------------------


def parse_groups(spec: Spec) -> tuple[Group, ...]:
    """The spec's groups, validated in structure (values are checked at expansion)."""
    raw = spec.doc.get("groups")
    if raw is None:
        return ()
    if not isinstance(raw, dict):
        raise spec.error("groups", f"expected a mapping of group name -> group, got {raw!r}")
    if not raw:
        raise spec.error("groups", "is empty (leave it out to run the base case alone)")
    return tuple(_parse_group(spec, name, body) for name, body in raw.items())


def _parse_group(spec: Spec, name: Any, body: Any) -> Group:
    path = f"groups.{name}"
    if not isinstance(name, str) or not _NAME.match(name):
        raise spec.error(path, "a group name uses letters, digits, '_', '.', '-' and '@' only")
    if not isinstance(body, dict):
        raise spec.error(path, f"expected a mapping with vary/mode/set, got {body!r}")
    if body.get("kind") == frequency.KIND:  # stepped sines (ehbench.study.frequency)
        return frequency.parse_frequency_group(spec, name, body)
    if body.get("kind", "grid") != "grid":  # monte_carlo, sensitivity (or a bad kind)
        return parse_sampled_group(spec, name, body)
    unknown = [k for k in body if k not in GROUP_KEYS]
    if unknown:
        raise spec.error(
            f"{path}.{unknown[0]}", f"unknown key (expected one of {', '.join(GROUP_KEYS)})"
        )
    mode = body.get("mode", "grid")
    if mode not in MODES:
        raise spec.error(f"{path}.mode", f"{mode!r} is not one of {', '.join(MODES)}")
    description = body.get("description", "")
    if not isinstance(description, str):
        raise spec.error(f"{path}.description", f"expected a string, got {description!r}")
    axes = _parse_vary(spec, path, body)
    fixed = parse_set(spec, path, body, axes)
    if mode == "zip":
        _check_zip(spec, path, axes)
    return Group(name, mode, axes, fixed, description)


def _parse_vary(spec: Spec, path: str, body: dict[str, Any]) -> tuple[Axis, ...]:
    if "vary" not in body:
        return ()
    vary = body["vary"]
    if not isinstance(vary, dict) or not vary:
        raise spec.error(
            f"{path}.vary", f"expected a non-empty mapping of key -> values, got {vary!r}"
        )
    return tuple(_parse_axis(spec, f"{path}.vary", key, value) for key, value in vary.items())


def _parse_axis(spec: Spec, vpath: str, key: Any, value: Any) -> Axis:
    path = f"{vpath}.{key}"
    check_key(spec, path, key)
    form = ""
    if isinstance(value, dict):
        forms = [k for k in value if k in ("values", "scale")]
        if len(value) != 1 or len(forms) != 1:
            raise spec.error(path, f"expected {{values: [...]}} or {{scale: [...]}}, got {value!r}")
        form = forms[0]
        value = value[form]
    if not isinstance(value, list):
        raise spec.error(
            f"{path}.{form}" if form else path, f"expected a list of values, got {value!r}"
        )
    if not value:
        raise spec.error(f"{path}.{form}" if form else path, "is an empty list (an empty grid)")
    axis = Axis(key, tuple(value), path, form)
    if form == "scale":
        return Axis(key, tuple(_scale(spec, axis, j) for j in range(len(value))), path, form)
    return axis


def _scale(spec: Spec, axis: Axis, j: int) -> Scale:
    f = axis.values[j]
    where = axis.value_path(j)
    if axis.key in STRUCTURAL:
        raise spec.error(where, f"scale needs a real-valued field; {axis.key} is a name")
    if isinstance(f, bool) or not isinstance(f, (int, float)) or not math.isfinite(f):
        raise spec.error(where, f"a scale factor must be a finite number, got {f!r}")
    return Scale(float(f))


def _check_zip(spec: Spec, path: str, axes: tuple[Axis, ...]) -> None:
    lengths = {a.key: len(a.values) for a in axes}
    if len(set(lengths.values())) > 1:
        shown = ", ".join(f"{k}: {n}" for k, n in lengths.items())
        raise spec.error(f"{path}.vary", f"zip needs lists of equal length, got {shown}")


# --- expansion ------------------------------------------------------------------------


def _raw_length(value: Any) -> int:
    """Length of a raw ``vary`` value list (plain, ``{values: }`` or ``{scale: }``), else 0."""
    if isinstance(value, dict) and len(value) == 1:
        value = next(iter(value.values()))
    return len(value) if isinstance(value, list) else 0


def raw_count(body: Any) -> int:
    """Cases a group will expand to, from its raw definition (nothing built or drawn): grid
    product, zip length, one-at-a-time sum, or :func:`~ehbench.study.sampling.sampled_count`;
    0 where the group is malformed (its parsing reports that)."""
    if not isinstance(body, dict):
        return 0
    if body.get("kind") == frequency.KIND:
        return frequency.frequency_count(body)
    if body.get("kind", "grid") != "grid":
        return sampled_count(body)
    vary = body.get("vary")
    sizes = [_raw_length(v) for v in vary.values()] if isinstance(vary, dict) else []
    if not sizes:
        return seed_count(body)
    mode = body.get("mode", "grid")
    n = math.prod(sizes) if mode == "grid" else max(sizes) if mode == "zip" else sum(sizes)
    return n * seed_count(body)  # a noise block repeats each case (ehbench.study.noise)


#: Memory a run keeps per listed case in the parent (its case, listing and table rows):
#: about 5 kB measured on the Monte Carlo benchmark spec, with a margin for the tables
#: built at a commit [bytes]
PARENT_BYTES_PER_CASE = 8_000
MEMORY_SHARE = 0.5  #: a study may plan to use at most this share of the physical memory


def physical_memory() -> int:
    """This machine's physical memory [bytes] (0 where the OS does not say)."""
    try:
        return int(os.sysconf("SC_PHYS_PAGES") * os.sysconf("SC_PAGE_SIZE"))
    except (ValueError, OSError, AttributeError):
        return 0


def check_memory(spec: Spec, total: int) -> None:
    """SpecError, at once, when ``total`` listed cases would need more memory in the parent
    than MEMORY_SHARE of this machine's (PARENT_BYTES_PER_CASE each)."""
    mem = physical_memory()
    need = total * PARENT_BYTES_PER_CASE
    if mem and need > MEMORY_SHARE * mem:
        raise spec.error(
            "groups", f"expand to {total} cases; a run keeps about "
            f"{PARENT_BYTES_PER_CASE // 1000} kB per listed case in memory, {need / 1e9:.0f} GB "
            f"in all, more than half of this machine's {mem / 1e9:.0f} GB: split the study "
            f"into several specs (or fewer cases)",
        )  # fmt: skip


def check_size(spec: Spec) -> int:
    """The number of cases the spec's groups expand to, counted before anything is built;
    SpecError naming the count and the limit (``spec.max_cases``) when it is larger, or
    the memory it would need when that is more than the machine has (:func:`check_memory`)."""
    raw = spec.doc.get("groups")
    if not isinstance(raw, dict):
        return 1
    sizes = {name: raw_count(body) for name, body in raw.items()}
    total = sum(sizes.values())
    if total > spec.max_cases:
        name = max(sizes, key=lambda k: sizes[k])
        raise spec.error(
            "groups", f"expand to {total} cases, more than the limit of {spec.max_cases} "
            f"(groups.{name}: {sizes[name]}; --max-cases N raises the limit)",
        )  # fmt: skip
    check_memory(spec, total)
    return total


def count(group: Group) -> int:
    """Number of cases a group expands to."""
    sizes = [len(a.values) for a in group.axes]
    if not sizes:
        return 1
    if group.mode == "grid":
        return math.prod(sizes)
    return sizes[0] if group.mode == "zip" else sum(sizes)


def iter_assignments(group: Group) -> Iterator[tuple[tuple[Axis, int], ...]]:
    """The (axis, value index) tuples of each case of a group, in order, one at a time."""
    axes = group.axes
    if not axes:
        yield ()
        return
    if group.mode == "grid":
        ranges = [range(len(a.values)) for a in axes]
        for idx in itertools.product(*ranges):
            yield tuple(zip(axes, idx, strict=True))
    elif group.mode == "zip":
        for j in range(len(axes[0].values)):
            yield tuple((a, j) for a in axes)
    else:
        for a in axes:
            for j in range(len(a.values)):
                yield ((a, j),)


def assignments(group: Group) -> list[tuple[tuple[Axis, int], ...]]:
    """The (axis, value index) tuples of each case of a group, in order."""
    return list(iter_assignments(group))


def iter_expand(spec: Spec) -> Iterator[StudyCase]:
    """Every listed case of the spec, group by group (the base case alone without groups),
    built one at a time: memory stays flat in the number of cases (a sampled group holds
    its design matrix, 8 bytes a value, and builds each case from its row when asked).
    The size is checked (:func:`check_size`) and the groups parsed before the first case
    is yielded, so a bad spec fails before anything runs."""
    check_size(spec)  # before any group is parsed: a sampled one draws its design
    groups = parse_groups(spec)
    blocks = parse_controllers(spec)
    if not groups:
        base = dataclasses.replace(spec.base, label=BASE_STUDY)
        return iter([StudyCase.build(BASE_STUDY, 0, BASE_STUDY, (), (), base)])
    raw = spec.doc["groups"]
    total = sum(count(g) * seed_count(raw[g.name]) for g in groups)
    if total > spec.max_cases:  # the raw count agrees; kept as the guard of record
        raise spec.error("groups", f"expand to {total} cases, more than the limit of "
                         f"{spec.max_cases} (--max-cases N raises it)")  # fmt: skip
    return _cases(spec, blocks, groups)


def _cases(spec: Spec, blocks: dict, groups: tuple[Group, ...]) -> Iterator[StudyCase]:
    bases: dict[str, Case] = {}  # memo of the group bases (:func:`_base`), across groups
    for group in groups:
        noise = parse_noise(spec, group.name, spec.doc["groups"][group.name])
        seeded = _grid_cases(spec, blocks, group, bases, noise) if group.design is None else None
        if seeded is not None:  # its seeds included
            yield from seeded
            continue
        cases = _sampled_cases(spec, blocks, group, bases) if group.design is not None else None
        cases = cases or (
            _study_case(spec, blocks, group, position, assign, bases)
            for position, assign in enumerate(iter_assignments(group))
        )
        yield from with_seeds(spec, noise, cases)


def _sampled_cases(spec: Spec, blocks: dict, group: Group, bases: dict) -> Iterator | None:
    """The cases of a sampled group by :mod:`ehbench.study.rows` (the same cases as
    :func:`_study_case` gives, a few times cheaper), None where that path does not apply."""
    base = _base(spec, blocks, group, (), bases)
    keys = rows.prepare(base, group)
    if keys is None:
        return None
    axes = group.axes

    def general(row: int) -> tuple:
        return _row(_study_case(spec, blocks, group, row, tuple((a, row) for a in axes), bases))

    name = group.name
    return (StudyCase(name, *r) for r in rows.sampled_rows(base, group, keys, general))


def _grid_cases(
    spec: Spec, blocks: dict, group: Group, bases: dict, noise: Noise | None = None
) -> Iterator | None:
    """The cases of a grid group (grid, zip, one at a time) by :mod:`ehbench.study.rows`,
    each repeated over the seeds of ``noise`` (the same cases as :func:`_study_case` and
    :func:`~ehbench.study.noise.with_seeds` give, a few times cheaper), None where that path
    does not apply (a structural key: each of its values has its own base)."""
    if not group.axes or any(a.key in STRUCTURAL for a in group.axes):
        return None
    base = _base(spec, blocks, group, (), bases)
    axes = rows.prepare_grid(base, group)
    if axes is None:
        return None

    def labels(axis: Axis) -> list[str]:
        return _label_items(group, [(axis, j) for j in range(len(axis.values))])

    def general(position: int, assign: tuple) -> list[tuple]:
        sc = _study_case(spec, blocks, group, position, assign, bases)
        return [_row(c) for c in with_seeds(spec, noise, [sc])]

    seeds = None
    if noise is not None:
        check = functools.partial(check_noisy, spec, noise)
        seeds = rows.Seeds(tuple(noise.values()), check)
    assignments = iter_assignments(group)
    found = rows.grid_rows(base, group, axes, assignments, labels, _given, general, seeds)
    return (StudyCase(group.name, *r) for r in found)


def _row(sc: StudyCase) -> tuple:
    """A StudyCase as a row of :mod:`ehbench.study.rows` (all but its study)."""
    return sc.position, sc.label, sc.params, sc.given, sc.case, sc.run_id, sc.case_json


def expand(spec: Spec) -> list[StudyCase]:
    """Every listed case of the spec, group by group, as a list (:func:`iter_expand`)."""
    return list(iter_expand(spec))


def unique_cases(cases: Iterable[StudyCase]) -> list[StudyCase]:
    """The first listing of each run id, in order (a case listed twice runs once)."""
    seen: dict[str, StudyCase] = {}
    for c in cases:
        seen.setdefault(c.run_id, c)
    return list(seen.values())


def _study_case(
    spec: Spec,
    blocks: dict,
    group: Group,
    position: int,
    assign: tuple[tuple[Axis, int], ...],
    bases: dict,
) -> StudyCase:
    struct = tuple((a, j) for a, j in assign if a.key in STRUCTURAL)
    case = _base(spec, blocks, group, struct, bases)
    rest = [(a, j) for a, j in assign if a.key not in STRUCTURAL]
    for a, j in [p for p in rest if not isinstance(p[0].values[p[1]], Scale)]:
        case = _apply(spec, case, a, j, a.values[j])
    for a, j in [p for p in rest if isinstance(p[0].values[p[1]], Scale)]:
        scaled = SIValue(a.values[j].factor * _float_at(spec, case, a, j))  # computed, in SI
        case = _apply(spec, case, a, j, scaled)
    label = _label(group, assign)
    case = dataclasses.replace(case, label=label)
    params = tuple((a.key, _resolved(case, a, j)) for a, j in assign)
    given = tuple((a.key, _given(a.values[j])) for a, j in assign)
    return StudyCase.build(group.name, position, label, params, given, case)


def _base(spec: Spec, blocks: dict, group: Group, struct: tuple, bases: dict) -> Case:
    """The group's base case for its structural values (:func:`group_base`), memoised in
    ``bases`` by what it is made of: the group's ``set`` and those values, as written (two
    groups alike share one; an error is raised, naming its group, every time). The memo
    is typed: a computed SIValue (exempt from the plausibility check) and the same number
    as written are not alike."""
    memo = _typed((group.fixed, tuple((a.key, a.values[j]) for a, j in struct)))
    if memo not in bases:
        bases[memo] = group_base(spec, blocks, group, struct)
    return bases[memo]


def _typed(value: Any) -> str:
    """A memo key of a value as written: its repr with the type of every part in it."""
    if isinstance(value, dict):
        inner = ", ".join(f"{_typed(k)}: {_typed(v)}" for k, v in value.items())
        return f"dict{{{inner}}}"
    if isinstance(value, (list, tuple)):
        return f"{type(value).__qualname__}[{', '.join(_typed(v) for v in value)}]"
    return f"{type(value).__qualname__}({value!r})"


def _apply(spec: Spec, case: Case, axis: Axis, j: int, value: Any) -> Case:
    """The case with ``axis.key`` set to ``value`` (strictly validated, units converted)."""
    section, data = nested(axis.key, value)
    try:
        new = merge(getattr(case, section), data, section)
    except SpecError as exc:
        where = axis.value_path(j)
        raise SpecError(f"{where}: {exc}{spec.where(where)}") from None
    return dataclasses.replace(case, **{section: new})


def _walk(case: Case, key: str) -> tuple[Any, Any]:
    """(value, declared type) of a dotted key of the case; SpecError naming the key."""
    section, *parts = key.split(".")
    obj: Any = getattr(case, section)
    tp: Any = type(obj)
    path = section
    for part in parts:
        if not dataclasses.is_dataclass(obj):
            raise SpecError(f"{path}: is not a mapping, has no key {part!r}")
        names = field_names(type(obj))
        if part not in names:
            raise SpecError(f"{path}.{part}: unknown key (expected one of {', '.join(names)})")
        cls: Any = type(obj)
        obj, tp, path = getattr(obj, part), field_hints(cls)[part], f"{path}.{part}"
    return obj, tp


def _float_at(spec: Spec, case: Case, axis: Axis, j: int) -> float:
    """The case's value of a real-valued key, the base of a scale factor [SI]."""
    where = axis.value_path(j)
    try:
        value, tp = _walk(case, axis.key)
    except SpecError as exc:
        raise SpecError(f"{where}: {exc}{spec.where(where)}") from None
    if tp is not float:
        name = getattr(tp, "__name__", str(tp))
        raise spec.error(where, f"scale needs a real-valued field; {axis.key} is {name}")
    return float(value)


def _resolved(case: Case, axis: Axis, j: int) -> Any:
    """The case's value of a varied key, JSON-ready (SI numbers, names, plain dicts)."""
    if axis.key == "controller.kind":
        return case.controller_kind
    if axis.key == "reference.kind":
        return case.reference_kind
    if axis.key == "rig.preset":
        return axis.values[j]
    value, _ = _walk(case, axis.key)
    if dataclasses.is_dataclass(value) and not isinstance(value, type):
        return json.loads(json.dumps(dataclasses.asdict(value), default=list))
    return list(value) if isinstance(value, tuple) else value


def _given(value: Any) -> Any:
    return {"scale": value.factor} if isinstance(value, Scale) else value


def _show(value: Any) -> str:
    if isinstance(value, Scale):
        return f"x{value.factor:g}"
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, (int, float)):
        return f"{value:g}"
    if isinstance(value, str):
        return value
    return json.dumps(value, separators=(",", ":"), default=str)


def _label(group: Group, assign: tuple[tuple[Axis, int], ...]) -> str:
    """'<group>: <leaf>=<value>, ...' (the full key where two axes share a leaf)."""
    if not assign:
        return group.name
    return f"{group.name}: " + ", ".join(_label_items(group, assign))


def _label_items(group: Group, assign: Iterable[tuple[Axis, int]]) -> list[str]:
    """'<leaf>=<value>' of each (axis, value index) (the full key where two axes of the
    group share a leaf)."""
    leaves = [a.key.rsplit(".", 1)[-1] for a in group.axes]

    def name(a: Axis) -> str:
        leaf = a.key.rsplit(".", 1)[-1]
        return leaf if leaves.count(leaf) == 1 else a.key

    return [f"{name(a)}={_show(a.values[j])}" for a, j in assign]
