"""A deployment's perception: its detector and its orientation model, ONNX Runtime first."""

from __future__ import annotations

from pathlib import Path

from camservo.detect.steps import load_deployment_detector
from camservo.orient.estimator import (
    OnnxOrientationEstimator,
    OrientationEstimator,
    TorchOrientationEstimator,
)
from camservo.paths import DeploymentPaths as Deployment
from camservo.perception.pose import Perception

ORIENT_MODEL_NAME = "model"  # `camservo train orientation` writes orient/model/


def load_estimator(model_dir: Path) -> OrientationEstimator:
    """The ONNX export when there is one (faster on a CPU), else the PyTorch checkpoint."""
    onnx = Path(model_dir) / "orientation.onnx"
    if onnx.is_file():
        return OnnxOrientationEstimator(onnx)
    return TorchOrientationEstimator(Path(model_dir) / "orientation.pt")


def load_perception(
    deploy: Deployment, point: str = "centre", model_name: str = ORIENT_MODEL_NAME
) -> Perception:
    """point: the box's point that stands for the robot (the follower's `point`)."""
    model_dir = deploy.require(deploy.orient_dir / model_name, "camservo train orientation")
    return Perception(load_deployment_detector(deploy), load_estimator(model_dir), point=point)
