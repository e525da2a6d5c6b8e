"""A real camera and a real robot, opened together: neither is left open if the other fails."""

from __future__ import annotations

from camservo.io.camera import CameraConfig, OpenCvCamera
from camservo.io.zenoh_link import ZenohLinkConfig, ZenohRobotLink


def open_camera_and_robot(
    camera: CameraConfig, link: ZenohLinkConfig
) -> tuple[OpenCvCamera, ZenohRobotLink]:
    source = OpenCvCamera(camera)
    try:
        return source, ZenohRobotLink(link)
    except BaseException:
        source.close()
        raise
