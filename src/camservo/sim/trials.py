"""The paper's autonomy trials in the simulator (section V-B): the follow step, measured.

Each run is the `follow` step itself on the in-process simulator, with the simulated
operator putting the robot down on the first taped corner, a little off the first
segment, and measuring the run on the floor against the taped track (ground truth, for
evaluation only).
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import numpy as np

from camservo.angles import wrap_pi
from camservo.control.run import FollowSummary
from camservo.control.step import FollowOptions, follow
from camservo.errors import CamservoError
from camservo.events import Event, EventSink, Loop, ignore
from camservo.paths import DeploymentPaths
from camservo.perception.pose import Perception
from camservo.sim.config import SimConfig
from camservo.sim.devices import open_sim_devices
from camservo.sim.tape import TrackRun

# A heading handed to the controller this far from the truth turns the robot around.
FLIP_RAD = math.pi / 2


@dataclass(frozen=True)
class HeadingsSeen:
    """Per fresh pose of a run: the heading's error against the truth, its confidence,
    whether the controller acted on it, and how much of the robot showed (evaluation)."""

    t_s: np.ndarray
    error_rad: np.ndarray  # wrapped to [0, pi]
    confidence: np.ndarray
    acted: np.ndarray  # bool: no stop reason, and confident enough to steer by
    visible_fraction: np.ndarray

    @property
    def flips_acted(self) -> int:
        return int(np.count_nonzero(self.acted & (self.error_rad > FLIP_RAD)))


@dataclass(frozen=True)
class TrialRun(TrackRun):
    summary: FollowSummary | None = None
    headings: HeadingsSeen | None = None


def headings_seen(loops: list[Loop], track: TrackRun, min_confidence: float) -> HeadingsSeen:
    """The loop's fresh poses matched to the frames' truth by capture time."""
    truth_at = {round(t, 6): k for k, t in enumerate(track.t_s)}
    rows = []
    for e in loops:
        k = truth_at.get(round(e.frame_t_s, 6)) if e.frame_t_s is not None else None
        if e.phi_rad is None or k is None or track.phi_true_rad is None:
            continue
        err = abs(wrap_pi(e.phi_rad - float(track.phi_true_rad[k])))
        acted = e.reason is None and e.heading_confidence >= min_confidence
        visible = float(track.visible_fraction[k])  # type: ignore[index]
        rows.append((e.t_s, err, e.heading_confidence, acted, visible))
    cols = list(zip(*rows, strict=True)) if rows else [()] * 5
    return HeadingsSeen(
        *(np.array(c, dtype=float) for c in cols[:3]),
        np.array(cols[3], bool),
        np.array(cols[4], dtype=float),
    )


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
    loops: list[Loop] = []
    previous_frame_t_s = None

    def seen(event: Event) -> None:
        nonlocal previous_frame_t_s
        # One row per fresh pose: a loop pass without a new frame repeats the last one.
        if isinstance(event, Loop) and event.frame_t_s != previous_frame_t_s:
            previous_frame_t_s = event.frame_t_s
            loops.append(event)
        events(event)

    with open_sim_devices(sim_cfg, **operator) as devices:
        summary = follow(deploy, devices, options, seen, perception)
        track = devices.operator.last_run
    if track is None:
        raise CamservoError(f"no taped track in {deploy.follow_dir} to measure the run against")
    headings = headings_seen(loops, track, options.safety.min_heading_confidence)
    fields = {f.name: getattr(track, f.name) for f in dataclasses.fields(track)}
    return TrialRun(**fields, summary=summary, headings=headings)
