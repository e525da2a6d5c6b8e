"""The benchmarks' one entry point: list them, or run some with what they depend on.

    .venv/bin/python -m benchmarks list
    .venv/bin/python -m benchmarks run trials --profile quick     # detector, orientation first
    .venv/bin/python -m benchmarks run all --profile tiny         # a smoke run of every one
    .venv/bin/python -m benchmarks run sim_render --force         # again, over its results

`run` runs only what is missing: a benchmark named whose results files exist is skipped
(unless --force), and a dependency runs only when its work folder lacks what the
benchmarks after it read. Each runs in a process of its own, as
`python -m benchmarks.NAME --profile P --results DIR ...` (its flags: `--help`), so that
none inherits another's threads or memory; --in-process runs them all in this one, which
saves their start-up (the smoke test does, on the tiny profile).
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import time
import traceback
from pathlib import Path

from benchmarks.common import PROFILE_NAMES, RESULTS, TINY_ROOT, work_root
from benchmarks.registry import BENCHMARKS, Benchmark, Context, order


def context(args: argparse.Namespace) -> Context:
    results = args.results
    if results is None:
        results = TINY_ROOT / "results" if args.profile == "tiny" else RESULTS
    return Context(args.profile, args.work or work_root(args.profile), results)


def shown(path: Path) -> str:
    """The path from the current folder where it lies below it, else as it is."""
    try:
        return str(path.resolve().relative_to(Path.cwd().resolve()))
    except ValueError:
        return str(path)


def describe(b: Benchmark, ctx: Context) -> dict:
    paths = b.results_paths(ctx.results, ctx.profile)
    return {
        "name": b.name,
        "description": b.description,
        "results": [shown(p) for p in paths],
        "keys": list(b.keys),
        "deps": list(b.deps),
        "reads": b.reads,
        "results_exist": all(p.exists() for p in paths),
    }


def list_benchmarks(args: argparse.Namespace) -> int:
    ctx = context(args)
    rows = [describe(BENCHMARKS[name], ctx) for name in order()]
    if args.json:
        print(json.dumps({"profile": ctx.profile, "order": order(), "benchmarks": rows}))
        return 0
    for row in rows:
        mark = "results exist" if row["results_exist"] else "no results yet"
        deps = ", ".join(row["deps"]) or "-"
        print(f"{row['name']}: {row['description']}")
        print(f"    results: {', '.join(row['results'])} ({mark})")
        print(f"    depends on: {deps}; reads {row['reads']}")
    return 0


def plan(names: list[str], ctx: Context, force: bool) -> list[tuple[str, str]]:
    """(benchmark, why it runs) in the order they run; the others are said to be skipped."""
    steps = order(names)
    runs: dict[str, str] = {}
    for name in steps:
        b = BENCHMARKS[name]
        if name in names and (
            force or not all(p.exists() for p in b.results_paths(ctx.results, ctx.profile))
        ):
            runs[name] = "forced" if force else "results missing"
    for name in reversed(steps):  # a dependency runs when one that runs needs its missing work
        if name in runs:
            continue
        users = [n for n in runs if name in BENCHMARKS[n].deps]
        missing = BENCHMARKS[name].missing_work(ctx) if users else []
        if missing:
            runs[name] = f"{', '.join(users)} needs {missing[0]}"
        elif name in names:
            print(f"{name}: results exist, skipped (--force runs it again)")
        else:
            print(f"{name}: its work is there, skipped")
    return [(name, runs[name]) for name in steps if name in runs]


def in_child(b: Benchmark, argv: list[str]) -> int:
    """python -m benchmarks.NAME argv, with this package importable wherever it runs."""
    env = dict(os.environ)
    root = str(Path(__file__).resolve().parent.parent)
    env["PYTHONPATH"] = os.pathsep.join(filter(None, [root, env.get("PYTHONPATH")]))
    return subprocess.run([sys.executable, "-m", b.module, *argv], env=env).returncode


def run_one(b: Benchmark, ctx: Context, in_process: bool) -> bool:
    argv = b.argv(ctx)
    print(f"== {b.name}: python -m {b.module} {' '.join(argv)}", flush=True)
    try:
        code = b.main()(argv) if in_process else in_child(b, argv)
    except SystemExit as stop:
        code = stop.code
    except Exception:  # one benchmark's failure must not hide the others' results
        traceback.print_exc()
        code = 1
    if code not in (0, None):
        print(f"{b.name} failed: {code}", file=sys.stderr, flush=True)
        return False
    return True


def run_benchmarks(args: argparse.Namespace) -> int:
    ctx = context(args)
    names = list(BENCHMARKS) if args.names == ["all"] else args.names
    steps = plan(names, ctx, args.force)
    if args.dry_run:
        for name, why in steps:
            print(f"would run {name} ({why})")
        return 0
    seconds: dict[str, float] = {}
    failed: list[str] = []
    for name, why in steps:
        b = BENCHMARKS[name]
        blocked = [d for d in b.deps if d in failed]
        if blocked:
            print(f"{name}: not run, {blocked[0]} failed", file=sys.stderr)
            failed.append(name)
            continue
        print(f"{name}: runs ({why})", flush=True)
        t0 = time.monotonic()
        if not run_one(b, ctx, args.in_process):
            failed.append(name)
        seconds[name] = round(time.monotonic() - t0, 1)
        print(f"{name}: {'failed' if name in failed else 'done'} in {seconds[name]:.1f} s")
    if args.timings is not None:
        args.timings.parent.mkdir(parents=True, exist_ok=True)
        args.timings.write_text(json.dumps({"seconds": seconds, "failed": failed}, indent=1))
    for name, s in seconds.items():
        print(f"{name:20s} {s:7.1f} s{'  FAILED' if name in failed else ''}")
    return 1 if failed else 0


def parser() -> argparse.ArgumentParser:
    top = argparse.ArgumentParser(prog="python -m benchmarks", description=__doc__.splitlines()[0])
    sub = top.add_subparsers(dest="command", required=True)
    for name in ("list", "run"):
        p = sub.add_parser(name)
        p.add_argument("--profile", choices=PROFILE_NAMES, default="full")
        p.add_argument("--work", type=Path, help=f"work root (default runs/, tiny: {TINY_ROOT})")
        p.add_argument(
            "--results",
            type=Path,
            help=f"results folder (default benchmarks/results, tiny: {TINY_ROOT}/results)",
        )
        if name == "list":
            p.add_argument("--json", action="store_true", help="one JSON object")
            continue
        p.add_argument("names", nargs="+", metavar="NAME", help="benchmarks, or all")
        p.add_argument("--force", action="store_true", help="run those named even if done")
        p.add_argument("--dry-run", action="store_true", help="say what would run")
        p.add_argument("--timings", type=Path, help="write each one's seconds here (JSON)")
        p.add_argument(
            "--in-process", action="store_true", help="run them in this process, not one each"
        )
    return top


def main(argv: list[str] | None = None) -> int:
    args = parser().parse_args(argv)
    if args.command == "list":
        return list_benchmarks(args)
    unknown = [n for n in args.names if n not in BENCHMARKS and n != "all"]
    if unknown:
        print(f"no benchmark named {unknown[0]!r}; one of {', '.join(BENCHMARKS)}")
        return 2
    return run_benchmarks(args)


if __name__ == "__main__":
    raise SystemExit(main())
