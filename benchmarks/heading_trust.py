"""A heading you can trust (issue 26): a person walks in front of the robot in each trial.

Each part is 8 runs of the trials' U (benchmarks/trials.py, compensated) with the flip
gate (`follow.flip_gate`, the default) and again without it. `trials`: the U as it is,
in `--room` (office_1 by default). `far_field`: the workshop's U at its full depth (10 m
from the camera at its far side; the trials' is half as deep). `passers_by`: office_1's
U, each run with a scripted person (`camservo.sim.passer_by`)
who steps between the camera and the robot once, at a seeded time 5 to 25 s after the
robot is put down, stands 2 s in the line of sight facing the camera, and walks on.
The detector and the heading network are a deployment's: orientation's office_1
default model, or `--deployment DIR` (a `camservo demo` folder, for instance). Per
run: whether it completed, the maximum cross-track error, the flips acted on (a
heading handed to the controller more than 90 degrees from the truth), how long more
than half of the robot was hidden, and what the loop did then (headings acted on,
confident flips, stops). `calibration` (benchmarks/heading_calibration.py): coverage,
confident flips and the calibration error of the heading's confidence on `--room`'s
test minutes of the same deployment's wander.

    .venv/bin/python -m benchmarks.heading_trust --deployment runs/demo-X
    .venv/bin/python -m benchmarks.heading_trust --room workshop --parts trials far_field \
        --deployment runs/demo-workshop   # a `camservo demo --room workshop` folder
    .venv/bin/python -m benchmarks.heading_trust --profile tiny

Writes benchmarks/results/heading_trust.json and, per part, heading_trust_PART.png and
heading_trust_PART_without_gate.png (a strip per run: the heading's error against the
truth, the confidence beside it, the span more than half hidden shaded). Runs are
cached in the work folder.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np

from benchmarks.common import add_profile_args, orient_work, results_file, work_root
from benchmarks.heading_calibration import calibration, plot_reliability
from benchmarks.heading_calibration import figures as headings_figures
from benchmarks.trials import (
    MODEL_RUN,
    assemble_trial_deployment,
    load_runs,
    run_trials,
    stats,
)
from camservo.control.config import SafetyConfig
from camservo.sim.trials import FLIP_RAD

# The trials' compensated mode with the flip gate (the default) and without it.
MODES = ("compensated", "compensated_without_gate")
# far_field: the workshop's full-depth U; calibration: --room's test minutes
PARTS = ("passers_by", "trials", "far_field", "calibration")
PASSERS_BY_ROOM, FAR_FIELD_ROOM = "office_1", "workshop"
CALIBRATION_KEYS = ("error_rad", "confidence", "visible_fraction")
HIDDEN = 0.5  # less than this share of the robot's silhouette in view: more than half hidden
PROFILES = {
    "full": {"runs": 8, "fps": 10.0, "max_run_s": 300.0, "at_s": (5, 25)},
    "tiny": {"runs": 1, "fps": 5.0, "max_run_s": 8.0, "at_s": (1, 2)},
}
PROFILES["quick"] = PROFILES["full"] | {"runs": 2}


def passer_of_run(at_s: tuple[float, float]):
    """Run i's person: stepping in at a time seeded by i."""
    from camservo.sim.config import PasserByConfig

    def passer(i: int) -> dict:
        at = float(np.random.default_rng(1000 + i).uniform(*at_s))
        return {"passer_by": PasserByConfig(at_s=at)}

    return passer


def hidden_figures(run: dict, fps: float) -> dict:
    """What the loop did while more than half of the robot was hidden."""
    hidden_s = float(np.count_nonzero(run["visible_fraction"] < HIDDEN)) / fps
    seen_hidden = run["heading_visible_fraction"] < HIDDEN
    acted = run["heading_acted"].astype(bool)
    flipped = run["heading_error_rad"] > FLIP_RAD
    return {
        "hidden_s": round(hidden_s, 2),
        "poses_while_hidden": int(np.count_nonzero(seen_hidden)),
        "acted_while_hidden": int(np.count_nonzero(seen_hidden & acted)),
        "flips_seen_while_hidden": int(np.count_nonzero(seen_hidden & flipped)),
    }


def summarise(runs: list[dict], fps: float) -> dict:
    per_run = []
    for r in runs:
        per_run.append(
            {
                "completed": bool(r["completed"]),
                "max_xte_m": round(float(r["xte_m"].max()), 4),
                "flips_acted": int(r["flips_acted"]),
                "fault": None if str(r["fault"]) == "None" else str(r["fault"]),
                "stops": json.loads(str(r["stops"])),
                **hidden_figures(r, fps),
            }
        )
    st = stats(runs)
    every = {k: np.concatenate([r[f"heading_{k}"] for r in runs]) for k in CALIBRATION_KEYS}
    on_the_u = headings_figures(
        np.degrees(every["error_rad"]),
        every["confidence"],
        every["visible_fraction"],
        SafetyConfig().min_heading_confidence,
    )
    return {
        "runs": st["runs"],
        "completed": st["completed"],
        "max_xte_m": round(st["max_xte_m"], 4),
        "flips_acted": st["flips_acted"],
        # Every fresh heading of the runs, as the controller got it, against the truth.
        "headings": {k: v for k, v in on_the_u.items() if k != "reliability"},
        "per_run": per_run,
    }


def plot_strips(runs: list[dict], out_png: Path) -> Path:
    from camservo.plotting import pyplot, save_figure

    plt = pyplot()
    fig, axes = plt.subplots(len(runs), 1, figsize=(10, 1.9 * len(runs)), squeeze=False)
    for i, (ax, r) in enumerate(zip(axes[:, 0], runs, strict=True)):
        t0 = r["t_s"][0]
        hidden = r["visible_fraction"] < HIDDEN
        for t in r["t_s"][hidden]:
            ax.axvspan(t - t0 - 0.05, t - t0 + 0.05, color="0.85", lw=0)
        t = r["heading_t_s"] - t0
        err = np.degrees(r["heading_error_rad"])
        acted = r["heading_acted"].astype(bool)
        ax.plot(t[acted], err[acted], ".", ms=3, color="tab:blue", label="acted on")
        ax.plot(t[~acted], err[~acted], ".", ms=3, color="tab:orange", label="not acted on")
        ax.axhline(90, color="tab:red", lw=0.8, ls="--")
        ax.set(ylim=(0, 180), ylabel="error (deg)")
        conf = ax.twinx()
        conf.plot(t, r["heading_confidence"], color="0.4", lw=0.8)
        conf.set(ylim=(0, 1.05), ylabel="confidence")
        ax.set_title(f"run {i + 1}: {int(r['flips_acted'])} flips acted on", fontsize=9)
        if i == 0:
            ax.legend(fontsize=7, loc="upper right")
    axes[-1, 0].set_xlabel("time (s); grey: more than half of the robot hidden")
    return save_figure(fig, out_png, dpi=80)


def source_deployment(args: argparse.Namespace, room: str) -> tuple[Path, Path]:
    """(deployment, heading model folder) the trials take their networks from."""
    if args.deployment is not None:
        return args.deployment, args.deployment / "orient" / "model"
    source = args.orient_work / room
    return source, source / "orient" / MODEL_RUN


def run_part(args, prof: dict, part: str, room: str) -> dict:
    """One part's runs, with the flip gate (the default) and without, and their figures."""
    source, model = source_deployment(args, room)
    target = args.work / f"{room}_{part}"
    deploy = assemble_trial_deployment(source, model, target, prof["fps"])
    sim_of_run = passer_of_run(prof["at_s"]) if part == "passers_by" else None
    depth = 1.0 if part == "far_field" else None  # the full depth, else the trials' U
    run_trials(deploy, room, MODES, prof["runs"], prof["max_run_s"], sim_of_run, depth)
    figures = {}
    for mode in MODES:
        runs = load_runs(args.work, target.name, mode, prof["runs"])
        figures[mode] = summarise(runs, prof["fps"])
        suffix = "" if mode == MODES[0] else "_without_gate"
        name = part if room == PASSERS_BY_ROOM else f"{part}_{room}"
        plot_strips(runs, results_file(args, f"heading_trust_{name}{suffix}", ".png"))
    return {
        "room": room,
        "deployment": str(source),
        **figures[MODES[0]],
        "without_gate": figures[MODES[1]],
    }


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    add_profile_args(parser)
    parser.add_argument("--deployment", type=Path, help="its detector and heading network")
    parser.add_argument("--orient-work", type=Path, help="default: runs/bench_orient/PROFILE")
    parser.add_argument("--work", type=Path, help="default: runs/bench_heading_trust")
    parser.add_argument(
        "--parts", nargs="+", choices=PARTS, default=[p for p in PARTS if p != "far_field"]
    )
    parser.add_argument(
        "--room",
        default=PASSERS_BY_ROOM,
        help="the trials' room (its deployment: --deployment); passers_by is in office_1 "
        "and far_field in the workshop",
    )
    parser.add_argument("--runs", type=int, help="runs per part and mode (default: the profile's)")
    args = parser.parse_args(argv)
    prof = PROFILES[args.profile] | ({"runs": args.runs} if args.runs else {})
    args.orient_work = args.orient_work or orient_work(args.profile)
    args.work = args.work or work_root(args.profile) / "bench_heading_trust"
    out = results_file(args, "heading_trust")
    results = json.loads(out.read_text()) if out.exists() else {}
    if "passers_by" in args.parts:
        results["passers_by"] = run_part(args, prof, "passers_by", PASSERS_BY_ROOM)
    if "trials" in args.parts:
        results.setdefault("trials", {})[args.room] = run_part(args, prof, "trials", args.room)
    if "far_field" in args.parts:
        results["far_field"] = run_part(args, prof, "far_field", FAR_FIELD_ROOM)
    if "calibration" in args.parts:
        source, model = source_deployment(args, args.room)
        results.setdefault("rooms", {})[args.room] = {
            "deployment": str(source),
            **calibration(source, model),
        }
        plot_reliability(results["rooms"], results_file(args, "heading_trust_reliability", ".png"))
    results["command"] = "python -m benchmarks.heading_trust"
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps(results, indent=2) + "\n")
    print(json.dumps(results, indent=1))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
