"""The benchmarks' harness: `python -m benchmarks list`, the order the benchmarks depend
on, and every benchmark run on its tiny profile, so that none can silently rot.

The harness runs as the README runs it, `python -m benchmarks` from the repository root,
in a child process: the benchmarks are a package beside src/, not part of camservo.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]
# Modules of benchmarks/ that are not benchmarks: the harness and shared code.
HELPERS = {"__init__", "__main__", "common", "registry", "orientation_rows", "orientation_report"}
HELPERS |= {
    "orientation_profiles",
    "tables",  # prints the README's tables from the results; measures nothing
    "sim_truth",  # the simulator's truth for tests and benchmarks; measures nothing
    "any_robot_heading",  # parts of any_robot
    "heading_calibration",  # a part of heading_trust
    "multi_robot_wander",  # a part of multi_robot
    "multi_robot_models",  # a part of multi_robot
}


def python(*args: str, timeout: float) -> subprocess.CompletedProcess:
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join(filter(None, [str(REPO), env.get("PYTHONPATH")]))
    return subprocess.run(
        [sys.executable, *args], cwd=REPO, env=env, capture_output=True, text=True, timeout=timeout
    )


def listing(*args: str) -> dict:
    out = python("-m", "benchmarks", "list", "--json", *args, timeout=60)
    assert out.returncode == 0, out.stderr
    return json.loads(out.stdout)


def registered() -> list[str]:
    code = "import json, benchmarks.registry as r; print(json.dumps(list(r.BENCHMARKS)))"
    out = python("-c", code, timeout=60)
    assert out.returncode == 0, out.stderr
    return json.loads(out.stdout)


def test_list_names_every_registered_benchmark_each_after_its_dependencies():
    names = registered()
    listed = listing()
    order = [b["name"] for b in listed["benchmarks"]]
    assert order == listed["order"]
    assert sorted(order) == sorted(names) and len(set(order)) == len(order)
    seen: set[str] = set()
    for b in listed["benchmarks"]:
        assert set(b["deps"]) <= seen, f"{b['name']} is listed before {set(b['deps']) - seen}"
        assert b["results"] and b["keys"] and b["description"]
        seen.add(b["name"])
    assert order.index("detector") < order.index("orientation") < order.index("trials")
    text = python("-m", "benchmarks", "list", timeout=60)
    assert text.returncode == 0, text.stderr
    for name in names:
        assert f"\n{name}: " in f"\n{text.stdout}"


def test_every_benchmark_script_is_registered():
    scripts = {p.stem for p in (REPO / "benchmarks").glob("*.py")} - HELPERS
    assert scripts == set(registered())


def test_run_says_what_it_would_run_first(tmp_path):
    out = python(
        "-m", "benchmarks", "run", "trials", "--profile", "tiny", "--dry-run",
        "--work", str(tmp_path / "work"), "--results", str(tmp_path / "results"),
        timeout=120,
    )  # fmt: skip
    assert out.returncode == 0, out.stderr
    would = [line.split()[2] for line in out.stdout.splitlines() if line.startswith("would run")]
    assert would == ["detector", "orientation", "trials"]


@pytest.mark.slow
def test_run_skips_a_benchmark_whose_results_exist_unless_forced(tmp_path):
    """In a process of its own, as `run` runs each benchmark unless told --in-process."""
    where = ["--profile", "tiny", "--work", str(tmp_path / "w"), "--results", str(tmp_path / "r")]
    result = tmp_path / "r" / "sim_render_tiny.json"
    first = python("-m", "benchmarks", "run", "sim_render", *where, timeout=300)
    assert first.returncode == 0, first.stderr
    written = result.stat().st_mtime_ns
    again = python("-m", "benchmarks", "run", "sim_render", *where, timeout=300)
    assert again.returncode == 0 and "results exist, skipped" in again.stdout
    assert result.stat().st_mtime_ns == written
    forced = python("-m", "benchmarks", "run", "sim_render", *where, "--force", timeout=300)
    assert forced.returncode == 0, forced.stderr
    assert result.stat().st_mtime_ns != written
    assert set(json.loads(result.read_text())) == {"machine", "rooms"}


@pytest.fixture(scope="module")
def tiny_run(tmp_path_factory) -> tuple[dict, dict]:
    """Every benchmark on the tiny profile, in one process: (listing, timings)."""
    root = tmp_path_factory.mktemp("bench-tiny")
    where = ["--profile", "tiny", "--work", str(root / "work"), "--results", str(root / "results")]
    timings = root / "timings.json"
    out = python(
        "-m", "benchmarks", "run", "all", *where, "--in-process", "--timings", str(timings),
        timeout=900,
    )  # fmt: skip
    print(out.stdout[-4000:], out.stderr[-4000:], sep="\n")
    assert timings.is_file(), out.stderr[-4000:]
    return listing(*where), json.loads(timings.read_text())


@pytest.mark.slow
@pytest.mark.parametrize("name", registered())
def test_tiny_profile_writes_the_results_files(tiny_run, name):
    listed, timings = tiny_run
    b = next(b for b in listed["benchmarks"] if b["name"] == name)
    assert name not in timings["failed"], f"{name} failed: see the harness's output above"
    for path in b["results"]:
        assert (REPO / path).is_file(), f"{name} did not write {path}"
    data = json.loads((REPO / b["results"][0]).read_text())
    assert set(b["keys"]) <= set(data), f"{name}'s results lack {set(b['keys']) - set(data)}"
