"""YAML experiment spec -> validated base Case (strict, key paths in every error).

A spec has the top-level keys ``name``, ``description``, ``rig`` (``preset`` plus field
overrides per section), ``controller`` (``kind`` plus that controller's fields),
``reference`` (``kind`` plus its fields), ``sim`` (SimSettings), ``controllers`` (the fields
of other controller kinds, used when a group switches ``controller.kind``) and ``groups``
(studies, expanded by :mod:`ehbench.study.groups`). Quantities may be numbers in SI or strings with
units. ``--set key=value`` overrides are applied to the raw document before validation, so
they are validated exactly like the file. Errors name the key path and, for values that come
from the file, its line (``docs/spec-format.md``).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import yaml

from ehbench.control import CONTROLLERS
from ehbench.control.model import PlantModel
from ehbench.core.strict import SpecError, merge
from ehbench.reference import REFERENCES
from ehbench.rig.presets import PRESETS
from ehbench.sim.case import Case, SimSettings
from ehbench.sim.cycles import check_periodic

MAX_CASES = 1_000_000  #: default limit of a study's expansion (``--max-cases`` raises it)
TOP_KEYS = (
    "name", "description", "rig", "controller", "reference", "sim", "controllers", "groups",
)  # fmt: skip


@dataclass(frozen=True)
class Spec:
    """A parsed spec: its raw document (overrides applied) and the base case."""

    name: str
    text: str
    doc: dict[str, Any] = field(repr=False)
    base: Case = field(repr=False)
    overrides: tuple[str, ...] = ()
    lines: dict[str, int] = field(default_factory=dict, repr=False)
    max_cases: int = MAX_CASES  #: expansion to more cases than this is refused

    def where(self, path: str) -> str:
        """' (line N)' for the YAML line of ``path`` (or its nearest parent), else ''."""
        line = line_of(self.lines, path)
        return f" (line {line})" if line else ""

    def error(self, path: str, message: str) -> SpecError:
        """A SpecError ``'path: message (line N)'``."""
        return SpecError(f"{path}: {message}{self.where(path)}")


def parse_override(item: str) -> tuple[str, Any]:
    """'a.b.c=value' -> ('a.b.c', YAML-parsed value)."""
    key, sep, raw = item.partition("=")
    if not sep or not key.strip():
        raise SpecError(f"--set {item!r}: expected key.path=value")
    try:
        value = yaml.safe_load(raw)
    except yaml.YAMLError:
        raise SpecError(f"{key.strip()}: cannot read value {raw!r}") from None
    return key.strip(), value


def _next_key(node: dict[str, Any], parts: list[str], j: int) -> int:
    """End of the longest run ``parts[j:k]`` naming an existing key of ``node`` (keys may hold
    dots, as a group's ``vary`` keys do), else j + 1."""
    for k in range(len(parts), j + 1, -1):
        name = ".".join(parts[j:k])
        if name in node and (k == len(parts) or isinstance(node[name], dict)):
            return k
    return j + 1


def apply_override(doc: dict[str, Any], key: str, value: Any) -> None:
    """Set ``doc[k1][k2]...`` = value in place, creating mappings on the way.

    A dotted key that exists as one key is matched first, so
    ``groups.ko.vary.controller.k_o`` reaches the ``controller.k_o`` entry of ``vary``."""
    node = doc
    parts = key.split(".")
    j = 0
    while True:
        k = _next_key(node, parts, j)
        name = ".".join(parts[j:k])
        if k == len(parts):
            node[name] = value
            return
        nxt = node.setdefault(name, {})
        if not isinstance(nxt, dict):
            raise SpecError(f"{'.'.join(parts[:k])}: is not a mapping, cannot set {key}")
        node, j = nxt, k


def _section(doc: dict[str, Any], key: str) -> dict[str, Any]:
    value = doc.get(key, {})
    if not isinstance(value, dict):
        raise SpecError(f"{key}: expected a mapping, got {value!r}")
    return dict(value)


def _kind(sec: dict[str, Any], path: str, registry: dict[str, Any]) -> str:
    kind = sec.pop("kind", None)
    if kind not in registry:
        raise SpecError(f"{path}.kind: {kind!r} is not one of {', '.join(registry)}")
    return str(kind)


def build_rig(sec: dict[str, Any]) -> Any:
    preset = sec.pop("preset", "paper")
    if preset not in PRESETS:
        raise SpecError(f"rig.preset: {preset!r} is not one of {', '.join(PRESETS)}")
    return merge(PRESETS[preset](), sec, "rig")


def model_from_file(ctl: dict[str, Any]) -> dict[str, Any]:
    """``controller.model: {from_file: PATH, ...}``: the PlantModel values of a parameter file
    (``ehbench identify`` writes one), the keys given beside ``from_file`` overriding them. A
    relative PATH is taken from the working directory."""
    model = ctl.get("model")
    if not isinstance(model, dict) or "from_file" not in model:
        return ctl
    rest = dict(model)
    src, key = rest.pop("from_file"), "controller.model.from_file"
    if not isinstance(src, str) or not Path(src).is_file():
        raise SpecError(f"{key}: {src!r} is not a file")
    values = read_yaml(read_text(Path(src), f"{key}: {src}"), src)
    unknown = sorted(set(values) - set(PlantModel.__dataclass_fields__))
    if unknown:
        raise SpecError(f"{key}: {src}: {unknown[0]!r} is not a controller model field")
    return {**ctl, "model": {**values, **rest}}


def build_case(doc: dict[str, Any], label: str = "") -> Case:
    """The Case described by a (raw) spec document."""
    unknown = sorted(set(doc) - set(TOP_KEYS))
    if unknown:
        raise SpecError(f"{unknown[0]}: unknown key (expected one of {', '.join(TOP_KEYS)})")
    ctl, ref = _section(doc, "controller"), _section(doc, "reference")
    ckind = _kind(ctl, "controller", CONTROLLERS)
    rkind = _kind(ref, "reference", REFERENCES)
    ctl = model_from_file(ctl)
    return Case(
        rig=build_rig(_section(doc, "rig")),
        controller_kind=ckind,
        controller=merge(CONTROLLERS[ckind].params_cls, ctl, "controller"),
        reference_kind=rkind,
        reference=merge(REFERENCES[rkind], ref, "reference"),
        sim=merge(SimSettings, _section(doc, "sim"), "sim"),
        label=label,
    )


def _check_periodic(case: Case) -> None:
    """SpecError for a sine reference with too few samples per cycle or a sine block shorter
    than its settling window (:func:`ehbench.sim.cycles.check_periodic`)."""
    problem = check_periodic(case)
    if problem:
        raise SpecError(problem)


def _node_lines(node: yaml.Node, path: str, out: dict[str, int]) -> None:
    """Record the 1-based line of every key path below ``node``; duplicate keys are errors."""
    if isinstance(node, yaml.MappingNode):
        for key_node, value_node in node.value:
            sub = f"{path}.{key_node.value}" if path else str(key_node.value)
            if sub in out:
                raise SpecError(f"{sub}: duplicate key (lines {out[sub]} and "
                                f"{key_node.start_mark.line + 1})")  # fmt: skip
            out[sub] = key_node.start_mark.line + 1
            _node_lines(value_node, sub, out)
    elif isinstance(node, yaml.SequenceNode):
        for j, item in enumerate(node.value):
            out[f"{path}[{j}]"] = item.start_mark.line + 1
            _node_lines(item, f"{path}[{j}]", out)


def line_map(text: str) -> dict[str, int]:
    """Key path (``groups.ko.vary.controller.k_o[2]``) -> line in ``text``; YAML must parse."""
    node = yaml.compose(text, Loader=yaml.SafeLoader)
    out: dict[str, int] = {}
    if node is not None:
        _node_lines(node, "", out)
    return out


def line_of(lines: dict[str, int], path: str) -> int | None:
    """The line of ``path`` or of its nearest parent that is in ``lines``."""
    while path:
        if path in lines:
            return lines[path]
        cut = max(path.rfind("."), path.rfind("["))
        path = path[:cut] if cut > 0 else ""
    return None


def _error_path(message: str) -> str:
    """The key path a SpecError message starts with ('a.b[2]: ...' -> 'a.b[2]')."""
    head = message.split(": ", 1)[0]
    return head.split("/", 1)[0] if " " not in head else ""


def with_line(exc: SpecError, lines: dict[str, int]) -> SpecError:
    """``exc`` with ' (line N)' appended when its key path comes from the file."""
    line = line_of(lines, _error_path(str(exc)))
    return SpecError(f"{exc} (line {line})") if line else exc


HDF5_SIGNATURE = b"\x89HDF\r\n\x1a\n"  #: the first 8 bytes of an HDF5 file


def read_text(path: Path, what: str) -> str:
    """The text of a YAML file; SpecError naming ``what`` (the path, or the key that gave it)
    for a file that cannot be read, an HDF5 file or any other binary file."""
    try:
        data = path.read_bytes()
    except OSError as exc:
        raise SpecError(f"{what}: cannot read it ({exc.strerror or exc})") from None
    if data.startswith(HDF5_SIGNATURE):
        raise SpecError(f"{what}: is an HDF5 file (a results file?), expected a YAML spec")
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise SpecError(
            f"{what}: is a binary file (byte 0x{data[exc.start]:02x} at offset {exc.start} is "
            f"not UTF-8), expected a YAML spec"
        ) from None


def read_yaml(text: str, source: str) -> dict[str, Any]:
    try:
        doc = yaml.safe_load(text)
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        where = f" line {mark.line + 1}" if mark else ""
        raise SpecError(f"{source}:{where} is not valid YAML") from None
    if not isinstance(doc, dict):
        raise SpecError(f"{source}: expected a mapping at the top level")
    return doc


def _unshadowed(lines: dict[str, int], keys: list[str]) -> dict[str, int]:
    """Drop the lines of paths an override replaced (their values no longer come from the file)."""

    def hit(path: str) -> bool:
        return any(
            path == k or path.startswith((k + ".", k + "[")) or k.startswith(path + ".")
            for k in keys
        )

    return {p: n for p, n in lines.items() if not hit(p)}


def load_spec(
    path: str | Path, overrides: tuple[str, ...] | list[str] = (), max_cases: int = MAX_CASES
) -> Spec:
    """Read, override and validate a spec file; its expansion is limited to ``max_cases``."""
    p = Path(path)
    if p.is_dir():
        raise SpecError(f"{path}: is a directory, expected a YAML spec file")
    if not p.is_file():
        raise SpecError(f"{path}: no such spec file")
    text = read_text(p, str(path))
    doc = read_yaml(text, str(path))  # freshly parsed: overrides may edit it in place
    parsed = [parse_override(item) for item in overrides]
    for key, value in parsed:
        apply_override(doc, key, value)
    lines = _unshadowed(line_map(text), [key for key, _ in parsed])
    name = doc.get("name", p.stem)
    if not isinstance(name, str) or not name:
        raise with_line(SpecError(f"name: expected a non-empty string, got {name!r}"), lines)
    try:
        base = build_case(doc, label="base")
        _check_periodic(base)
    except SpecError as exc:
        raise with_line(exc, lines) from None
    return Spec(name=name, text=text, doc=doc, base=base, overrides=tuple(overrides),
                lines=lines, max_cases=max_cases)  # fmt: skip
