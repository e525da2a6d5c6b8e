"""A synthetic spin recording: a still background and a dark box that turns on the spot.

The box's width changes with its "heading" as a spinning robot's silhouette does, so the
linear interpolation between its first and last box is wrong in between, and the true box
of every frame is known exactly.
"""

import math

import numpy as np
import pytest

from camservo.io.recording import Recorder
from camservo.spin.schema import SpinAnnotation, SpinAnnotations
from camservo.types import Box, Frame

W, H = 160, 120
PLACES = [(40, 40), (120, 80), (40, 90)]
FRAMES_PER_SPIN = 24
GAP = 8


def true_box(place, k):
    cu, cv = place
    half_w = round(3 + 9 * abs(math.cos(2 * math.pi * k / FRAMES_PER_SPIN)))
    return Box(cu - half_w, cv - 8, cu + half_w, cv + 8)


def render(box, rng):
    yy, xx = np.mgrid[0:H, 0:W]
    floor = (120 + 30 * np.sin(xx / 7.0) * np.cos(yy / 5.0)).astype(np.uint8)
    image = np.repeat(floor[:, :, None], 3, axis=2)
    if box is not None:
        image[int(box.v1) : int(box.v2), int(box.u1) : int(box.u2)] = (25, 25, 30)
    noise = rng.normal(0, 2, image.shape)
    return np.clip(image + noise, 0, 255).astype(np.uint8)


@pytest.fixture
def spin_recording(tmp_path):
    """(recording path, annotations, {frame: true box})."""
    rng = np.random.default_rng(0)
    path = tmp_path / "spins"
    truth, spins, index = {}, [], 0
    with Recorder(path) as rec:
        for place in PLACES:
            for _ in range(GAP):  # driving there: the robot is elsewhere
                rec.write_frame(Frame(render(None, rng), index * 0.1, index))
                index += 1
            first = index
            for k in range(FRAMES_PER_SPIN + 1):
                box = true_box(place, k)
                truth[index] = box
                rec.write_frame(Frame(render(box, rng), index * 0.1, index))
                index += 1
            spins.append(
                SpinAnnotation(
                    first_frame=first,
                    last_frame=index - 1,
                    first_box_xyxy_px=truth[first].xyxy_px,
                    last_box_xyxy_px=truth[index - 1].xyxy_px,
                )
            )
    return path, SpinAnnotations(image_wh=(W, H), spins=spins), truth
