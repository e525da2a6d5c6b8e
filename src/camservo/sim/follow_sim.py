"""`camservo follow` in the simulator: the path from taped corners, then one run.

Without a path file the simulated operator tapes a U-shaped track inside the room's
drive area and reads the detected box at each corner (the paper's procedure); the taped
ground corners are kept beside it, to score the run against the floor (evaluation only).
"""

from __future__ import annotations

import json
import math

from camservo.config import load_json, write_json
from camservo.control.path import ImagePath
from camservo.deployment import Deployment
from camservo.perception.load import load_perception
from camservo.sim.trials import TrialRun, path_from_taped_corners, run_trial, taped_track
from camservo.sim.world import Simulation

TAPED_CORNERS_FILE = "taped_corners_m.json"


def ensure_sim_path(
    deploy: Deployment, track_depth: float = 1.0
) -> tuple[ImagePath, list[tuple[float, float]]]:
    """The deployment's path, made by taping corners in the simulator when there is none
    (a U over the drive area; `taped_track` says what track_depth does)."""
    cfg = deploy.load_config()
    taped = deploy.follow_dir / TAPED_CORNERS_FILE
    if not deploy.path_file.exists() or not taped.exists():
        perception = load_perception(deploy)
        with Simulation(cfg.sim) as sim:
            corners_m = taped_track(sim.room.drive_area, depth=track_depth)
            path = path_from_taped_corners(sim, perception.detector, corners_m, cfg.follow.point)
        write_json(path, deploy.path_file)
        taped.write_text(json.dumps({"corners_m": corners_m}, indent=1) + "\n")
    path = load_json(deploy.path_file, ImagePath, "path")
    corners_m = [tuple(c) for c in json.loads(taped.read_text())["corners_m"]]
    return path, corners_m


def follow_in_sim(
    deploy: Deployment, seed: int = 0, start_yaw_offset_deg: float = 20.0
) -> TrialRun:
    """One autonomous run along the deployment's path, scored on the taped track."""
    cfg = deploy.load_config()
    path, corners_m = ensure_sim_path(deploy)
    perception = load_perception(deploy)
    sim_cfg = cfg.sim.model_copy(update={"seed": seed})
    return run_trial(
        sim_cfg,
        perception,
        path,
        corners_m,
        cfg.follow,
        cfg.safety,
        math.radians(start_yaw_offset_deg),
    )
