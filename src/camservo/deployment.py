"""A deployment: one folder per robot in one room, holding everything its steps write.

DEPLOY/
  deployment.yaml            the resolved config of the steps that ran
  spin/recording/            rosbag2 of the spin procedure, with spins.json inside
  spin/annotations.json      the operator's boxes: first and last frame of each spin
  spin/labels.json           a box for every spin frame (interpolated)
  spin/rotation.json         the open-loop turn model from the spins
  detector/                  dataset/, train/, detector.pt, detector.onnx, metrics.json
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from pydantic import BaseModel, ConfigDict

from camservo.config import load_config, write_config
from camservo.control.config import FollowerConfig, SafetyConfig
from camservo.detect.config import DetectorTrainConfig
from camservo.errors import CamservoError
from camservo.gui.config import GuiConfig
from camservo.orient.config import OrientLabelConfig, OrientTrainConfig
from camservo.sim.config import SimConfig
from camservo.spin.config import SpinConfig
from camservo.wander.controller import WanderConfig


class DeploymentConfig(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)
    sim: SimConfig = SimConfig()
    spin: SpinConfig = SpinConfig()
    detector: DetectorTrainConfig = DetectorTrainConfig()
    wander: WanderConfig = WanderConfig()
    orient_labels: OrientLabelConfig = OrientLabelConfig()
    orient: OrientTrainConfig = OrientTrainConfig()
    follow: FollowerConfig = FollowerConfig()
    safety: SafetyConfig = SafetyConfig()
    gui: GuiConfig = GuiConfig()


@dataclass(frozen=True)
class Deployment:
    root: Path

    @property
    def config_path(self) -> Path:
        return self.root / "deployment.yaml"

    @property
    def spin_recording(self) -> Path:
        return self.root / "spin" / "recording"

    @property
    def spin_annotations(self) -> Path:
        return self.root / "spin" / "annotations.json"

    @property
    def spin_labels(self) -> Path:
        return self.root / "spin" / "labels.json"

    @property
    def rotation_calibration(self) -> Path:
        return self.root / "spin" / "rotation.json"

    @property
    def detector_dir(self) -> Path:
        return self.root / "detector"

    @property
    def geofence(self) -> Path:
        return self.root / "wander" / "geofence.json"

    @property
    def wander_recording(self) -> Path:
        return self.root / "wander" / "recording"

    @property
    def orientation_labels(self) -> Path:
        return self.root / "wander" / "orientation_labels.npz"

    @property
    def orient_dir(self) -> Path:
        return self.root / "orient"

    @property
    def path_file(self) -> Path:
        return self.root / "follow" / "path.json"

    @property
    def follow_dir(self) -> Path:
        return self.root / "follow"

    def load_config(self) -> DeploymentConfig:
        """The deployment's config, or the defaults for a new deployment."""
        if self.config_path.exists():
            return load_config(self.config_path, DeploymentConfig)
        return DeploymentConfig()

    def save_config(self, config: DeploymentConfig) -> None:
        write_config(config, self.config_path)

    def require(self, path: Path, step: str) -> Path:
        """A file an earlier step writes; a one-line error naming that step if missing."""
        if not path.exists():
            raise CamservoError(f"{str(path)!r} does not exist; run `{step}` first")
        return path


def open_deployment(root: Path, create: bool = False) -> Deployment:
    root = Path(root)
    if create:
        root.mkdir(parents=True, exist_ok=True)
    elif not root.is_dir():
        raise CamservoError(f"deployment folder {str(root)!r} does not exist")
    return Deployment(root)
