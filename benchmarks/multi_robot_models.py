"""benchmarks.multi_robot's models part: robots of two models in one picture, told apart
by the detector's class (each model spun in its own deployment, `camservo train detector
--spins-of MODEL=DEPLOYMENT`), each served by its own model's heading network.

- detect: scenes with 2 to 4 robots, the models taking turns (robot1 the deployment's
  own, robot2 the other's, ...), at seeded places at least 1 m apart and headings; the
  deployment's whole-frame detector on each frame. Per model: recall over the robots at
  least half in view (a box at IoU 0.5 or more); precision over all boxes; and of the
  boxes on a robot, the share whose class is that robot's model.
- identify: runs of 3 robots (own, other, own) probed in turn with each robot's model
  given (`camservo.fleet.identify`, `TrackLook` with a heading network per model). Right:
  the robot's track shows its true box a frame later (IoU 0.5 or more).
- crossing: multi_robot's crossings with robot1 of the deployment's model and robot2 of
  the other, each robot given its model (`FleetRobot.model`).
"""

from __future__ import annotations

import numpy as np

from benchmarks.multi_robot import IOU, identified, places


def scene(base, models: list[str], spots, seed: int):
    """The deployment's simulator with robot k of models[k] on spots[k]."""
    from camservo.sim.config import OtherRobotConfig

    (x, y, yaw), *rest = spots
    others = [
        OtherRobotConfig(
            name=f"robot{i + 2}", robot=models[i + 1], start_xy_m=(ox, oy), start_yaw_deg=oyaw
        )
        for i, (ox, oy, oyaw) in enumerate(rest)
    ]
    update = {"seed": seed, "robot": models[0], "start_xy_m": (x, y), "start_yaw_deg": yaw}
    return base.model_copy(update={**update, "others": others})


def turns(classes: tuple[str, ...], n: int) -> list[str]:
    """n robots' models, the detector's first two classes taking turns."""
    return [classes[k % 2] for k in range(n)]


def detect_part(base, detector, prof: dict) -> dict:
    from camservo.sim.devices import open_sim_devices

    classes = detector.class_names
    per_model = {m: {"robots": 0, "found": 0} for m in classes[:2]}
    boxes = on_robot = right_class = 0
    for k in range(prof["scenes"]):
        models = turns(classes, 2 + k % 3)
        spots = places(base.room, len(models), np.random.default_rng(k))
        with open_sim_devices(scene(base, models, spots, k)) as devices:
            model_of = dict(zip(devices.sim.robot_names, models, strict=True))
            for _ in range(prof["frames"]):
                dets = detector.detect(devices.camera.read())
                truths = devices.camera.last_truths_for_evaluation
                for name, t in truths.items():
                    if t.box is not None and t.visible_fraction >= 0.5:
                        counts = per_model[model_of[name]]
                        counts["robots"] += 1
                        counts["found"] += max((d.box.iou(t.box) for d in dets), default=0) >= IOU
                boxes += len(dets)
                for d in dets:
                    ious = {n: d.box.iou(t.box) for n, t in truths.items() if t.box is not None}
                    name = max(ious, key=ious.get, default=None)
                    if name is not None and ious[name] >= IOU:
                        on_robot += 1
                        right_class += classes[d.cls] == model_of[name]
    return {
        "scenes": prof["scenes"],
        "classes": list(classes),
        "per_model": {
            m: {"robots": c["robots"], "recall50": round(c["found"] / max(1, c["robots"]), 4)}
            for m, c in per_model.items()
        },
        "precision50": round(on_robot / max(1, boxes), 4),
        "boxes_on_robots": on_robot,
        "class_right_share": round(right_class / max(1, on_robot), 4),
    }


def identify_run(base, look_of, prof: dict, run: int) -> dict:
    look = look_of()
    models = turns(look.detector.class_names, prof["robots"])
    spots = places(base.room, len(models), np.random.default_rng(100 + run))
    return {"models": models, **identified(scene(base, models, spots, 100 + run), look, models)}


def models_part(deploy_cfg, look_of, prof: dict) -> dict:
    """look_of: a new TrackLook (the deployment's detector, a tracker, a heading network
    per model) for each run."""
    from benchmarks.multi_robot import crossing_run, crossings_summary

    base = deploy_cfg.sim.model_copy(update={"clock": "lockstep"})
    look = look_of()
    if len(look.detector.class_names) < 2:
        raise SystemExit(
            "the models part needs a detector of several robot models: "
            "camservo train detector -d DEPLOYMENT --spins-of MODEL=OTHER_DEPLOYMENT"
        )
    runs = [identify_run(base, look_of, prof, run) for run in range(prof["runs"])]
    robots = sum(len(r["models"]) for r in runs)
    pair = tuple(turns(look.detector.class_names, 2))
    crossings = []
    for run in range(prof["model_crossings"]):
        run_look = look_of()  # its detector reads the paths too
        crossings.append(
            crossing_run(deploy_cfg, run_look.detector, None, prof, run, pair, run_look)
        )
        print(f"crossing of {pair} {run}: {crossings[-1]}", flush=True)
    return {
        "crossing": {"models": list(pair), **crossings_summary(crossings)},
        "detect": detect_part(base, look.detector, prof),
        "identify": {
            "runs": len(runs),
            "robots": robots,
            **{k: sum(r[k] for r in runs) for k in ("right", "wrong", "unidentified")},
            "identify_s_per_robot": [round(r["sim_s"] / r["robots"], 2) for r in runs],
            "per_run": runs,
        },
    }
