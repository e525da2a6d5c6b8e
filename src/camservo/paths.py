"""A deployment's folder: one per robot in one room, holding everything its steps write.

The layout only; the whole config (`camservo.deployment.DeploymentConfig`) sits above
every stage, and a stage reads only its own section of it (`section`).

DEPLOY/
  deployment.yaml            the resolved config of the steps that ran
  spin/recording/            rosbag2 of the spin procedure, with spins.json inside
  spin/annotations.json      the operator's boxes: first and last frame of each spin
  spin/labels.json           a box for every spin frame (interpolated)
  spin/rotation.json         the open-loop turn model from the spins
  detector/                  dataset/, train/, detector.pt, its ONNX exports, metrics.json
  wander/                    geofence.json, recording/, orientation_labels.npz
  orient/<model>/            the orientation network, its ONNX export and metrics.json
  follow/                    path.json, recording/ of each run,
                             paths/<robot>.json: a path per robot (several robots)
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import TypeVar

from pydantic import BaseModel, ValidationError

from camservo.config import check_numbers, describe_validation_error, read_yaml
from camservo.errors import CamservoError

M = TypeVar("M", bound=BaseModel)


@dataclass(frozen=True)
class DeploymentPaths:
    """Where a deployment's steps read and write; each step reads its own config section."""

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

    def robot_path_file(self, robot: str) -> Path:
        """The path drawn for one robot of several (`camservo follow --path NAME`)."""
        return self.root / "follow" / "paths" / f"{robot}.json"

    def section(self, name: str, model: type[M]) -> M:
        """The deployment.yaml section `name` as `model`; its defaults where the file or
        the section is missing. Bad values are one line naming the file and the key."""
        if not self.config_path.is_file():
            return model()
        data = read_yaml(self.config_path) or {}
        part = data.get(name, {}) if isinstance(data, dict) else None
        if not isinstance(part, dict):
            raise CamservoError(f"config {str(self.config_path)!r}: {name} must be a mapping")
        try:
            check_numbers(part, name)
            return model.model_validate(part)
        except ValidationError as err:  # a ValueError too: caught first
            where = describe_validation_error(err)
            raise CamservoError(f"config {str(self.config_path)!r}: {name}.{where}") from err
        except ValueError as err:
            raise CamservoError(f"config {str(self.config_path)!r}: {err}") from err

    def require(self, path: Path, step: str) -> Path:
        """A file an earlier step writes; a one-line error naming that step if missing."""
        if not path.exists():
            raise CamservoError(f"{str(path)!r} does not exist; run `{step}` first")
        return path
