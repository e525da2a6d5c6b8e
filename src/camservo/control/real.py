"""`camservo follow` on a real camera and a real robot (or `camservo sim serve`)."""

from __future__ import annotations

from camservo.config import load_json
from camservo.control.follower import PathFollower
from camservo.control.path import ImagePath
from camservo.control.run import FollowSummary, run_follow
from camservo.deployment import Deployment
from camservo.io.camera import CameraConfig
from camservo.io.real import open_camera_and_robot
from camservo.io.zenoh_link import ZenohLinkConfig
from camservo.perception.load import load_perception


def follow_real(
    deploy: Deployment, camera: CameraConfig, link: ZenohLinkConfig, max_duration_s: float
) -> FollowSummary:
    """Follow the deployment's drawn path, recording the run under follow/recording."""
    cfg = deploy.load_config()
    path = load_json(deploy.require(deploy.path_file, "drawing the path"), ImagePath, "path")
    perception = load_perception(deploy)
    source, robot = open_camera_and_robot(camera, link)
    follower = PathFollower(path, cfg.follow, path.robot_size_px)
    return run_follow(
        source,
        robot,
        perception,
        follower,
        cfg.safety,
        out=deploy.follow_dir / "recording",
        max_duration_s=max_duration_s,
    )
