"""A session recording of several robots from one camera (camservo.fleet).

The same rosbag2 bag in MCAP storage as a one-robot recording (camservo.io.recording):
the frames on the image topic, and per robot, under its name's namespace, the command
the loop sent it for each frame (/robot2/cmd_vel), what its link put on the wire
(/robot2/cmd_vel_published, with the reason) and its box as the loop saw it
(/robot2/camservo/detection). Each frame's ImageAnnotations draws every robot's box with
its name and heading and every robot's path; its Detection2DArray holds one Detection2D
per robot seen, its id the robot's name. `Recording(path).commands("robot2")` and the
other readers take the robot's name.
"""

from __future__ import annotations

import re
from pathlib import Path

from camservo.config import ROBOT_NAME
from camservo.errors import CamservoError
from camservo.io import annotations as ann
from camservo.io.base import RobotLink
from camservo.io.recording import Points, Recorder
from camservo.io.recording_format import (
    DETECTION_TOPIC,
    IMAGE_FRAME_ID,
    encode_detection,
    one_line_errors,
    robot_topic,
    t_s_to_ns,
)
from camservo.types import RobotPose, Twist


class FleetRecorder(Recorder):
    """A Recorder with every robot's topics under its name; paths_px: each robot's path,
    drawn in every frame's annotations."""

    def __init__(
        self,
        path: Path,
        links: dict[str, RobotLink],
        paths_px: dict[str, Points] | None = None,
        **recorder: object,
    ) -> None:
        for name in links:
            if not re.fullmatch(ROBOT_NAME, name):
                raise CamservoError(
                    f"{path}: {name!r} is not a robot name (a letter, then letters, digits, _)"
                )
        super().__init__(path, robots=tuple(links), **recorder)  # type: ignore[arg-type]
        self.paths_px = dict(paths_px or {})
        for name, link in links.items():
            self.listen(link, name)  # its repeats and watchdog zeros too

    def write_robots(
        self, t_s: float, poses: dict[str, RobotPose | None], commands: dict[str, Twist]
    ) -> None:
        """One frame's view of every robot (None: not seen) and the command each got."""
        with one_line_errors(self.path, "cannot record the robots"):
            t_ns = t_s_to_ns(t_s, self.clock_offset_ns)
            marks = ann.fleet_annotations(poses, t_ns, self.paths_px)
            found = ann.fleet_detections(poses, t_ns, IMAGE_FRAME_ID)
            with self._lock:
                for name, pose in poses.items():
                    box, score = (pose.box, pose.detection_score) if pose else (None, 0.0)
                    topic = robot_topic(DETECTION_TOPIC, name)
                    self._write(topic, t_ns, encode_detection(t_ns, box, score))
                self._write(
                    ann.ANNOTATIONS_TOPIC, t_ns, ann.serialized(marks, ann.ANNOTATIONS_MSGTYPE)
                )
                self._write(
                    ann.DETECTIONS_TOPIC, t_ns, ann.serialized(found, ann.DETECTIONS_MSGTYPE)
                )
            for name, twist in commands.items():
                self.write_command(t_s, twist, name)
