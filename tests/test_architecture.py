"""Guards of the layering that DESIGN.md asks for."""

import ast
from pathlib import Path

import camservo

SRC = Path(camservo.__file__).parent
# Modules that may handle ground truth: the simulator, and the recording format that
# stores it on its own topic for evaluation.
TRUTH_ALLOWED = ("camservo.sim", "camservo.io.recording", "camservo.eval")


def _modules():
    for path in SRC.rglob("*.py"):
        rel = path.relative_to(SRC.parent).with_suffix("")
        name = ".".join(rel.parts).removesuffix(".__init__")
        yield name, ast.parse(path.read_text())


def _imports(tree):
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            yield from (a.name for a in node.names)
        elif isinstance(node, ast.ImportFrom) and node.module:
            yield node.module


def test_only_the_simulator_imports_pybullet():
    offenders = [
        name
        for name, tree in _modules()
        if not name.startswith("camservo.sim")
        and any(m.split(".")[0] in ("pybullet", "pybullet_data") for m in _imports(tree))
    ]
    assert offenders == []


def test_ground_truth_stays_with_simulation_and_evaluation():
    offenders = [
        name
        for name, tree in _modules()
        if not name.startswith(TRUTH_ALLOWED) and "camservo.truth" in set(_imports(tree))
    ]
    assert offenders == []


def test_modules_stay_small():
    long = {p.name: n for p in SRC.rglob("*.py") if (n := len(p.read_text().splitlines())) > 500}
    assert long == {}
