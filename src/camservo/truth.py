"""Ground truth of one simulated frame. Evaluation code only: never training or control."""

from __future__ import annotations

from dataclasses import dataclass

from camservo.types import Box


@dataclass(frozen=True)
class GroundTruth:
    """What really happened at one frame, as only the simulator knows it.

    x_m, y_m, yaw_rad: the robot's ground pose in the room's frame (yaw counter-clockwise
    from +x seen from above). phi_image_rad: the true image heading, the angle of the
    projection of the robot's forward vector (DESIGN.md section 2). box: the tight box of
    the robot's visible pixels from the segmentation mask, None when none are visible.
    visible_fraction: the share of the robot's silhouette that is in view and not occluded.
    """

    frame_index: int
    t_s: float
    x_m: float
    y_m: float
    yaw_rad: float
    phi_image_rad: float
    box: Box | None
    visible_fraction: float
