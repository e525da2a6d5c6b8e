"""What every benchmark shares: its profiles, where its results go and where it works.

Profiles: `full` is the measurement the committed results come from; `quick` a shorter
one where the script has one (else the same as full); `tiny` a smoke run of a few
frames and one epoch that exercises every code path and writes its results files, for
tests. Results go to benchmarks/results/ (full) or there with a `_quick` suffix; the tiny
profile never writes there: its results and work go under runs/bench-tiny/.
"""

from __future__ import annotations

import argparse
import json
import shutil
from collections.abc import Callable
from pathlib import Path

from camservo.detect.config import SMOKE_DETECTOR

RESULTS = Path(__file__).parent / "results"
WORK = Path("runs")
TINY_ROOT = Path("runs/bench-tiny")
PROFILE_NAMES = ("tiny", "quick", "full")
# The rooms of benchmarks/orientation.py's profiles: those of its wanders that the other
# benchmarks read (the detector is trained for them first, with the turtlebot2).
ORIENT_ROOMS = {
    "full": ["office_1", "workshop", "meeting_room", "empty_room", "office_2"],
    "quick": ["office_1", "empty_room"],
    "tiny": ["office_1"],
}
# The tiny profile's camera and detector, trained by detector.py and used by orientation.py.
TINY_CAMERA = {"width_px": 320, "height_px": 240, "fps": 10}
TINY_DETECTOR = SMOKE_DETECTOR


def suffix_of(profile: str) -> str:
    """The results files' suffix: none for full, `_quick`, `_tiny`."""
    return "" if profile == "full" else f"_{profile}"


def work_root(profile: str) -> Path:
    """Where the benchmarks keep their work folders (recordings, models) by default."""
    return TINY_ROOT if profile == "tiny" else WORK


def orient_work(profile: str) -> Path:
    """benchmarks/orientation.py's deployments (one folder per room) for the profile."""
    return work_root(profile) / "bench_orient" / profile


def orient_rooms(args: argparse.Namespace, rooms: list[str]) -> list[Path]:
    """The rooms' deployments in --orient-work, by default orientation's for the profile."""
    root = getattr(args, "orient_work", None) or orient_work(args.profile)
    return [root / room for room in rooms]


def wander_analysis_args(description: str, argv: list[str] | None) -> argparse.Namespace:
    """The arguments of a script that reads orientation's wanders: the deployments (the
    profile's rooms by default), --orient-work and --out besides --profile and --results."""
    parser = argparse.ArgumentParser(description=description)
    add_profile_args(parser)
    parser.add_argument("deployments", type=Path, nargs="*", help="default: the profile's rooms")
    parser.add_argument("--orient-work", type=Path, help="default: runs/bench_orient/PROFILE")
    parser.add_argument("--out", type=Path, help="the results file (default from --results)")
    args = parser.parse_args(argv)
    args.deployments = args.deployments or orient_rooms(args, ORIENT_ROOMS[args.profile])
    return args


def add_profile_args(parser: argparse.ArgumentParser, default: str = "full") -> None:
    """--profile and --results, as every benchmark takes them."""
    parser.add_argument(
        "--profile",
        choices=PROFILE_NAMES,
        default=default,
        help="tiny: a smoke run of every code path; quick: shorter; full: the committed one",
    )
    parser.add_argument(
        "--results",
        type=Path,
        default=None,
        help="folder for the results files (default benchmarks/results; "
        f"tiny: {TINY_ROOT / 'results'})",
    )


def results_dir(args: argparse.Namespace) -> Path:
    """The results folder the arguments name, made if missing."""
    out = args.results
    if out is None:
        out = TINY_ROOT / "results" if args.profile == "tiny" else RESULTS
    out.mkdir(parents=True, exist_ok=True)
    return out


def results_file(args: argparse.Namespace, stem: str, ext: str = ".json") -> Path:
    """`--out` where the script has it and it is given, else RESULTS/stem[_profile]ext."""
    out = getattr(args, "out", None)
    if out is not None:
        out.parent.mkdir(parents=True, exist_ok=True)
        return out
    return results_dir(args) / f"{stem}{suffix_of(args.profile)}{ext}"


def write_json(path: Path, data: dict, indent: int = 2) -> Path:
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(data, indent=indent) + "\n")
    return path


def read_json(path: Path) -> dict:
    """A results file's contents, or {} when there is none yet."""
    return json.loads(path.read_text()) if path.is_file() else {}


# benchmarks/orientation.py's folder of the shipped default model (DEFAULT_MODEL, full data)
ORIENT_DEFAULT_RUN = "full_AvgPool1FCmirrored"


def score_deployments(
    argv: list[str] | None,
    doc: str,
    stem: str,
    score: Callable[[Path, str], dict],
    report: Callable[[Path, dict], str],
) -> int:
    """The main of a benchmark that scores deployments: the folders given, each with its
    heading network in orient/MODEL (default: model, as `camservo demo` makes it), or else
    orientation's rooms for the profile and its default model. A row per folder in the
    results file (--out, default from --results), printed as it goes."""
    parser = argparse.ArgumentParser(description=doc.splitlines()[0])
    add_profile_args(parser)
    parser.add_argument("folders", nargs="*", type=Path, help="default: orientation's rooms")
    parser.add_argument("--orient-work", type=Path, help="default: runs/bench_orient/PROFILE")
    parser.add_argument("--model", help=f"default: model, or {ORIENT_DEFAULT_RUN} in orientation's")
    parser.add_argument("--out", type=Path, help="the results file (default from --results)")
    args = parser.parse_args(argv)
    model = args.model or ("model" if args.folders else ORIENT_DEFAULT_RUN)
    folders = args.folders or orient_rooms(args, ORIENT_ROOMS[args.profile])
    out = results_file(args, stem)
    rows = read_json(out) or {"deployments": {}}
    for folder in folders:
        row = score(folder, model)
        rows["deployments"][str(folder)] = row
        write_json(out, rows)
        print(report(folder, row), flush=True)
    return 0


def copy_spins_and_detector(source: Path, deploy) -> None:
    """source's spin folder and trained detector into deploy (a DeploymentPaths), without
    the detector's training set and run."""
    shutil.copytree(source / "spin", deploy.root / "spin", dirs_exist_ok=True)
    shutil.copytree(
        source / "detector",
        deploy.detector_dir,
        dirs_exist_ok=True,
        ignore=shutil.ignore_patterns("dataset", "train"),
    )
