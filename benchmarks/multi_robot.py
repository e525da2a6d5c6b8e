"""Several robots in one picture (issue 29): the detector on robots of its model, active
identification, crossings and wandering together.

- detect: scenes of the deployment's room with 2 to 4 robots of its model, at seeded
  places (at least 1 m apart) and headings; the deployment's whole-frame detector on 5
  frames of each. Recall over the robots at least half in view (a box at IoU 0.5 or
  more), precision over the detector's boxes.
- identify: runs of 3 robots at seeded places, Ultralytics' ByteTrack on the detector's
  boxes with the deployment's heading network (`camservo.fleet.look.TrackLook`), each
  robot probed in turn (`camservo.fleet.identify`). A robot is identified right when its
  track's box, a frame later, is that robot's true box (IoU 0.5 or more), wrong when it
  is another's.
- crossings: runs of 2 robots on straight taped tracks 3.4 m long that cross in their
  middles at a seeded place and angle (60 to 120 degrees), both put down on their starts
  at once, driven by `camservo.fleet.run.run_fleet` with the deployment's follower and
  safety settings; each path read from the detector's box on the robot put on its
  corners. Per run: whether both reached their last corners, the commands sent to a
  robot while its pose was another robot's box or no robot's (the true box it overlaps
  most), those sent while its pose's box was loose on its own (IoU under 0.5 with its
  true box), and the closest distance between the robots' middles (truth).
- wander: runs of 3 robots wandering in one geofence together for 10 minutes of
  simulated time (benchmarks/multi_robot_wander.py says what is measured).
- models: robots of two models, told apart by the detector's class (a deployment whose
  detector learned both; benchmarks/multi_robot_models.py says what is measured). Not
  run by default.
- identify_s: the time of each round of identification over the robots it probed, in
  every part: at the start and after each ambiguity (a track lost or two boxes touching).

The detector and heading network are a deployment's: orientation's office_1 default
model, or `--deployment DIR` (a `camservo demo` folder, for instance).

    .venv/bin/python -m benchmarks.multi_robot --deployment runs/demo-X
    .venv/bin/python -m benchmarks.multi_robot --profile tiny

Writes benchmarks/results/multi_robot.json; parts run apart (--parts) merge into it.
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

WANDER = {"wander_runs": 1, "wander_robots": 3, "wander_minutes": 10.0}
PROFILES = {
    "full": {"scenes": 12, "frames": 5, "runs": 10, "robots": 3, "crossings": 20, "max_s": 150}
    | WANDER
    | {"model_crossings": 5},
    "quick": {"scenes": 4, "frames": 3, "runs": 3, "robots": 3, "crossings": 3, "max_s": 150}
    | WANDER
    | {"wander_minutes": 2.0, "model_crossings": 2},
    "tiny": {"scenes": 1, "frames": 2, "runs": 1, "robots": 2, "crossings": 1, "max_s": 3}
    | WANDER
    | {"wander_robots": 2, "wander_minutes": 0.05, "model_crossings": 1},
}
PARTS = ("detect", "identify", "crossings", "wander", "models")
# models needs a deployment whose detector learned two robot models (--spins-of)
DEFAULT_PARTS = PARTS[:4]
HALF_TRACK_M = 1.7
MIN_APART_M = 1.0
IOU = 0.5


def places(room: str, n: int, rng: np.random.Generator) -> list[tuple[float, float, float]]:
    """n seeded (x_m, y_m, yaw_deg) in the room's drive area, MIN_APART_M apart."""
    x_lo, y_lo, x_hi, y_hi = _drive_area(room)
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
    from camservo.fleet.look import TrackLook
    from camservo.perception.config import TrackerConfig
    from camservo.perception.robot_tracks import MultiRobotTracker

    spots = places(base.room, prof["robots"], np.random.default_rng(100 + run))
    look = TrackLook(detector, MultiRobotTracker(TrackerConfig(), base.camera.fps), estimator)
    return identified(scene_config(base, spots, 100 + run), look)


def identified(sim_cfg, look, models: list[str] | None = None) -> dict:
    """Every robot of the scene probed in turn (each given its model, where models),
    scored against the truth a frame later."""
    from camservo.fleet.config import IdentifyConfig
    from camservo.fleet.identify import identify
    from camservo.sim.devices import SimRobot, open_sim_devices

    with open_sim_devices(sim_cfg) as devices:
        sim, camera = devices.sim, devices.camera
        links = {name: SimRobot(sim, name) for name in sim.robot_names}
        by_name = dict(zip(sim.robot_names, models, strict=True)) if models else None
        t0_s, wall0 = sim.t_s, time.monotonic()
        found = identify(camera, look, links, IdentifyConfig(), models=by_name)
        identify_s = sim.t_s - t0_s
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
        "sim_s": round(identify_s, 2),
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
        "identify_s_per_robot": [round(r["sim_s"] / r["robots"], 2) for r in runs],
        "per_run": runs,
    }


def crossing_tracks(room: str, rng: np.random.Generator) -> dict[str, list[tuple[float, float]]]:
    """Two straight tracks that cross in their middles, inside the room's drive area."""
    x_lo, y_lo, x_hi, y_hi = _drive_area(room)
    while True:
        cx, cy = float(rng.uniform(x_lo, x_hi)), float(rng.uniform(y_lo, y_hi))
        a = float(rng.uniform(-math.pi, math.pi))
        b = a + math.radians(float(rng.uniform(60.0, 120.0)))
        tracks = {
            name: [
                (cx - HALF_TRACK_M * math.cos(t), cy - HALF_TRACK_M * math.sin(t)),
                (cx + HALF_TRACK_M * math.cos(t), cy + HALF_TRACK_M * math.sin(t)),
            ]
            for name, t in (("robot1", a), ("robot2", b))
        }
        ends = [p for corners in tracks.values() for p in corners]
        if all(x_lo <= x <= x_hi and y_lo <= y <= y_hi for x, y in ends):
            return tracks


def whose_box(box, truths: dict) -> str | None:
    """The robot whose true box the pose's box overlaps most, None where it overlaps none."""
    ious = {n: box.iou(t.box) for n, t in truths.items() if t.box is not None}
    best = max(ious, key=ious.get, default=None)
    return best if best is not None and ious[best] > 0.0 else None


class CrossingWatch:
    """Per loop step: the closest distance between the robots' middles, the commands
    sent to a robot while its pose was another robot's box or no robot's (the box it
    overlaps most, truth), and those sent while its pose's box was loose on its own
    (IoU under 0.5 with its true box: half hidden, for one)."""

    def __init__(self, sim, camera) -> None:
        self.sim, self.camera = sim, camera
        self.closest_m, self.commands = math.inf, 0
        self.wrong_commands = self.loose_commands = 0

    def __call__(self, step) -> None:
        a, b = (self.sim.body(n).state for n in self.sim.robot_names)
        self.closest_m = min(self.closest_m, math.hypot(a.x_m - b.x_m, a.y_m - b.y_m))
        truths = self.camera.last_truths_for_evaluation
        for name, pose in step.poses.items():
            if pose is None or step.commands[name].is_zero:
                continue
            self.commands += 1
            own = truths[name].box
            self.wrong_commands += int(whose_box(pose.box, truths) != name)
            self.loose_commands += int(own is None or pose.box.iou(own) < IOU)


def crossing_run(
    deploy_cfg, detector, estimator, prof: dict, run: int, models=None, look=None
) -> dict:
    """models: (robot1's, robot2's) robot models, each then matched only to boxes of its
    model by look (benchmarks/multi_robot_models.py); None: both the deployment's."""
    from camservo.control.follower import PathFollower
    from camservo.fleet.config import FleetConfig
    from camservo.fleet.look import TrackLook
    from camservo.fleet.run import FleetRobot, run_fleet
    from camservo.fleet.tasks import FollowTask
    from camservo.perception.config import TrackerConfig
    from camservo.perception.robot_tracks import MultiRobotTracker
    from camservo.sim.config import OtherRobotConfig
    from camservo.sim.devices import SimRobot, open_sim_devices
    from camservo.sim.tape import path_from_taped_corners, yaw_towards

    base = deploy_cfg.sim.model_copy(update={"clock": "lockstep"})
    models = models or (base.robot, base.robot)
    base = base.model_copy(update={"robot": models[0]})
    tracks = crossing_tracks(base.room, np.random.default_rng(200 + run))
    x_lo, y_lo, *_ = _drive_area(base.room)
    # robot2 waits in a corner of the drive area while robot1's path is read.
    spare = OtherRobotConfig(name="robot2", robot=models[1], start_xy_m=(x_lo, y_lo))
    sim_cfg = base.model_copy(update={"seed": 200 + run, "others": [spare]})

    def follow(path):
        return PathFollower(path, deploy_cfg.follow, path.robot_size_px)

    with open_sim_devices(sim_cfg) as devices:
        sim, camera = devices.sim, devices.camera
        paths = {
            n: path_from_taped_corners(sim, camera, detector, c, "centre", n)
            for n, c in tracks.items()
        }
        for name, (start, end) in tracks.items():
            sim.place_robot(*start, yaw_towards(start, end), name)
        robots = [
            FleetRobot(n, SimRobot(sim, n), FollowTask(follow(p), deploy_cfg.safety), m)
            for (n, p), m in zip(paths.items(), models, strict=True)
        ]
        tracker = MultiRobotTracker(TrackerConfig(), base.camera.fps)
        look = look or TrackLook(detector, tracker, estimator)
        watch = CrossingWatch(sim, camera)
        size_m = max(2.0 * b.footprint.radius_m for b in sim.bodies)
        wall0 = time.monotonic()
        summary = run_fleet(
            camera, robots, look, FleetConfig(), deploy_cfg.safety, prof["max_s"], watch
        )
    return {
        "completed": summary.completed,
        "fault": summary.fault,
        "wrong_commands": watch.wrong_commands,
        "loose_commands": watch.loose_commands,
        "commands": watch.commands,
        "closest_m": round(watch.closest_m, 3),
        "robot_size_m": round(size_m, 3),
        "identifications": summary.identifications,
        "identify_s_per_robot": [round(s, 2) for s in summary.identify_s_per_robot],
        "sim_s": round(summary.seconds, 1),
        "wall_s": round(time.monotonic() - wall0, 1),
    }


def _drive_area(room: str) -> tuple[float, float, float, float]:
    from camservo.sim.rooms import get_room

    return get_room(room).drive_area


def crossings_part(deploy_cfg, detector, estimator, prof: dict) -> dict:
    runs = []
    for run in range(prof["crossings"]):
        runs.append(crossing_run(deploy_cfg, detector, estimator, prof, run))
        print(f"crossing {run}: {runs[-1]}", flush=True)
    return crossings_summary(runs)


def crossings_summary(runs: list[dict]) -> dict:
    return {
        "robots": 2,
        "crossings": len(runs),  # one per run: the tracks cross once
        "runs": len(runs),
        "completed": sum(r["completed"] for r in runs),
        "wrong_robot_commands": sum(r["wrong_commands"] for r in runs),
        "loose_box_commands": sum(r.get("loose_commands", 0) for r in runs),
        "commands": sum(r["commands"] for r in runs),
        "collisions": sum(r["closest_m"] < r["robot_size_m"] for r in runs),
        "min_separation_m": min(r["closest_m"] for r in runs),
        "per_run": runs,
    }


def identify_distribution(results: dict) -> dict:
    """Each round of identification's time over the robots it probed, in every part."""
    times = list(results.get("identify", {}).get("identify_s_per_robot", []))
    models = results.get("models", {})
    times += models.get("identify", {}).get("identify_s_per_robot", [])
    for part in (results.get("crossing"), results.get("wander3"), models.get("crossing")):
        for run in (part or {}).get("per_run", []):
            times += run["identify_s_per_robot"]
    if not times:
        return {}
    return {
        "rounds": len(times),
        "p50": round(float(np.median(times)), 2),
        "p90": round(float(np.quantile(times, 0.9)), 2),
        "max": round(float(max(times)), 2),
    }


def main(argv: list[str] | None = None) -> int:
    from camservo.deployment import open_deployment
    from camservo.detect.steps import load_whole_frame_detector
    from camservo.perception.config import TrackerConfig
    from camservo.perception.load import load_estimator

    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    add_profile_args(parser)
    parser.add_argument("--deployment", type=Path, help="its detector and heading network")
    parser.add_argument("--orient-work", type=Path, help="default: runs/bench_orient/PROFILE")
    parser.add_argument("--parts", nargs="+", choices=PARTS, default=list(DEFAULT_PARTS))
    args = parser.parse_args(argv)
    prof = PROFILES[args.profile]
    args.orient_work = args.orient_work or orient_work(args.profile)
    source, model = source_deployment(args, "office_1")
    deploy = open_deployment(source)
    deploy_cfg = deploy.load_config()
    base = deploy_cfg.sim.model_copy(update={"clock": "lockstep"})
    detector = load_whole_frame_detector(deploy)
    estimator = load_estimator(model)
    out = results_file(args, "multi_robot")
    parts: dict = {}
    if set(args.parts) & set(DEFAULT_PARTS):  # the deployment of the one-model parts
        parts = {"room": base.room, "robot": base.robot, "deployment": str(source)}
    if "detect" in args.parts:
        parts["detect"] = detect_part(base, detector, prof)
    if "identify" in args.parts:
        parts["identify"] = identify_part(base, detector, estimator, prof)
    if "crossings" in args.parts:
        parts["crossing"] = crossings_part(deploy_cfg, detector, estimator, prof)
    if "wander" in args.parts:
        from benchmarks.multi_robot_wander import wander_part
        from camservo.wander.step import load_rotation

        rotation = load_rotation(deploy)
        parts["wander3"] = wander_part(deploy_cfg, rotation, detector, estimator, prof)
    if "models" in args.parts:
        from benchmarks.multi_robot_models import models_part
        from camservo.fleet.step import deployment_look

        looks = lambda: deployment_look(deploy, base.camera.fps, TrackerConfig())  # noqa: E731
        parts["models"] = {"deployment": str(source), **models_part(deploy_cfg, looks, prof)}
    # Read again just before writing: parts may run in processes of their own.
    results = json.loads(out.read_text()) if out.exists() else {}
    results |= parts
    results["identify_s"] = identify_distribution(results)
    results["command"] = "python -m benchmarks.multi_robot"
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps(results, indent=2) + "\n")
    for part in ("detect", "identify", "crossing", "wander3", "identify_s", "models"):
        if part in results:
            print(part, json.dumps({k: v for k, v in results[part].items() if k != "per_run"}))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
