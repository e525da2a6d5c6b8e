"""`follow`, the step that servos: the robot along the path drawn on the picture.

The path is the deployment's (the operator draws it when there is none); the robot's
pose comes from the trained detector and orientation network; the loop is
`camservo.control.run.run_follow`, with its safety stops. Each run is recorded under
follow/recording (a new numbered folder per run) unless told not to.
"""

from __future__ import annotations

from pathlib import Path
from typing import Protocol

from pydantic import Field

from camservo.config import ConfigModel, load_json
from camservo.control.config import FollowerConfig, SafetyConfig
from camservo.control.follower import PathFollower
from camservo.control.path import ImagePath
from camservo.control.run import FollowSummary, LoopStep, run_follow
from camservo.events import EventSink, Loop, Result, ignore
from camservo.geometry import check_drawing_on_camera
from camservo.interrupt import StopRequest
from camservo.io.devices import Devices
from camservo.paths import DeploymentPaths
from camservo.perception.load import load_perception
from camservo.perception.pose import Perception

STEP = "follow"


class FollowOptions(ConfigModel):
    follow: FollowerConfig = FollowerConfig()
    safety: SafetyConfig = SafetyConfig()
    max_seconds: float = Field(
        600.0,
        gt=0,
        le=7200,
        description="give up after this long; a path run takes minutes, two hours is a stuck one",
    )
    record: bool = Field(True, description="record the run under follow/recording")


def load_path(deploy: DeploymentPaths) -> ImagePath:
    return load_json(deploy.require(deploy.path_file, "drawing the path"), ImagePath, "path")


def fresh(path: Path) -> Path:
    """path, or path with a number when a run is recorded there already."""
    k, out = 1, path
    while out.exists():
        k += 1
        out = path.with_name(f"{path.name}_{k}")
    return out


def follow(
    deploy: DeploymentPaths,
    devices: Devices,
    options: FollowOptions,
    events: EventSink = ignore,
    perception: Perception | None = None,
    stop_request: StopRequest | None = None,
) -> FollowSummary:
    """Follow the deployment's path to its last corner; the robot is left stopped.

    perception: the deployment's trained models unless given (a stand-in for tests).
    The summary's `measured` holds what the operator measured of the run, if anything."""
    if not deploy.path_file.exists():
        devices.operator.draw_path(deploy)
    path = load_path(deploy)
    points = [*path.corners_px, *(path.leaving_px or [])]
    check_drawing_on_camera(
        "path", deploy.path_file, path.image_wh, points, devices.camera, devices.robot
    )
    if perception is None:
        perception = load_perception(deploy, options.follow.point)
    perception.reset()
    follower = PathFollower(path, options.follow, path.robot_size_px)
    devices.operator.start_follow(deploy)

    def on_step(step: LoopStep) -> None:
        events(_loop_event(step, follower))

    summary = run_follow(
        devices.camera,
        devices.robot,
        perception,
        follower,
        options.safety,
        out=fresh(deploy.follow_dir / "recording") if options.record else None,
        max_duration_s=options.max_seconds,
        on_step=on_step,
        stop_request=stop_request,
    )
    summary.measured = devices.operator.measure_follow()
    events(Result(STEP, _figures(summary), describe(summary)))
    return summary


class Ended(Protocol):
    completed: bool
    interrupted: bool
    fault: str | None


def ending(summary: Ended, done: str = "reached the last corner") -> str:
    """How a run ended, in words."""
    if summary.completed:
        return done
    return "stopped on request" if summary.interrupted else f"stopped: {summary.fault}"


def describe(summary: FollowSummary) -> str:
    state = ending(summary)
    stops = ", ".join(f"{n} x {k}" for k, n in summary.stops.items()) or "none"
    line = f"{state} after {summary.seconds:.1f} s ({summary.frames} frames); safety stops: {stops}"
    m = summary.measured
    if "max_xte_m" in m:
        line += (
            f"; on the floor: max cross-track {100 * m['max_xte_m']:.1f} cm, mean "
            f"{100 * m['mean_xte_m']:.1f} cm, stopped {100 * m['end_error_m']:.1f} cm "
            "from the last corner"
        )
    return line


def _figures(summary: FollowSummary) -> dict[str, object]:
    return {
        "completed": summary.completed,
        "frames": summary.frames,
        "seconds": summary.seconds,
        "fault": summary.fault,
        "stops": dict(summary.stops),
        **summary.measured,
    }


def _loop_event(step: LoopStep, follower: PathFollower) -> Loop:
    pose = step.pose
    n = len(follower.segments)
    return Loop(
        step=STEP,
        t_s=step.t_s,
        frame_t_s=step.frame_t_s,
        box_xyxy_px=tuple(float(x) for x in pose.box.xyxy_px) if pose else None,
        point_px=(float(pose.u_px), float(pose.v_px)) if pose else None,
        detection_score=float(pose.detection_score) if pose else None,
        phi_rad=float(pose.phi_rad) if pose else None,
        heading_confidence=float(pose.heading_confidence) if pose else None,
        v_mps=step.command.v_mps,
        omega_radps=step.command.omega_radps,
        mode=step.mode,
        reason=step.reason,
        target_px=None if follower.done else tuple(follower.segment.b_px),
        phase=f"{step.mode}, segment {min(follower.k + 1, n)}/{n}",
        progress=1.0 if follower.done else follower.k / max(n, 1),
    )
