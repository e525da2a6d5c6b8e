"""The architecture's figures, measured from the tree: benchmarks/results/architecture.json.

- readme_lines: lines of README.md (the bar: at most 200).
- step_functions: per step that moves the robot, how many functions in src/camservo run
  its robot-driving loop (spin: `_one_spin`, wander: `run_wander`, follow: `run_follow`),
  each such function being one implementation of the step (the bar: 1 each).
- upward_imports: imports that go up a layer or sideways (`camservo.layers`; the bar: 0).
- test_fast_s, test_all_s (full profile only; null otherwise): wall time of `make
  test-fast` (ruff and the fast lane) and of `make test` (ruff and the whole suite, as
  CI runs it), run here one after the other. Time them with nothing else running on the
  machine.

    .venv/bin/python -m benchmarks run architecture --profile full
"""

from __future__ import annotations

import argparse
import ast
import json
import subprocess
import time
from pathlib import Path

import camservo
from benchmarks.common import suffix_of
from camservo.layers import import_cycles, modules, upward_imports

ROOT = Path(__file__).resolve().parent.parent
SRC = Path(camservo.__file__).parent
RESULTS = Path(__file__).parent / "results"
LOOPS = {"spin": "_one_spin", "wander": "run_wander", "follow": "run_follow"}


def _called_names(fn: ast.AST) -> set[str]:
    names = set()
    for node in ast.walk(fn):
        if isinstance(node, ast.Call):
            f = node.func
            names.add(f.id if isinstance(f, ast.Name) else getattr(f, "attr", ""))
    return names


def step_implementations(src: Path = SRC) -> dict[str, list[str]]:
    """step -> the functions (module:qualified name) that run its robot-driving loop."""
    found: dict[str, list[str]] = {step: [] for step in LOOPS}
    for name, tree in modules(src):
        for node in ast.walk(tree):
            if not isinstance(node, ast.FunctionDef | ast.AsyncFunctionDef):
                continue
            called = _called_names(node)
            for step, loop in LOOPS.items():
                if loop in called:
                    found[step].append(f"{name}:{node.name}")
    return found


def _timed(cmd: list[str]) -> float:
    t0 = time.monotonic()
    done = subprocess.run(cmd, cwd=ROOT, check=False)
    if done.returncode != 0:
        raise SystemExit(f"{' '.join(cmd)} failed with {done.returncode}")
    return time.monotonic() - t0


def measure(time_tests: bool) -> dict[str, object]:
    implementations = step_implementations()
    upward = upward_imports(SRC)
    out: dict[str, object] = {
        "readme_lines": len((ROOT / "README.md").read_text().splitlines()),
        "step_functions": {step: len(fns) for step, fns in implementations.items()},
        "upward_imports": len(upward),
        "test_fast_s": None,
        "test_all_s": None,
        "step_implementations": implementations,
        "upward_import_list": [f"{i.module}:{i.line} -> {i.target}" for i in upward],
        "import_cycles": import_cycles(SRC),
    }
    if time_tests:
        out["test_fast_s"] = _timed(["make", "test-fast"])
        out["test_all_s"] = _timed(["make", "test"])
    return out


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--profile", choices=("tiny", "quick", "full"), default="full")
    parser.add_argument("--results", type=Path, default=RESULTS)
    args = parser.parse_args(argv)
    figures = measure(time_tests=args.profile == "full")
    args.results.mkdir(parents=True, exist_ok=True)
    out = args.results / f"architecture{suffix_of(args.profile)}.json"
    out.write_text(json.dumps(figures, indent=1) + "\n")
    print(json.dumps({k: figures[k] for k in list(figures)[:5]}))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
