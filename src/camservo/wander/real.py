"""Geofenced wandering on a real camera and a real robot (or `camservo sim serve`)."""

from __future__ import annotations

from camservo.config import load_json
from camservo.deployment import Deployment
from camservo.detect.detector import Detector
from camservo.detect.steps import load_deployment_detector
from camservo.io.camera import CameraConfig
from camservo.io.real import open_camera_and_robot
from camservo.io.zenoh_link import ZenohLinkConfig
from camservo.spin.schema import RotationCalibration
from camservo.wander.controller import WanderController
from camservo.wander.geofence import Geofence
from camservo.wander.run import WanderSummary, run_wander


def load_rotation(deploy: Deployment) -> RotationCalibration:
    """The open-loop turn model the spins measured (`camservo label spins`)."""
    return load_json(
        deploy.require(deploy.rotation_calibration, "camservo label spins"),
        RotationCalibration,
        "rotation calibration",
    )


def load_rotation_and_detector(deploy: Deployment) -> tuple[RotationCalibration, Detector]:
    """What wandering needs from the earlier steps: the turn model and the ONNX detector."""
    return load_rotation(deploy), load_deployment_detector(deploy)


def wander_real(
    deploy: Deployment, camera: CameraConfig, link: ZenohLinkConfig, minutes: float
) -> WanderSummary:
    """Wander with the deployment's detector, spin calibration and drawn geofence."""
    cfg = deploy.load_config()
    rotation, detector = load_rotation_and_detector(deploy)
    fence = load_json(deploy.require(deploy.geofence, "drawing the geofence"), Geofence, "geofence")
    source, robot = open_camera_and_robot(camera, link)
    controller = WanderController(fence, rotation, cfg.wander)
    return run_wander(source, robot, detector, controller, deploy.wander_recording, minutes * 60.0)
