"""The order of camservo's packages, from the shared modules up to the CLI.

A module may import from its own layer's package and from any layer below; never from a
layer above, nor from a sibling package of its own layer. A package's `config` module is
a leaf (typed settings, nothing else) that the deployment's config gathers from every
stage, so any layer may import it. `tests/test_architecture.py` holds the tree to this
and `benchmarks/architecture.py` counts what breaks it; both read the source with `ast`,
imports inside functions included.
"""

from __future__ import annotations

import ast
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

# Bottom to top. A name is a package (camservo.io) or a shared module (camservo.types).
LAYERS: tuple[frozenset[str], ...] = (
    frozenset(
        {
            "angles",
            "config",
            "efficientnet",
            "errors",
            "events",
            "geometry",
            "interrupt",
            "layers",
            "onnx",
            "paths",
            "plotting",
            "stall",
            "truth",
            "types",
        }
    ),
    frozenset({"io"}),
    frozenset({"agent"}),
    frozenset({"spin"}),
    frozenset({"detect", "orient"}),
    frozenset({"perception"}),
    frozenset({"wander", "control"}),
    frozenset({"fleet"}),
    frozenset({"sim"}),
    frozenset({"deployment"}),
    frozenset({"deploy"}),
    frozenset({"gui"}),
    frozenset({"cli"}),
)
SHARED = LAYERS[0]
RANK = {name: i for i, layer in enumerate(LAYERS) for name in layer}


@dataclass(frozen=True)
class Import:
    module: str  # camservo.x.y, the importer
    target: str  # camservo.a.b, what it imports
    line: int


def modules(src: Path) -> Iterator[tuple[str, ast.Module]]:
    """(dotted name, parsed tree) of every module under src (the camservo package)."""
    for path in sorted(src.rglob("*.py")):
        rel = path.relative_to(src.parent).with_suffix("")
        yield ".".join(rel.parts).removesuffix(".__init__"), ast.parse(path.read_text())


def camservo_imports(name: str, tree: ast.Module) -> Iterator[Import]:
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            targets = [a.name for a in node.names]
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            targets = [node.module]
        else:
            continue
        for target in targets:
            if target.startswith("camservo."):
                yield Import(name, target, node.lineno)


def part(module: str) -> str:
    """The package or shared module a dotted name belongs to: camservo.io.base -> io."""
    return module.split(".")[1]


def breaks_layering(imp: Import) -> bool:
    """An import that goes up, or sideways into a sibling package of the same layer."""
    here, there = part(imp.module), part(imp.target)
    if here == there or imp.target.endswith(".config"):
        return False
    if here not in RANK or there not in RANK:
        return True  # a package nobody placed in LAYERS
    if RANK[there] < RANK[here]:
        return False
    return not (RANK[there] == RANK[here] == 0)


def upward_imports(src: Path) -> list[Import]:
    return [
        imp
        for name, tree in modules(src)
        for imp in camservo_imports(name, tree)
        if breaks_layering(imp)
    ]


def import_cycles(src: Path) -> list[list[str]]:
    """Cycles among modules (each reported once, from its smallest member)."""
    graph: dict[str, set[str]] = {}
    for name, tree in modules(src):
        graph.setdefault(name, set())
        for imp in camservo_imports(name, tree):
            graph[name].add(imp.target)
    cycles: list[list[str]] = []
    for start in sorted(graph):
        stack = [(start, [start])]
        while stack:
            node, trail = stack.pop()
            for nxt in graph.get(node, ()):
                if nxt == start and min(trail) == start:
                    cycles.append(trail)
                elif nxt not in trail and nxt > start and nxt in graph:
                    stack.append((nxt, [*trail, nxt]))
    return cycles
