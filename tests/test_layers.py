"""The import-layer contract of ``src/imdob``: imports run one way, no cycles, no private names.

The layers, bottom to top (a module may import its own layer's modules and any lower layer's)::

    0  helpers      imdob.errors, imdob._display, imdob._io, imdob._json, imdob._registry,
                    imdob._style, imdob._version
    1  models       imdob.observer, imdob.plant, imdob.export.runtime (the exported step,
                    which the observers' digital laws run)
    2  scenario     imdob.scenario
    3  exact        imdob.exact
    4  controllers  imdob.controllers
    5  analyses     imdob.loop, imdob.robust, imdob.simulation
    6  digital      imdob.digital, imdob.export
    7  report       imdob.report, imdob.design
    8  campaigns    imdob.campaign
    9  shell        imdob.cli, imdob.__main__
   10  public API   imdob (``__init__``: names resolved on first use)

Every import counts, at module top or inside a function (a lazy import that hides a cycle is
still a cycle). Imports under ``if TYPE_CHECKING:`` are annotations only: they must respect the
layers but do not take part in the cycle check, since they never run. The checker reads the
sources with :mod:`ast`; it imports nothing from imdob.
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

SRC = Path(__file__).resolve().parents[1] / "src" / "imdob"

LAYERS: dict[str, int] = {
    "imdob.errors": 0,
    "imdob._display": 0,
    "imdob._io": 0,
    "imdob._json": 0,
    "imdob._registry": 0,
    "imdob._style": 0,
    "imdob._version": 0,
    "imdob.observer": 1,
    "imdob.plant": 1,
    "imdob.export.runtime": 1,
    "imdob.scenario": 2,
    "imdob.exact": 3,
    "imdob.controllers": 4,
    "imdob.loop": 5,
    "imdob.robust": 5,
    "imdob.simulation": 5,
    "imdob.digital": 6,
    "imdob.design": 7,
    "imdob.export": 6,
    "imdob.report": 7,
    "imdob.campaign": 8,
    "imdob.cli": 9,
    "imdob.__main__": 9,
    "imdob": 10,
}


def layer(module: str) -> tuple[str, int]:
    """The layer entry that owns ``module`` (longest matching prefix)."""
    parts = module.split(".")
    for k in range(len(parts), 0, -1):
        prefix = ".".join(parts[:k])
        if prefix in LAYERS:
            return prefix, LAYERS[prefix]
    raise AssertionError(f"{module} is in no layer: add it to LAYERS")


def read_sources(root: Path = SRC) -> dict[str, str]:
    """``{dotted module name: source}`` for every ``.py`` file below ``root``."""
    sources = {}
    for path in sorted(root.rglob("*.py")):
        parts = list(path.relative_to(root.parent).with_suffix("").parts)
        if parts[-1] == "__init__":
            parts.pop()
        sources[".".join(parts)] = path.read_text(encoding="utf-8")
    return sources


def _is_type_checking(node: ast.If) -> bool:
    test = node.test
    return (isinstance(test, ast.Name) and test.id == "TYPE_CHECKING") or (
        isinstance(test, ast.Attribute) and test.attr == "TYPE_CHECKING"
    )


def imports(module: str, source: str, modules: set[str]) -> list[tuple[str, list[str], bool]]:
    """``(imported module, names, type_only)`` for each ``imdob`` import in ``source``.

    ``from imdob.loop import figures`` names the submodule ``imdob.loop.figures`` when that is
    a module; relative imports are resolved against ``module``.
    """
    found: list[tuple[str, list[str], bool]] = []
    is_package = module in modules and _is_package(module, modules)
    package = module if is_package else module.rpartition(".")[0]

    def visit(node: ast.AST, type_only: bool) -> None:
        if isinstance(node, ast.If) and _is_type_checking(node):
            for child in node.body:
                visit(child, True)
            for child in node.orelse:
                visit(child, type_only)
            return
        if isinstance(node, ast.Import):
            for alias in node.names:
                if alias.name == "imdob" or alias.name.startswith("imdob."):
                    found.append((alias.name, [], type_only))
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                anchor = package.split(".")
                anchor = anchor[: len(anchor) - (node.level - 1)]
                base = ".".join([*anchor, base] if base else anchor)
            if base == "imdob" or base.startswith("imdob."):
                names = [a.name for a in node.names]
                submodules = [f"{base}.{n}" for n in names if f"{base}.{n}" in modules]
                for sub in submodules:
                    found.append((sub, [], type_only))
                rest = [n for n in names if f"{base}.{n}" not in modules]
                if rest or not submodules:
                    found.append((base, rest, type_only))
        for child in ast.iter_child_nodes(node):
            visit(child, type_only)

    visit(ast.parse(source), False)
    return found


def _is_package(module: str, modules: set[str]) -> bool:
    return any(other.startswith(module + ".") for other in modules) or module == "imdob"


def violations(sources: dict[str, str]) -> list[str]:
    """Every broken rule: upward imports, private names from other modules, cycles."""
    modules = set(sources)
    problems: list[str] = []
    graph: dict[str, set[str]] = {m: set() for m in modules}
    for module, source in sources.items():
        level = layer(module)[1]
        for target, names, type_only in imports(module, source, modules):
            target_level = layer(target)[1]
            if target_level > level:
                problems.append(
                    f"upward import: {module} (layer {level}) imports {target} "
                    f"(layer {target_level})"
                )
            private = [n for n in names if n.startswith("_") and n != "__version__"]
            if private and target != module:
                problems.append(
                    f"private name: {module} imports {', '.join(private)} from {target}"
                )
            if not type_only and target != module:
                graph[module].add(target)
    problems += [f"import cycle: {' -> '.join(c)}" for c in cycles(graph)]
    return problems


def cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """One cycle per strongly connected component with more than one module (Tarjan)."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on_stack: set[str] = set()
    found: list[list[str]] = []

    def strongconnect(v: str) -> None:
        index[v] = low[v] = len(index)
        stack.append(v)
        on_stack.add(v)
        for w in sorted(graph.get(v, ())):
            if w not in graph:
                continue
            if w not in index:
                strongconnect(w)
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
                found.append([*sorted(component), sorted(component)[0]])

    for v in sorted(graph):
        if v not in index:
            strongconnect(v)
    return found


def test_src_imdob_keeps_the_layer_contract():
    sources = read_sources()
    assert len(sources) > 30
    assert violations(sources) == []


def test_every_module_has_a_layer():
    for module in read_sources():
        layer(module)


@pytest.mark.parametrize(
    ("planted", "expected"),
    [
        (  # a lazy import inside a function still closes a cycle
            {
                "imdob.loop.a": "from imdob.loop.b import f\n",
                "imdob.loop.b": "def f():\n    from imdob.loop.a import g\n",
            },
            "import cycle: imdob.loop.a -> imdob.loop.b -> imdob.loop.a",
        ),
        (
            {"imdob.observer.x": "from imdob.report.build import build_report\n"},
            "upward import: imdob.observer.x (layer 1) imports imdob.report.build (layer 7)",
        ),
        (
            {"imdob.loop.x": "from imdob.robust.sets import _arm_inertias\n"},
            "private name: imdob.loop.x imports _arm_inertias from imdob.robust.sets",
        ),
        (  # type-only imports must respect the layers too
            {
                "imdob.plant.x": "from typing import TYPE_CHECKING\n"
                "if TYPE_CHECKING:\n    from imdob.scenario.model import Scenario\n"
            },
            "upward import: imdob.plant.x (layer 1) imports imdob.scenario.model (layer 2)",
        ),
    ],
)
def test_the_checker_finds_a_planted_violation(planted, expected):
    sources = {**read_sources(), **planted}
    assert expected in violations(sources)


def test_type_only_imports_do_not_make_a_cycle():
    planted = {
        "imdob.loop.results": "from imdob.loop.figs import draw\n",
        "imdob.loop.figs": "from typing import TYPE_CHECKING\n"
        "if TYPE_CHECKING:\n    from imdob.loop.results import Result\n",
    }
    assert not [v for v in violations({**read_sources(), **planted}) if "imdob.loop.figs" in v]
