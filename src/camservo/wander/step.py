"""`wander`, the second step that moves the robot: geofenced wandering, recorded.

The robot drives straight on the trained detector alone until its box reaches the
geofence, turns by a random angle open loop (the spins' turn model) and goes on. The
recording's box-to-box motion then labels the heading (`camservo label orientation`).
"""

from __future__ import annotations

from contextlib import nullcontext

from camservo.config import load_json
from camservo.detect.detector import Detector
from camservo.detect.steps import load_deployment_detector
from camservo.errors import CamservoError
from camservo.events import EventSink, Message, Result, ignore
from camservo.geometry import check_drawing_on_camera
from camservo.interrupt import StopRequest
from camservo.io.devices import Devices
from camservo.orient.live import HeadingLearner, HeadingTraining
from camservo.paths import DeploymentPaths
from camservo.spin.schema import RotationCalibration
from camservo.wander.controller import WanderConfig, WanderController
from camservo.wander.geofence import Geofence
from camservo.wander.run import STEP, WanderSummary, run_wander

LIVE_DIR = "live"  # under orient/: the background trainer's best model


def load_rotation(deploy: DeploymentPaths) -> RotationCalibration:
    """The open-loop turn model the spins measured (`camservo label spins`)."""
    return load_json(
        deploy.require(deploy.rotation_calibration, "camservo label spins"),
        RotationCalibration,
        "rotation calibration",
    )


def load_geofence(deploy: DeploymentPaths) -> Geofence:
    return load_json(deploy.require(deploy.geofence, "drawing the geofence"), Geofence, "geofence")


def wander(
    deploy: DeploymentPaths,
    devices: Devices,
    cfg: WanderConfig,
    events: EventSink = ignore,
    detector: Detector | None = None,
    stop_request: StopRequest | None = None,
    heading: HeadingTraining | None = None,
) -> WanderSummary:
    """Wander cfg.minutes inside the deployment's geofence (the operator draws it when
    there is none) into deploy.wander_recording; the robot is left stopped.

    detector: the deployment's trained one unless given (a stand-in for tests).
    heading: with cfg.learn_heading, the heading network trains in the background
    (orient/live/) and the wander ends once it stops improving."""
    if devices.others:
        # Identical robots look alike: without a probe (camservo.fleet.identify) the
        # wander could take a standing robot's box for its own and drive blind.
        names = ", ".join(devices.links)
        raise CamservoError(
            f"wander drives one robot, but the devices have {len(devices.links)} ({names}): "
            "wander each robot with only it in the picture and in devices.robots"
        )
    if not deploy.geofence.exists():
        devices.operator.draw_geofence(deploy)
    fence = load_geofence(deploy)
    check_drawing_on_camera(
        "geofence", deploy.geofence, fence.image_wh, fence.polygon_px, devices.camera, devices.robot
    )
    rotation = load_rotation(deploy)
    detector = detector if detector is not None else load_deployment_detector(deploy)
    controller = WanderController(fence, rotation, cfg)
    learner = None
    if cfg.learn_heading and heading is not None:
        live_dir = deploy.orient_dir / LIVE_DIR
        learner = HeadingLearner(live_dir, heading.train, heading.labels, heading.live)
    with learner or nullcontext():
        summary = run_wander(
            devices.camera,
            devices.robot,
            detector,
            controller,
            deploy.wander_recording,
            cfg.minutes * 60.0,
            events,
            stop_request,
            learner,
        )
    state = "interrupted, kept" if summary.interrupted else "recorded"
    if summary.heading_learned:
        state += (
            f" (the heading network stopped improving at {summary.heading_val_median_deg:.2f} deg)"
        )
    message = (
        f"{state} {summary.seconds / 60:.1f} min of wandering in {deploy.wander_recording}: "
        f"{summary.turns} turns, robot detected in {100 * summary.detected_share:.1f} % of "
        f"frames, {summary.blind_stops} stops for lack of detection"
    )
    figures = {
        "frames": summary.frames,
        "minutes": summary.seconds / 60.0,
        "detected_share": summary.detected_share,
        "turns": summary.turns,
        "blind_stops": summary.blind_stops,
        "stall_stops": summary.stall_stops,
        "heading_learned": summary.heading_learned,
        "heading_val_median_deg": summary.heading_val_median_deg,
    }
    if summary.stall_stops:
        events(
            Message(
                STEP,
                f"stopped {summary.stall_stops} times because the robot's box stood still while "
                "it drove: the detector followed something else, or the robot was blocked",
                "warn",
            )
        )
    events(Result(STEP, figures, message))
    return summary
