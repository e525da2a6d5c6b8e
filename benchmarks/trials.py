"""The paper's autonomy trials (Fig. 6): 8 runs per room along taped corners, plain and
with the projective compensation, on the learned detector and orientation model.

Per room, a deployment is assembled from benchmarks/orientation.py's work (its detector
and its default model trained on the full 40 minutes), the simulated operator tapes a
U-shaped track and reads the robot's box on each corner, and the robot follows the
image path 8 times from the first corner (seeded start headings 20 to 40 degrees off).
Cross-track error is measured on the floor against the taped track with ground truth.

    .venv/bin/python -m benchmarks.trials            # office_1 and workshop, 8 runs each
    .venv/bin/python -m benchmarks.trials --modes compensated_with_filter   # the filter on
    .venv/bin/python -m benchmarks.trials --profile tiny   # one short run per mode, a smoke run

Writes benchmarks/results/trials.json and trials_{room}.png. Runs are cached.
"""

from __future__ import annotations

import argparse
import json
import math
import shutil
import time
from concurrent.futures import ProcessPoolExecutor
from multiprocessing import get_context
from pathlib import Path

import numpy as np

from benchmarks.common import (
    add_profile_args,
    copy_spins_and_detector,
    orient_work,
    results_file,
    work_root,
)

# The trial modes as follow-config changes; the first two are the Fig. 6 comparison, the
# third measures the heading filter (run it with --modes compensated_with_filter).
MODES: dict[str, dict] = {
    "plain": {"compensate_projection": False},
    "compensated": {"compensate_projection": True},
    "compensated_with_filter": {"compensate_projection": True, "heading_filter": {"enabled": True}},
    "compensated_without_gate": {"compensate_projection": True, "flip_gate": {"enabled": False}},
}
FIG6_MODES = ("plain", "compensated")
# camservo.sim.trials.HeadingsSeen's arrays, cached per run as heading_NAME
HEADING_FIELDS = ("t_s", "error_rad", "confidence", "acted", "visible_fraction")
# The U's depth as a share of the drive area's (inset) depth. The workshop's full-depth U
# reaches 10 m from the camera, where the heading network, seeing the robot from behind
# at about 20 px, is unsure or confidently flipped: every run gave up there (README).
TRACK_DEPTH = {"office_1": 1.0, "workshop": 0.5}
MODEL_RUN = "full_AvgPool1FC"  # benchmarks/orientation.py's folder of the default model
FULL = {"rooms": ["office_1", "workshop"], "runs": 8, "fps": 10.0, "max_run_s": 300.0}
PROFILES = {
    "full": FULL,
    "quick": FULL | {"rooms": ["office_1"], "runs": 2},  # on orientation's quick profile
    # one run per mode, stopped after 8 simulated seconds, on orientation's tiny models
    "tiny": {"rooms": ["office_1"], "runs": 1, "fps": 5.0, "max_run_s": 8.0},
}


def trial_deployment(room: str, work: Path, orient_work: Path, fps: float):
    source = orient_work / room
    return assemble_trial_deployment(source, source / "orient" / MODEL_RUN, work / room, fps)


def assemble_trial_deployment(source: Path, model: Path, target: Path, fps: float):
    """A deployment at target from source's spins, detector and room, and the heading
    model in model, with the controller and safety as shipped now."""
    from camservo.control.config import FollowerConfig, SafetyConfig
    from camservo.deployment import open_deployment

    if not (model / "orientation.onnx").exists():
        raise SystemExit(f"no trained orientation model in {model}: run its benchmark first")
    deploy = open_deployment(target, create=True)
    if not (deploy.orient_dir / "model" / "orientation.onnx").exists():
        copy_spins_and_detector(source, deploy)
        shutil.copytree(model, deploy.orient_dir / "model", dirs_exist_ok=True)
    cfg = open_deployment(source).load_config()
    sim = cfg.sim.model_copy(update={"camera": cfg.sim.camera.model_copy(update={"fps": fps})})
    # The source's room and camera, but the controller and safety as shipped now: its
    # deployment.yaml holds the defaults of the day it was made.
    fresh = {"sim": sim, "follow": FollowerConfig(), "safety": SafetyConfig()}
    deploy.save_config(cfg.model_copy(update=fresh))
    return deploy


def one_trial(
    deploy,
    cfg,
    perception,
    follow_cfg,
    offset_rad: float,
    seed: int,
    s: float,
    room,
    sim=None,
    track_depth: float | None = None,
):
    """One run of the follow step from the first taped corner, measured on the floor; the
    simulated operator tapes the track and reads the path on the first run. sim: more
    changes to the simulator (a passer-by); track_depth: the U's, else the room's."""
    from camservo.control.step import FollowOptions
    from camservo.sim.trials import run_trial

    options = FollowOptions(follow=follow_cfg, safety=cfg.safety, max_seconds=s, record=False)
    sim_cfg = cfg.sim.model_copy(update={"seed": seed, **(sim or {})})
    depth = TRACK_DEPTH.get(room, 1.0) if track_depth is None else track_depth
    return run_trial(deploy, sim_cfg, options, offset_rad, perception, depth)


def run_room(room: str, args: argparse.Namespace) -> None:
    import torch

    torch.set_num_threads(1)
    deploy = trial_deployment(room, args.work, args.orient_work, args.fps)
    run_trials(deploy, room, args.modes, args.runs, args.max_run_s)


def run_trials(
    deploy, room: str, modes, runs: int, max_run_s: float, sim_of_run=None, track_depth=None
) -> None:
    """runs runs per mode along the room's U, each cached in the deployment's follow/;
    sim_of_run(i): the simulator's changes for run i (none by default); track_depth: the
    U's depth as a share of the drive area's (default: the room's TRACK_DEPTH)."""
    from camservo.perception.load import load_perception

    cfg = deploy.load_config()
    perception = load_perception(deploy, cfg.follow.point)
    for mode in modes:
        follow_cfg = type(cfg.follow).model_validate(cfg.follow.model_dump() | MODES[mode])
        for i in range(runs):
            out = deploy.follow_dir / f"{mode}_{i}.npz"
            if out.exists():
                continue
            rng = np.random.default_rng(i)
            offset = math.radians(rng.choice([-1, 1]) * rng.uniform(20, 40))
            t0 = time.monotonic()
            sim = sim_of_run(i) if sim_of_run is not None else None
            run = one_trial(
                deploy,
                cfg,
                perception,
                follow_cfg,
                offset,
                100 + i,
                max_run_s,
                room,
                sim,
                track_depth,
            )
            if run.summary.interrupted:
                raise SystemExit(f"{room} {mode} run {i} interrupted; not cached")
            h = run.headings
            np.savez(
                out,
                t_s=run.t_s,
                xy_m=run.xy_m,
                xte_m=run.xte_m,
                visible_fraction=run.visible_fraction,
                completed=run.summary.completed,
                end_error_m=run.end_error_m,
                fault=str(run.summary.fault),
                wall_s=time.monotonic() - t0,
                stops=json.dumps(run.summary.stops),
                flips_acted=h.flips_acted,
                **{f"heading_{k}": getattr(h, k) for k in HEADING_FIELDS},
            )
            print(
                deploy.root.name,
                mode,
                i,
                f"completed={run.summary.completed} max_xte={run.xte_m.max():.3f} m "
                f"end={run.end_error_m:.3f} m flips_acted={h.flips_acted} "
                f"fault={run.summary.fault}",
                flush=True,
            )


def load_runs(work: Path, room: str, mode: str, runs: int) -> list[dict]:
    """The cached runs of work/room (a deployment's folder name)."""
    out = []
    for i in range(runs):
        f = work / room / "follow" / f"{mode}_{i}.npz"
        if f.exists():
            with np.load(f) as d:
                out.append({k: d[k] for k in d.files})
    return out


def stats(runs: list[dict]) -> dict:
    xte = np.concatenate([r["xte_m"] for r in runs]) if runs else np.zeros(0)
    # Runs cached before the flips were counted have none: then the figure is unknown.
    flips = [int(r["flips_acted"]) for r in runs if "flips_acted" in r]
    return {
        "runs": len(runs),
        "flips_acted": sum(flips) if runs and len(flips) == len(runs) else None,
        "completed": int(sum(bool(r["completed"]) for r in runs)),
        "max_xte_m": float(xte.max()) if xte.size else math.nan,
        "mean_xte_m": float(xte.mean()) if xte.size else math.nan,
        "p95_xte_m": float(np.percentile(xte, 95)) if xte.size else math.nan,
    }


def plot_room(room: str, corners_m: list, by_mode: dict[str, list[dict]], out: Path) -> Path:
    from camservo.sim.plots import plot_runs

    rows = {
        f"{room}, {mode}: {len(runs)} runs": [(r["t_s"], r["xy_m"], r["xte_m"]) for r in runs]
        for mode, runs in by_mode.items()
    }
    return plot_runs(corners_m, rows, out)


def parse_args(argv: list[str] | None) -> argparse.Namespace:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    add_profile_args(parser)
    parser.add_argument("--rooms", nargs="+", help="default: the profile's")
    parser.add_argument("--runs", type=int, help="runs per room and mode (default: the profile's)")
    parser.add_argument("--modes", nargs="+", choices=list(MODES), default=list(FIG6_MODES))
    parser.add_argument("--fps", type=float, help="camera rate in the trials (full: 10)")
    parser.add_argument("--jobs", type=int, default=2)
    parser.add_argument(
        "--report-only", action="store_true", help="only tabulate and plot the cached runs"
    )
    parser.add_argument("--work", type=Path, help="default: runs/bench_trials")
    parser.add_argument("--orient-work", type=Path, help="default: runs/bench_orient/PROFILE")
    args = parser.parse_args(argv)
    prof = PROFILES[args.profile]
    args.rooms = args.rooms or prof["rooms"]
    args.runs = args.runs or prof["runs"]
    args.fps = args.fps or prof["fps"]
    args.max_run_s = prof["max_run_s"]
    args.work = args.work or work_root(args.profile) / "bench_trials"
    args.orient_work = args.orient_work or orient_work(args.profile)
    return args


def main(argv: list[str] | None = None) -> int:
    args = parse_args(argv)
    if not args.report_only:
        with ProcessPoolExecutor(max_workers=args.jobs, mp_context=get_context("spawn")) as pool:
            for f in [pool.submit(run_room, room, args) for room in args.rooms]:
                f.result()
    result_path = results_file(args, "trials")
    result = json.loads(result_path.read_text()) if result_path.exists() else {}
    result.setdefault("rooms", {})
    for room in args.rooms:
        corners = json.loads((args.work / room / "follow" / "taped_corners_m.json").read_text())
        by_mode = {m: load_runs(args.work, room, m, args.runs) for m in MODES}
        result["rooms"][room] = {m: stats(r) for m, r in by_mode.items() if r}
        result["rooms"][room]["track_corners_m"] = corners["corners_m"]
        result["rooms"][room]["track_depth"] = TRACK_DEPTH.get(room, 1.0)
        png = results_file(args, f"trials_{room}", ".png")
        plot_room(room, corners["corners_m"], {m: by_mode[m] for m in FIG6_MODES}, png)
    # The committed example of `make demo` (camservo demo, default profile, fresh clone).
    demo = Path(__file__).parent.parent / "docs" / "demo_example" / "summary.json"
    result["demo_wall_s"] = json.loads(demo.read_text())["total_s"] if demo.exists() else None
    result["command"] = f"python -m benchmarks.trials --profile {args.profile}"
    result_path.write_text(json.dumps(result, indent=2) + "\n")
    print(json.dumps(result, indent=1))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
