"""A deployment: its folder (`camservo.paths`) and its whole config, one section per stage.

This module sits above every stage: it gathers their configs into deployment.yaml, which
every step writes back resolved. A stage itself reads only its own section.
"""

from __future__ import annotations

from pathlib import Path

from pydantic import model_validator

from camservo.config import ConfigModel, check_numbers, load_config, write_config
from camservo.control.config import FollowerConfig, SafetyConfig
from camservo.detect.config import DetectorTrainConfig
from camservo.errors import CamservoError
from camservo.fleet.config import FleetConfig
from camservo.gui.config import GuiConfig
from camservo.io.devices import DevicesConfig
from camservo.orient.config import LiveTrainConfig, OrientLabelConfig, OrientTrainConfig
from camservo.orient.live import HeadingTraining
from camservo.paths import DeploymentPaths
from camservo.perception.config import TrackerConfig
from camservo.sim.config import SimConfig
from camservo.spin.config import SpinConfig
from camservo.wander.controller import WanderConfig


class DeploymentConfig(ConfigModel):
    devices: DevicesConfig = DevicesConfig()
    sim: SimConfig = SimConfig()
    spin: SpinConfig = SpinConfig()
    detector: DetectorTrainConfig = DetectorTrainConfig()
    wander: WanderConfig = WanderConfig()
    orient_labels: OrientLabelConfig = OrientLabelConfig()
    orient: OrientTrainConfig = OrientTrainConfig()
    orient_live: LiveTrainConfig = LiveTrainConfig()
    follow: FollowerConfig = FollowerConfig()
    safety: SafetyConfig = SafetyConfig()
    fleet: FleetConfig = FleetConfig()
    tracker: TrackerConfig = TrackerConfig()
    gui: GuiConfig = GuiConfig()

    @model_validator(mode="before")
    @classmethod
    def _numbers(cls, data: object) -> object:
        # Each section's own schema need not refuse NaN, infinity or a negative seed:
        # the whole deployment does, for every section, however it is built.
        check_numbers(data)
        return data

    def tracker_fps(self) -> float:
        """The frame rate the tracker assumes: the simulator's, or fleet.camera_fps for a
        real camera (which says its rate only once it streams)."""
        return self.sim.camera.fps if self.devices.kind != "real" else self.fleet.camera_fps

    def heading_training(self) -> HeadingTraining:
        """The sections the wander's background trainer reads."""
        return HeadingTraining(self.orient, self.orient_labels, self.orient_live)


class Deployment(DeploymentPaths):
    def load_config(self) -> DeploymentConfig:
        """The deployment's config, or the defaults for a new deployment."""
        if self.config_path.exists():
            return load_config(self.config_path, DeploymentConfig)
        return DeploymentConfig()

    def save_config(self, config: DeploymentConfig) -> None:
        write_config(config, self.config_path)


def open_deployment(root: Path, create: bool = False) -> Deployment:
    root = Path(root)
    if create:
        try:
            root.mkdir(parents=True, exist_ok=True)
        except OSError as err:
            raise CamservoError(f"deployment folder {str(root)!r} cannot be made: {err}") from err
    elif not root.is_dir():
        raise CamservoError(f"deployment folder {str(root)!r} does not exist")
    return Deployment(root)
