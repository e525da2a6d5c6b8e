"""The paper's autonomy trials in the simulator (section V-B): the follow step, measured.

Each run is the `follow` step itself on the in-process simulator, with the simulated
operator putting the robot down on the first taped corner, a little off the first
segment, and measuring the run on the floor against the taped track (ground truth, for
evaluation only).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from camservo.control.run import FollowSummary
from camservo.control.step import FollowOptions, follow
from camservo.errors import CamservoError
from camservo.events import EventSink, ignore
from camservo.paths import DeploymentPaths
from camservo.perception.pose import Perception
from camservo.sim.config import SimConfig
from camservo.sim.devices import open_sim_devices
from camservo.sim.tape import TrackRun


@dataclass(frozen=True)
class TrialRun(TrackRun):
    summary: FollowSummary | None = None


def run_trial(
    deploy: DeploymentPaths,
    sim_cfg: SimConfig,
    options: FollowOptions,
    start_yaw_offset_rad: float,
    perception: Perception | None = None,
    track_depth: float = 1.0,
    events: EventSink = ignore,
) -> TrialRun:
    """One autonomous run of the follow step from the first taped corner; the simulated
    operator tapes the track and reads the path first when the deployment has none."""
    operator = {
        "point": options.follow.point,
        "track_depth": track_depth,
        "start_yaw_offset_deg": math.degrees(start_yaw_offset_rad),
    }
    with open_sim_devices(sim_cfg, **operator) as devices:
        summary = follow(deploy, devices, options, events, perception)
        track = devices.operator.last_run
    if track is None:
        raise CamservoError(f"no taped track in {deploy.follow_dir} to measure the run against")
    return TrialRun(track.t_s, track.xy_m, track.xte_m, track.end_error_m, summary)
