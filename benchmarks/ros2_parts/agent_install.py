"""What `pip install "camservo[agent]"` puts on the robot's own computer, measured here.

Makes a fresh venv, installs this tree's camservo with its agent extra (not editable, from
a clean copy of the tree, so no stale build/ of the shared tree leaks in), and prints one
JSON object:

- venv_mb: the venv's size, the sum of its files' sizes (symlinks not followed), in MB.
- install_s: wall time of the pip install (PyPI, or pip's cache).
- dists_mb: each installed distribution's size (the files its RECORD lists), largest first.
- rosbags_mb: rosbags with the dependencies only it brings (apsw, lz4, ...).
- importable: for each laptop-side module (torch, cv2, pybullet, ...), whether that venv
  finds it; heavy_absent is true when it finds none of them.
- agent_imports: the modules `camservo robot-agent` runs on, "ok" or the ImportError.
- commands: `camservo --version` and `camservo robot-agent --help` run with that venv's
  camservo: exit code, first line of stdout and last line of stderr (an ImportError from
  an eager import shows there).

    .venv/bin/python -m benchmarks.ros2_parts.agent_install   # a venv in a temporary folder
    .venv/bin/python -m benchmarks.ros2_parts.agent_install --dest /tmp/agentvenv --keep

Needs a package registry (or pip's cache) and takes a minute or two; it is not run by
the test suite.
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
HEAVY_MODULES = (
    "torch",
    "torchvision",
    "ultralytics",
    "onnxruntime",
    "cv2",
    "pybullet",
    "matplotlib",
    "fastapi",
    "uvicorn",
)
# What `camservo robot-agent` imports when it runs (its --help imports less).
AGENT_MODULES = (
    "camservo.agent.agent",
    "camservo.agent.drivers",
    "camservo.io.zenoh_link",
    "camservo.io.ros2",
)
COMMANDS = {"version": ["--version"], "robot_agent_help": ["robot-agent", "--help"]}
# Run with the venv's python: each distribution's size from its RECORD, and what it requires.
_DISTS_SCRIPT = """
import json, os, re
from importlib.metadata import distributions
out = {}
for d in distributions():
    size = 0
    for f in d.files or []:
        p = f.locate()
        if os.path.isfile(p) and not os.path.islink(p):
            size += os.path.getsize(p)
    reqs = [re.split(r"[ ;<>=!~\\[(]", r, maxsplit=1)[0] for r in d.requires or []
            if "extra ==" not in r]
    out[d.metadata["Name"]] = {"bytes": size, "requires": reqs}
print(json.dumps(out))
"""
_IMPORT_SCRIPT = """
import importlib, json, sys
out = {}
for m in sys.argv[1:]:
    try:
        importlib.import_module(m)
        out[m] = "ok"
    except ImportError as err:
        out[m] = f"{type(err).__name__}: {err}"
print(json.dumps(out))
"""
_FIND_SCRIPT = """
import importlib.util, json, sys
print(json.dumps({m: importlib.util.find_spec(m) is not None for m in sys.argv[1:]}))
"""


def tree_bytes(path: Path) -> int:
    """The sum of the sizes of the files under path, symlinks counted as links (du-style)."""
    total = 0
    for dirpath, _dirs, files in os.walk(path):
        for name in files:
            total += os.lstat(os.path.join(dirpath, name)).st_size
    return total


def _norm(name: str) -> str:
    return name.lower().replace("_", "-").replace(".", "-")


def only_brought_by(dists: dict[str, dict], root: str) -> set[str]:
    """root and the distributions that would go with it: those no other path reaches."""
    requires = {_norm(n): {_norm(r) for r in d["requires"]} for n, d in dists.items()}
    required = {r for reqs in requires.values() for r in reqs}
    tops = set(requires) - required
    seen, todo = set(), list(tops - {_norm(root)})
    while todo:  # everything reached from the top-level distributions without passing root
        name = todo.pop()
        if name not in seen and name != _norm(root):
            seen.add(name)
            todo.extend(requires.get(name, ()))
    return set(requires) - seen - tops | {_norm(root)}


def _copy_tree(dest: Path) -> Path:
    """The files a build reads (pyproject, README, LICENSE, src/), without build leftovers."""
    for name in ("pyproject.toml", "README.md", "LICENSE"):
        shutil.copy2(ROOT / name, dest / name)
    ignore = shutil.ignore_patterns("__pycache__", "*.egg-info", "*.pyc")
    shutil.copytree(ROOT / "src", dest / "src", ignore=ignore)
    return dest


def _run(argv: list[str], timeout_s: float) -> dict:
    done = subprocess.run(argv, capture_output=True, text=True, timeout=timeout_s, check=False)
    out, err = done.stdout.strip().splitlines(), done.stderr.strip().splitlines()
    return {
        "rc": done.returncode,
        "stdout_first": out[0] if out else "",
        "stderr_last": err[-1] if err else "",
    }


def agent_venv(dest: Path, python: str = sys.executable, timeout_s: float = 900.0) -> dict:
    """A fresh venv at dest with camservo[agent] installed; what it holds, and what runs."""
    if dest.exists():
        raise SystemExit(f"agent_install: {dest} exists; give a new folder for the venv")
    subprocess.run([python, "-m", "venv", str(dest)], check=True, timeout=timeout_s)
    bin_dir = dest / "bin"
    with tempfile.TemporaryDirectory(prefix="camservo-src-") as src:
        tree = _copy_tree(Path(src))
        t0 = time.monotonic()
        pip = [str(bin_dir / "pip"), "install", "--quiet", f"{tree}[agent]"]
        subprocess.run(pip, check=True, timeout=timeout_s)
        install_s = time.monotonic() - t0
    py = str(bin_dir / "python")
    dists = json.loads(subprocess.check_output([py, "-c", _DISTS_SCRIPT], text=True))
    found = subprocess.check_output([py, "-c", _FIND_SCRIPT, *HEAVY_MODULES], text=True)
    importable = json.loads(found)
    imports = json.loads(
        subprocess.check_output([py, "-c", _IMPORT_SCRIPT, *AGENT_MODULES], text=True)
    )
    rosbags = only_brought_by(dists, "rosbags")
    camservo = str(bin_dir / "camservo")
    return {
        "python": subprocess.check_output(
            [py, "-c", "import sys; print(sys.version.split()[0])"], text=True
        ).strip(),
        "venv_mb": round(tree_bytes(dest) / 1e6, 1),
        "install_s": round(install_s, 1),
        "dists_mb": {
            name: round(d["bytes"] / 1e6, 2)
            for name, d in sorted(dists.items(), key=lambda kv: -kv[1]["bytes"])
        },
        "rosbags_mb": round(
            sum(d["bytes"] for n, d in dists.items() if _norm(n) in rosbags) / 1e6, 2
        ),
        "rosbags_brings": sorted(rosbags - {"rosbags"}),
        "importable": importable,
        "heavy_absent": not any(importable.values()),
        "agent_imports": imports,
        "commands": {k: _run([camservo, *argv], 120.0) for k, argv in COMMANDS.items()},
    }


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument(
        "--dest", type=Path, help="the new venv's folder (default: a temporary one)"
    )
    parser.add_argument("--keep", action="store_true", help="leave the venv there afterwards")
    parser.add_argument("--python", default=sys.executable, help="the interpreter for the venv")
    args = parser.parse_args(argv)
    if args.keep and args.dest is None:
        parser.error("--keep needs --dest (a temporary venv goes with its folder)")
    with tempfile.TemporaryDirectory(prefix="camservo-agent-") as tmp:
        dest = args.dest or Path(tmp) / "venv"
        try:
            report = agent_venv(dest, args.python)
        finally:
            if args.dest is not None and not args.keep and dest.exists():
                shutil.rmtree(dest)
    print(json.dumps(report, indent=2))
    imports_ok = all(v == "ok" for v in report["agent_imports"].values())
    commands_ok = all(c["rc"] == 0 for c in report["commands"].values())
    return 0 if report["heavy_absent"] and imports_ok and commands_ok else 1


if __name__ == "__main__":
    sys.exit(main())
