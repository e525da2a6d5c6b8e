"""Synthetic spin recordings for the tests: a still, textured floor and a dark robot
turning on the spot at three places, with the robot elsewhere between the spins."""

import numpy as np

from camservo.io.recording import Recorder
from camservo.spin.schema import SpinAnnotation, SpinAnnotations
from camservo.types import Frame

W, H = 160, 120
GAP = 8  # frames between spins: driving to the next place, the robot elsewhere
ROBOT_BGR = (25, 25, 30)


def _floor():
    yy, xx = np.mgrid[0:H, 0:W]
    grey = (120 + 30 * np.sin(xx / 7.0) * np.cos(yy / 5.0)).astype(np.uint8)
    return np.repeat(grey[:, :, None], 3, axis=2)


FLOOR = _floor()  # the same in every frame: made once


def record_spins(path, places, n, draw, seed):
    """One-turn spins of n frames at places; draw(image, place, k) draws the robot on
    frame k of a spin (before the sensor noise) and gives its true box.
    (annotations with the true first and last boxes, {frame: true box})."""
    rng = np.random.default_rng(seed)
    truth, spins, index = {}, [], 0

    def write(image):
        nonlocal index
        noisy = np.clip(image + rng.normal(0, 2, image.shape), 0, 255).astype(np.uint8)
        rec.write_frame(Frame(noisy, index * 0.1, index))
        index += 1

    with Recorder(path) as rec:
        for place in places:
            for _ in range(GAP):
                write(FLOOR.copy())
            first = index
            for k in range(n + 1):
                image = FLOOR.copy()
                truth[index] = draw(image, place, k)
                write(image)
            spins.append(
                SpinAnnotation(
                    first_frame=first,
                    last_frame=index - 1,
                    first_box_xyxy_px=truth[first].xyxy_px,
                    last_box_xyxy_px=truth[index - 1].xyxy_px,
                )
            )
    return SpinAnnotations(image_wh=(W, H), spins=spins), truth
