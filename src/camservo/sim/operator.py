"""The simulated operator's geofence: the room's drive area as drawn on the camera picture."""

from __future__ import annotations

import numpy as np

from camservo.sim.camera import PinholeCamera
from camservo.sim.rooms import RoomSpec
from camservo.wander.geofence import Geofence


def drive_area_geofence(room: RoomSpec, camera: PinholeCamera, inset: float = 0.05) -> Geofence:
    """The drive area's floor corners, shrunk by `inset` of its size, projected to the image.

    A person would click about these points on the picture; the simulator can place them
    exactly because it knows the camera. Only the polygon reaches the pipeline.
    """
    x_lo, y_lo, x_hi, y_hi = room.drive_area
    dx, dy = inset * (x_hi - x_lo), inset * (y_hi - y_lo)
    corners = np.array(
        [
            [x_lo + dx, y_lo + dy, 0],
            [x_hi - dx, y_lo + dy, 0],
            [x_hi - dx, y_hi - dy, 0],
            [x_lo + dx, y_hi - dy, 0],
        ]
    )
    uv, _ = camera.project(corners)
    w, h = camera.width_px, camera.height_px
    uv = np.clip(uv, [0, 0], [w, h])
    return Geofence(image_wh=(w, h), polygon_px=[(float(u), float(v)) for u, v in uv])
