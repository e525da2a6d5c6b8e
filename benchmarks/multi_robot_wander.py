"""benchmarks.multi_robot's wander part: robots of the deployment's model wandering in one
geofence together, driven by `camservo.fleet.run.run_fleet` with a `WanderTask` each.

The geofence is the simulated operator's (the drive area's floor corners, shrunk by 5 %,
projected to the picture), so its floor polygon is known to the truth. Per loop step,
from the truth: how far each robot's middle is outside that floor polygon, the distance
between every two robots' middles and between their footprints, and whether the pose
each known robot was given is its own true box (IoU 0.5 or more)."""

from __future__ import annotations

import math
import time

import numpy as np

IOU = 0.5
INSET = 0.05  # the simulated operator's (camservo.sim.operator.drive_area_geofence)
EDGE_M = 0.35  # start places at least this far inside the fence's floor polygon
APART_M = 0.9  # and this far apart


def fence_floor(room: str) -> tuple[float, float, float, float]:
    """The geofence's floor rectangle: x_lo, y_lo, x_hi, y_hi."""
    from camservo.sim.rooms import get_room

    x_lo, y_lo, x_hi, y_hi = get_room(room).drive_area
    dx, dy = INSET * (x_hi - x_lo), INSET * (y_hi - y_lo)
    return x_lo + dx, y_lo + dy, x_hi - dx, y_hi - dy


def outside_m(x: float, y: float, rect: tuple[float, float, float, float]) -> float:
    x_lo, y_lo, x_hi, y_hi = rect
    return math.hypot(max(x_lo - x, 0.0, x - x_hi), max(y_lo - y, 0.0, y - y_hi))


class WanderWatch:
    """Per loop step, from the truth: the fence, the gaps, and each identity."""

    def __init__(self, sim, camera, rect) -> None:
        self.sim, self.camera, self.rect = sim, camera, rect
        self.size_m = max(2.0 * b.footprint.radius_m for b in sim.bodies)
        self.max_outside_m = 0.0
        self.closest_m = self.closest_gap_m = math.inf
        self.collisions, self.in_contact = 0, False
        self.right = self.wrong = self.unknown = 0

    def __call__(self, step) -> None:
        states = [self.sim.body(n).state for n in self.sim.robot_names]
        for s in states:
            self.max_outside_m = max(self.max_outside_m, outside_m(s.x_m, s.y_m, self.rect))
        middles = [
            math.hypot(a.x_m - b.x_m, a.y_m - b.y_m)
            for i, a in enumerate(states)
            for b in states[i + 1 :]
        ]
        self.closest_m = min(self.closest_m, *middles)
        self.closest_gap_m = min(self.closest_gap_m, self.sim.closest_gap_m())
        contact = min(middles) < self.size_m
        self.collisions += int(contact and not self.in_contact)
        self.in_contact = contact
        truths = self.camera.last_truths_for_evaluation
        for name, pose in step.poses.items():
            if step.tracks[name] is None or pose is None:
                self.unknown += 1
                continue
            own = truths[name].box
            right = own is not None and pose.box.iou(own) >= IOU
            self.right += int(right)
            self.wrong += int(not right)


def wander_run(deploy_cfg, rotation, detector, estimator, prof: dict, run: int) -> dict:
    from benchmarks.multi_robot import scene_config
    from camservo.fleet.config import FleetConfig
    from camservo.fleet.look import TrackLook
    from camservo.fleet.run import FleetRobot, run_fleet
    from camservo.fleet.tasks import WanderTask
    from camservo.perception.config import TrackerConfig
    from camservo.perception.robot_tracks import MultiRobotTracker
    from camservo.sim.devices import SimRobot, open_sim_devices
    from camservo.sim.operator import drive_area_geofence
    from camservo.wander.controller import WanderController

    base = deploy_cfg.sim.model_copy(update={"clock": "lockstep"})
    rect = fence_floor(base.room)
    spots = start_places(rect, prof["wander_robots"], np.random.default_rng(300 + run))
    fleet_cfg = FleetConfig()
    duration_s = prof["wander_minutes"] * 60.0
    with open_sim_devices(scene_config(base, spots, 300 + run)) as devices:
        sim, camera = devices.sim, devices.camera
        fence = drive_area_geofence(sim.room, sim.camera, INSET)
        robots = []
        for k, name in enumerate(sim.robot_names):
            cfg = deploy_cfg.wander.model_copy(update={"seed": 300 + 10 * run + k})
            controller = WanderController(fence, rotation, cfg)
            keep = fleet_cfg.separation.keep_sizes
            task = WanderTask(controller, duration_s, deploy_cfg.safety, keep)
            robots.append(FleetRobot(name, SimRobot(sim, name), task))
        look = TrackLook(detector, MultiRobotTracker(TrackerConfig(), base.camera.fps), estimator)
        watch = WanderWatch(sim, camera, rect)
        wall0 = time.monotonic()
        summary = run_fleet(
            camera, robots, look, fleet_cfg, deploy_cfg.safety, duration_s + 120.0, watch
        )
    known = watch.right + watch.wrong
    return {
        "robots": len(robots),
        "completed": summary.completed,
        "fault": summary.fault,
        "minutes": round(summary.seconds / 60.0, 2),
        "max_outside_m": round(watch.max_outside_m, 3),
        "robot_size_m": round(watch.size_m, 3),
        "closest_m": round(watch.closest_m, 3),
        "closest_gap_m": round(watch.closest_gap_m, 3),
        "collisions": watch.collisions,
        "identity_right": watch.right,
        "identity_wrong": watch.wrong,
        "identity_unknown": watch.unknown,
        "identity_correct_share": round(watch.right / max(1, known), 5),
        "known_share": round(known / max(1, known + watch.unknown), 5),
        "identifications": summary.identifications,
        "identify_s_per_robot": [round(s, 2) for s in summary.identify_s_per_robot],
        "avoid_turns": [r.task.avoid_turns for r in robots],
        "wall_s": round(time.monotonic() - wall0, 1),
    }


def start_places(rect, n: int, rng: np.random.Generator) -> list[tuple[float, float, float]]:
    """n seeded (x_m, y_m, yaw_deg) EDGE_M inside the fence's floor, APART_M apart."""
    x_lo, y_lo, x_hi, y_hi = rect
    out: list[tuple[float, float, float]] = []
    for _ in range(10_000):
        x = float(rng.uniform(x_lo + EDGE_M, x_hi - EDGE_M))
        y = float(rng.uniform(y_lo + EDGE_M, y_hi - EDGE_M))
        if all(math.hypot(x - px, y - py) >= APART_M for px, py, _ in out):
            out.append((x, y, float(rng.uniform(-180.0, 180.0))))
        if len(out) == n:
            return out
    raise ValueError(f"{n} robots do not fit {APART_M} m apart in the fence {rect}")


def wander_part(deploy_cfg, rotation, detector, estimator, prof: dict) -> dict:
    runs = []
    for run in range(prof["wander_runs"]):
        print(f"wander {run}: started", flush=True)
        runs.append(wander_run(deploy_cfg, rotation, detector, estimator, prof, run))
        print(f"wander {run}: {runs[-1]}", flush=True)
    right = sum(r["identity_right"] for r in runs)
    known = right + sum(r["identity_wrong"] for r in runs)
    return {
        "runs": len(runs),
        "robots": max(r["robots"] for r in runs),
        "minutes": min(r["minutes"] for r in runs),
        "completed": sum(r["completed"] for r in runs),
        "max_outside_m": max(r["max_outside_m"] for r in runs),
        "robot_size_m": max(r["robot_size_m"] for r in runs),
        "collisions": sum(r["collisions"] for r in runs),
        "closest_m": min(r["closest_m"] for r in runs),
        "identity_correct_share": round(right / max(1, known), 5),
        "per_run": runs,
    }
