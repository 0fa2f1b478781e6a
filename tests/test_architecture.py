"""The layer order of docs/architecture.md, kept true: no module imports a higher layer and
no modules import each other in a cycle (imports inside functions count too)."""

from __future__ import annotations

import ast
from collections.abc import Container, Iterable, Mapping
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PACKAGE = "ehbench"

#: Layer of each top-level part of the package, bottom up (docs/architecture.md).
LAYERS: dict[str, int] = {
    "core": 0,
    "rig": 1,
    "reference": 1,
    "control": 2,
    "sim": 3,
    "store": 4,
    "tune": 4,
    "study": 5,
    "analysis": 6,
    "identify": 6,
    "report": 7,
    "console": 8,
    "cli": 9,
    "__main__": 10,  # python -m ehbench: the CLI, one level above it
}
#: The package facade: it may import anything (lazily, tests/test_api.py checks that).
FACADE = PACKAGE


def module_name(path: Path, root: Path) -> str:
    """Dotted name of a source file below ``root`` (``pkg/__init__.py`` is ``pkg``)."""
    parts = list(path.relative_to(root).with_suffix("").parts)
    if parts[-1] == "__init__":
        parts.pop()
    return ".".join(parts)


def _resolve(node: ast.ImportFrom, module: str, is_package: bool) -> str:
    """The absolute module of a ``from ... import`` (relative levels resolved)."""
    if not node.level:
        return node.module or ""
    base = module.split(".") if is_package else module.split(".")[:-1]
    base = base[: len(base) - (node.level - 1)]
    return ".".join([*base, node.module] if node.module else base)


def imported_modules(tree: ast.AST, module: str, is_package: bool,
                     modules: Container[str]) -> set[str]:  # fmt: skip
    """The modules of ``modules`` that an import anywhere in ``tree`` names: ``import a.b``
    gives ``a.b``; ``from a import b`` gives ``a.b`` if that is a module, else ``a`` (the
    parent packages such an import runs are implied, not edges)."""
    found: set[str] = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            found.update(alias.name for alias in node.names)
        elif isinstance(node, ast.ImportFrom):
            target = _resolve(node, module, is_package)
            for alias in node.names:
                sub = f"{target}.{alias.name}"
                found.add(sub if sub in modules else target)
    return {m for m in found if m in modules and m != module}


def module_graph(root: Path, package: str = PACKAGE) -> dict[str, set[str]]:
    """Module -> the package's modules it imports."""
    sources = {module_name(p, root): p for p in sorted((root / package).rglob("*.py"))}
    graph: dict[str, set[str]] = {}
    for name, path in sources.items():
        tree = ast.parse(path.read_text(encoding="utf-8"), filename=str(path))
        graph[name] = imported_modules(tree, name, path.name == "__init__.py", sources)
    return graph


def layer_of(module: str, layers: Mapping[str, int] = LAYERS) -> int | None:
    """Layer of a module from its first part below the package; None for the facade."""
    parts = module.split(".")
    if len(parts) < 2:
        return None
    if parts[1] not in layers:
        raise KeyError(f"{module}: no layer for {parts[1]!r}; add it to LAYERS and the docs")
    return layers[parts[1]]


def _package(module: str) -> str:
    return module.split(".")[1]


def upward_edges(graph: Mapping[str, Iterable[str]],
                 layers: Mapping[str, int] = LAYERS) -> list[str]:  # fmt: skip
    """``upward import: a (layer) -> b (layer)`` for every import of a higher layer, and
    ``sideways import: ...`` for one of another package of the same layer (sideways is
    allowed only inside a package)."""
    found = []
    for src in sorted(graph):
        lo = layer_of(src, layers)
        for dst in sorted(graph[src]):
            hi = layer_of(dst, layers)
            if lo is None or hi is None:
                continue
            if hi > lo or (hi == lo and _package(src) != _package(dst)):
                kind = "upward" if hi > lo else "sideways"
                found.append(f"{kind} import: {src} (layer {lo}) -> {dst} (layer {hi})")
    return found


def cycles(graph: Mapping[str, Iterable[str]]) -> list[list[str]]:
    """Strongly connected components of more than one module (Tarjan), sorted."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on_stack: set[str] = set()
    found: list[list[str]] = []

    def visit(v: str) -> None:
        index[v] = low[v] = len(index)
        stack.append(v)
        on_stack.add(v)
        for w in sorted(graph.get(v, ())):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on_stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            component = []
            while True:
                w = stack.pop()
                on_stack.discard(w)
                component.append(w)
                if w == v:
                    break
            if len(component) > 1:
                found.append(sorted(component))

    for v in sorted(graph):
        if v not in index:
            visit(v)
    return sorted(found)


def violations(graph: Mapping[str, Iterable[str]],
               layers: Mapping[str, int] = LAYERS) -> list[str]:  # fmt: skip
    """Readable lines: every upward edge, then every import cycle."""
    lines = upward_edges(graph, layers)
    lines += [f"import cycle: {' <-> '.join(c)}" for c in cycles(graph)]
    return lines


def test_layers_and_no_cycles() -> None:
    found = violations(module_graph(ROOT))
    assert not found, "layer order of docs/architecture.md broken:\n" + "\n".join(found)


def test_every_part_of_the_package_has_a_layer() -> None:
    for module in module_graph(ROOT):
        layer_of(module)  # KeyError names a part with no layer


def test_checker_reports_upward_edges_and_cycles(tmp_path: Path) -> None:
    """Negative control: a fake package with an upward edge (function-level, relative), a
    sideways edge between two packages of one layer and a cycle inside a package."""
    pkg = tmp_path / "fake"
    for sub in ("core", "sim", "store"):
        (pkg / sub).mkdir(parents=True)
        (pkg / sub / "__init__.py").write_text("")
    (pkg / "__init__.py").write_text("from fake.sim import a\n")  # the facade: allowed
    (pkg / "core" / "low.py").write_text("def f():\n    from ..sim import a\n")
    (pkg / "sim" / "a.py").write_text("from . import b\n")
    (pkg / "sim" / "b.py").write_text("import fake.sim.a\n")
    (pkg / "store" / "c.py").write_text("from fake.sim import b\n")  # down: allowed
    (pkg / "tune.py").write_text("from fake.store import c\n")  # sideways: not allowed
    graph = module_graph(tmp_path, "fake")
    assert graph["fake.core.low"] == {"fake.sim.a"}
    found = violations(graph, {"core": 0, "sim": 3, "store": 4, "tune": 4})
    assert found == [
        "upward import: fake.core.low (layer 0) -> fake.sim.a (layer 3)",
        "sideways import: fake.tune (layer 4) -> fake.store.c (layer 4)",
        "import cycle: fake.sim.a <-> fake.sim.b",
    ]


def test_cycles_finds_every_component() -> None:
    graph = {"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"e"}, "e": {"d"}, "f": {"a"}}
    assert cycles(graph) == [["a", "b", "c"], ["d", "e"]]


@pytest.mark.parametrize(
    ("line", "expected"),
    [
        ("import ehbench.sim.case", {"ehbench.sim.case"}),
        ("from ehbench.sim import case", {"ehbench.sim.case"}),
        ("from ehbench.sim.case import Case", {"ehbench.sim.case"}),
        ("from ehbench.sim import Case", {"ehbench.sim"}),
        ("from .sim import case", {"ehbench.sim.case"}),
    ],
)
def test_import_forms(line: str, expected: set[str]) -> None:
    modules = {"ehbench", "ehbench.sim", "ehbench.sim.case", "ehbench.cli"}
    assert imported_modules(ast.parse(line), "ehbench.cli", False, modules) == expected
