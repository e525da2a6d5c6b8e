"""Several robots in one picture (issue 29): the detector on robots of its model, and
active identification.

- detect: scenes of the deployment's room with 2 to 4 robots of its model, at seeded
  places (at least 1 m apart) and headings; the deployment's whole-frame detector on 5
  frames of each. Recall over the robots at least half in view (a box at IoU 0.5 or
  more), precision over the detector's boxes.
- identify: runs of 3 robots at seeded places, Ultralytics' ByteTrack on the detector's
  boxes with the deployment's heading network (`camservo.fleet.look.TrackLook`), each
  robot probed in turn (`camservo.fleet.identify`). A robot is identified right when its
  track's box, a frame later, is that robot's true box (IoU 0.5 or more), wrong when it
  is another's.

The detector and heading network are a deployment's: orientation's office_1 default
model, or `--deployment DIR` (a `camservo demo` folder, for instance).

    .venv/bin/python -m benchmarks.fleet --deployment runs/demo-X
    .venv/bin/python -m benchmarks.fleet --profile tiny

Writes benchmarks/results/fleet.json.
"""

from __future__ import annotations

import argparse
import json
import math
import time
from pathlib import Path

import numpy as np

from benchmarks.common import add_profile_args, orient_work, results_file
from benchmarks.heading_trust import source_deployment

PROFILES = {
    "full": {"scenes": 12, "frames": 5, "runs": 10, "robots": 3},
    "quick": {"scenes": 4, "frames": 3, "runs": 3, "robots": 3},
    "tiny": {"scenes": 1, "frames": 2, "runs": 1, "robots": 2},
}
MIN_APART_M = 1.0
IOU = 0.5


def places(room: str, n: int, rng: np.random.Generator) -> list[tuple[float, float, float]]:
    """n seeded (x_m, y_m, yaw_deg) in the room's drive area, MIN_APART_M apart."""
    from camservo.sim.rooms import get_room

    x_lo, y_lo, x_hi, y_hi = get_room(room).drive_area
    out: list[tuple[float, float, float]] = []
    while len(out) < n:
        x, y = float(rng.uniform(x_lo, x_hi)), float(rng.uniform(y_lo, y_hi))
        if all(math.hypot(x - px, y - py) >= MIN_APART_M for px, py, _ in out):
            out.append((x, y, float(rng.uniform(-180.0, 180.0))))
    return out


def scene_config(base, spots: list[tuple[float, float, float]], seed: int):
    """The deployment's simulator with a robot of its model on each spot."""
    from camservo.sim.config import OtherRobotConfig

    (x, y, yaw), *rest = spots
    others = [
        OtherRobotConfig(
            name=f"robot{i + 2}", robot=base.robot, start_xy_m=(ox, oy), start_yaw_deg=oyaw
        )
        for i, (ox, oy, oyaw) in enumerate(rest)
    ]
    return base.model_copy(
        update={
            "seed": seed,
            "start_xy_m": (x, y),
            "start_yaw_deg": yaw,
            "others": others,
        }
    )


def detect_part(base, detector, prof: dict) -> dict:
    from camservo.sim.devices import open_sim_devices

    robots = found = boxes = matched = 0
    for scene in range(prof["scenes"]):
        rng = np.random.default_rng(scene)
        spots = places(base.room, 2 + scene % 3, rng)
        with open_sim_devices(scene_config(base, spots, scene)) as devices:
            for _ in range(prof["frames"]):
                frame = devices.camera.read()
                truths = devices.camera.last_truths_for_evaluation
                dets = detector.detect(frame)
                true_boxes = [t.box for t in truths.values() if t.box is not None]
                for t in truths.values():
                    if t.box is not None and t.visible_fraction >= 0.5:
                        robots += 1
                        found += max((d.box.iou(t.box) for d in dets), default=0.0) >= IOU
                boxes += len(dets)
                matched += sum(
                    max((d.box.iou(b) for b in true_boxes), default=0.0) >= IOU for d in dets
                )
    return {
        "scenes": prof["scenes"],
        "robots": robots,
        "recall50": round(found / max(1, robots), 4),
        "precision50": round(matched / max(1, boxes), 4),
    }


def identify_run(base, detector, estimator, prof: dict, run: int) -> dict:
    from camservo.control.config import SafetyConfig
    from camservo.fleet.config import IdentifyConfig
    from camservo.fleet.identify import identify
    from camservo.fleet.look import TrackLook
    from camservo.perception.config import TrackerConfig
    from camservo.perception.robot_tracks import MultiRobotTracker
    from camservo.sim.devices import SimRobot, open_sim_devices

    spots = places(base.room, prof["robots"], np.random.default_rng(100 + run))
    with open_sim_devices(scene_config(base, spots, 100 + run)) as devices:
        sim, camera = devices.sim, devices.camera
        tracker = MultiRobotTracker(TrackerConfig(), base.camera.fps)
        look = TrackLook(detector, tracker, estimator, SafetyConfig().min_heading_confidence)
        links = {name: SimRobot(sim, name) for name in sim.robot_names}
        t0_s, wall0 = sim.t_s, time.monotonic()
        found = identify(camera, look, links, IdentifyConfig())
        seen = look(camera.read())
        truths = camera.last_truths_for_evaluation
    right = wrong = 0
    for name, track_id in found.tracks.items():
        box = seen[track_id].box if track_id in seen else None
        truth = truths[name].box
        right += box is not None and truth is not None and box.iou(truth) >= IOU
        wrong += box is not None and (truth is None or box.iou(truth) < IOU)
    return {
        "robots": len(links),
        "right": int(right),
        "wrong": int(wrong),
        "unidentified": len(found.unidentified),
        "sim_s": round(sim.t_s - t0_s, 2),
        "wall_s": round(time.monotonic() - wall0, 1),
    }


def identify_part(base, detector, estimator, prof: dict) -> dict:
    runs = [identify_run(base, detector, estimator, prof, run) for run in range(prof["runs"])]
    robots = sum(r["robots"] for r in runs)
    return {
        "runs": len(runs),
        "robots": robots,
        **{k: sum(r[k] for r in runs) for k in ("right", "wrong", "unidentified")},
        "sim_s_per_robot": round(sum(r["sim_s"] for r in runs) / max(1, robots), 2),
        "per_run": runs,
    }


def main(argv: list[str] | None = None) -> int:
    from camservo.deployment import open_deployment
    from camservo.detect.steps import load_whole_frame_detector
    from camservo.perception.load import load_estimator

    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    add_profile_args(parser)
    parser.add_argument("--deployment", type=Path, help="its detector and heading network")
    parser.add_argument("--orient-work", type=Path, help="default: runs/bench_orient/PROFILE")
    args = parser.parse_args(argv)
    prof = PROFILES[args.profile]
    args.orient_work = args.orient_work or orient_work(args.profile)
    source, model = source_deployment(args, "office_1")
    deploy = open_deployment(source)
    base = deploy.load_config().sim.model_copy(update={"clock": "lockstep"})
    detector = load_whole_frame_detector(deploy)
    estimator = load_estimator(model)
    results = {
        "room": base.room,
        "robot": base.robot,
        "deployment": str(source),
        "detect": detect_part(base, detector, prof),
        "identify": identify_part(base, detector, estimator, prof),
        "command": "python -m benchmarks.fleet",
    }
    out = results_file(args, "fleet")
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps(results, indent=2) + "\n")
    print(json.dumps({k: v for k, v in results.items() if k != "identify"}, indent=1))
    print(json.dumps({k: v for k, v in results["identify"].items() if k != "per_run"}))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
