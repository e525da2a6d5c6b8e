"""`follow` for several robots: each along its own path, from one camera.

The robots are the devices' (the deployment's `devices.robots`, or the simulator's);
each robot with a path is identified by a probe, then follows it
(`camservo.fleet.run.run_fleet`), and every robot is left stopped. A robot without a
path is not driven (the others keep clear of it). The run is recorded under
follow/recording (a new numbered folder per run; camservo.io.fleet_recording). The
detector runs on whole frames (several robots); where it learned several robot models,
each robot is matched only to boxes of its model, and each model's heading network
serves its robots.
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

from pydantic import Field

from camservo.config import ConfigModel, load_json
from camservo.control.config import FollowerConfig, SafetyConfig
from camservo.control.follower import PathFollower
from camservo.control.path import ImagePath
from camservo.control.step import ending, fresh
from camservo.detect.config import DetectorTrainConfig
from camservo.detect.steps import load_whole_frame_detector, model_deployments
from camservo.errors import CamservoError
from camservo.events import EventSink, Message, Result, ignore
from camservo.fleet.config import FleetConfig
from camservo.fleet.identify import Look
from camservo.fleet.look import TrackLook
from camservo.fleet.run import FleetRobot, FleetStep, FleetSummary, run_fleet
from camservo.fleet.tasks import FollowTask
from camservo.geometry import check_drawing_on_camera
from camservo.interrupt import StopRequest
from camservo.io.base import FrameSource
from camservo.io.devices import Devices
from camservo.io.fleet_recording import FleetRecorder
from camservo.orient.estimator import OrientationEstimator
from camservo.paths import DeploymentPaths
from camservo.perception.config import TrackerConfig
from camservo.perception.load import ORIENT_MODEL_NAME, load_estimator
from camservo.perception.robot_tracks import MultiRobotTracker

STEP = "follow"


class FleetFollowOptions(ConfigModel):
    follow: FollowerConfig = FollowerConfig()
    safety: SafetyConfig = SafetyConfig()
    fleet: FleetConfig = FleetConfig()
    max_seconds: float = Field(600.0, gt=0, le=7200, description="give up after this long")
    record: bool = Field(True, description="record the run under follow/recording")


def load_paths(files: dict[str, Path]) -> dict[str, ImagePath]:
    """Each robot's path file (as the page writes follow/path.json), by robot name."""
    return {name: load_json(Path(f), ImagePath, f"path of {name}") for name, f in files.items()}


def deployment_look(deploy: DeploymentPaths, fps: float, tracker: TrackerConfig) -> TrackLook:
    """The deployment's whole-frame detector, tracked, with its heading network, and each
    other robot model's own (detector.other_models: the deployment of each)."""
    detector = load_whole_frame_detector(deploy)
    others = model_deployments(deploy, deploy.section("detector", DetectorTrainConfig))
    by_model = {model: _heading_network(other) for model, other in others.items()}
    estimator = _heading_network(deploy)
    return TrackLook(detector, MultiRobotTracker(tracker, fps), estimator, by_model)


def _heading_network(deploy: DeploymentPaths) -> OrientationEstimator:
    model = deploy.orient_dir / ORIENT_MODEL_NAME
    return load_estimator(deploy.require(model, f"camservo train orientation -d {deploy.root}"))


def _check_models(look: Look, models: dict[str, str]) -> None:
    """Each robot's model is one the detector tells apart, where it tells several."""
    known = look.models if isinstance(look, TrackLook) else None
    for name, model in models.items():
        if known is not None and model and model not in known:
            raise CamservoError(
                f"{name}'s model {model!r} is not one the detector learned ({', '.join(known)}): "
                "add its spins (detector.other_models) and train the detector again"
            )


def follow_fleet(
    deploy: DeploymentPaths,
    devices: Devices,
    paths: dict[str, ImagePath],
    options: FleetFollowOptions,
    look: Look,
    events: EventSink = ignore,
    stop_request: StopRequest | None = None,
    on_step: Callable[[FleetStep], None] | None = None,
) -> FleetSummary:
    """Each robot with a path along it to its last corner; every robot is left stopped.
    on_step: each pass of the loop (the operator's page shows it)."""
    links = devices.links
    unknown = sorted(set(paths) - set(links))
    if unknown:
        raise CamservoError(
            f"a path for {unknown[0]!r}, but the robots are {sorted(links)} (devices.robots)"
        )
    for name, path in paths.items():
        points = [*path.corners_px, *(path.leaving_px or [])]
        check_drawing_on_camera(
            f"path of {name}", "--path", path.image_wh, points, devices.camera, links[name]
        )
    _check_models(look, devices.models)
    idle = [n for n in links if n not in paths]
    if idle:
        events(Message(STEP, f"no path for {', '.join(idle)}: not driven", "warn"))
    robots = [
        FleetRobot(
            name,
            links[name],
            FollowTask(PathFollower(path, options.follow, path.robot_size_px), options.safety),
            devices.models.get(name, ""),
        )
        for name, path in paths.items()
    ]
    recorder = None
    if options.record:
        out = fresh(deploy.follow_dir / "recording")
        drawn = {n: list(p.corners_px) for n, p in paths.items()}
        recorder = FleetRecorder(out, links, drawn, clock_s=devices.camera.now_s)
    try:
        summary = run_fleet(
            devices.camera,
            robots,
            look,
            options.fleet,
            options.safety,
            options.max_seconds,
            on_step=_recording(recorder, devices.camera, on_step),
            stop_request=stop_request,
            events=events,
        )
    finally:
        if recorder is not None:
            recorder.close()
    for link in links.values():
        link.stop()
    events(Result(STEP, _figures(summary), describe(summary)))
    return summary


def _recording(
    recorder: FleetRecorder | None,
    camera: FrameSource,
    on_step: Callable[[FleetStep], None] | None,
) -> Callable[[FleetStep], None] | None:
    """on_step, each pass's frame and every robot's pose and command recorded first."""
    if recorder is None:
        return on_step

    def recorded(step: FleetStep) -> None:
        if step.frame is not None:
            recorder.write_frame(step.frame)
            camera.write_extras(recorder)
            recorder.write_robots(step.frame.t_s, step.poses, step.commands)
        if on_step is not None:
            on_step(step)

    return recorded


def describe(summary: FleetSummary) -> str:
    state = ending(summary, "every robot reached its last corner")
    done = ", ".join(summary.completed_robots) or "none"
    return (
        f"{state} after {summary.seconds:.1f} s ({summary.frames} frames); at the end: "
        f"{done}; {summary.identifications} identifications"
    )


def _figures(summary: FleetSummary) -> dict[str, object]:
    return {
        "completed": summary.completed,
        "frames": summary.frames,
        "seconds": summary.seconds,
        "fault": summary.fault,
        "completed_robots": summary.completed_robots,
        "identifications": summary.identifications,
        "identify_s_per_robot": summary.identify_s_per_robot,
    }
