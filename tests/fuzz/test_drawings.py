"""Fuzz the drawings a person makes on the camera picture: geofence.json and path.json
as files (damaged, mutated or random), and what reads them: the check against the
camera's picture, the geofence's distances, the wander controller and the follower.

A file is either refused in one line (CamservoError) or gives a drawing whose every use
answers with finite numbers and commands within their limits."""

from __future__ import annotations

import json
import math

from hypothesis import given
from hypothesis import strategies as st

from camservo.config import load_json
from camservo.control.config import FollowerConfig
from camservo.control.follower import PathFollower
from camservo.control.path import ImagePath, distance_to_path_px
from camservo.geometry import check_drawing
from camservo.spin.schema import RotationCalibration
from camservo.types import Box, RobotPose
from camservo.wander.controller import WanderConfig, WanderController
from camservo.wander.geofence import Geofence
from fuzz.kit import damaged_bytes, fuzz, json_values, mutated, refused_or_done

GEOFENCE = {
    "schema": "camservo.geofence",
    "version": 1,
    "image_wh": [160, 120],
    "polygon_px": [[20, 100], [140, 100], [120, 30], [40, 30]],
}
PATH = {
    "schema": "camservo.path",
    "version": 1,
    "image_wh": [160, 120],
    "corners_px": [[30, 100], [130, 95], [110, 30], [40, 40]],
    "robot_size_px": 12.0,
    "leaving_px": [[128, 93], [108, 32]],
}
ROTATION = RotationCalibration(
    commanded_omega_radps=1.5,
    s_per_rad=0.7,
    s_per_rad_std=0.01,
    effective_omega_radps=1 / 0.7,
    per_spin_s_per_rad=[0.7],
)
points = st.tuples(st.floats(-50, 250), st.floats(-50, 200))
picture_wh = st.sampled_from([(160, 120), (320, 240), (120, 160), (1, 1)])


image_wh = st.sampled_from([(160, 120), (640, 480), (160, 120), (1, 1), (16384, 16384)])


@st.composite
def fences(draw):
    """A geofence as the page draws one: corners around a centre, in angle order (so
    mostly simple polygons), anywhere on a picture of some size."""
    w, h = draw(image_wh)
    n = draw(st.integers(3, 12))
    angles = sorted(draw(st.lists(st.floats(0, 2 * math.pi), min_size=n, max_size=n)))
    cu, cv = draw(st.floats(w / 4, 3 * w / 4)), draw(st.floats(h / 4, 3 * h / 4))
    room = min(cu, w - cu, cv, h - cv)  # radii that stay on the picture
    radii = draw(st.lists(st.floats(room / 4, room), min_size=n, max_size=n))
    polygon = [
        [cu + r * math.cos(a), cv - r * math.sin(a)] for a, r in zip(angles, radii, strict=True)
    ]
    return {**GEOFENCE, "image_wh": [w, h], "polygon_px": polygon}


@st.composite
def paths(draw):
    """A path as the page or the taped corners give one: corners on the picture, and
    maybe a leaving point per inner corner a few pixels from it."""
    w, h = draw(image_wh)
    corner = st.tuples(st.floats(0, w), st.floats(0, h)).map(list)
    corners = draw(st.lists(corner, min_size=2, max_size=8))
    doc = {**PATH, "image_wh": [w, h], "corners_px": corners}
    doc["robot_size_px"] = draw(st.none() | st.floats(1e-6, 1e4))
    if draw(st.booleans()):
        shift = st.floats(-5, 5)
        doc["leaving_px"] = [
            [min(max(u + draw(shift), 0), w), min(max(v + draw(shift), 0), h)]
            for u, v in corners[1:-1]
        ]
    else:
        del doc["leaving_px"]
    return doc


def as_file(valid: dict, drawn):
    """A drawing file's bytes: drawn as the page would (sometimes changed after), the
    valid one changed, its text damaged, or any JSON at all."""
    text = json.dumps(valid).encode()
    dump = lambda d: json.dumps(d).encode()  # noqa: E731
    return st.one_of(
        drawn.map(dump),
        drawn.flatmap(lambda d: mutated(d, max_changes=1)).map(dump),
        mutated(valid, max_changes=2).map(dump),
        damaged_bytes(text),
        json_values.map(dump),
    )


def box_at(u, v, half_px=6.0):
    return Box(u - half_px, v - half_px, u + half_px, v + half_px)


@fuzz(200)
@given(
    data=as_file(GEOFENCE, fences()),
    picture=picture_wh,
    at=st.lists(points, min_size=1, max_size=6),
)
def test_a_geofence_file_is_refused_in_one_line_or_keeps_its_promises(fuzz_dir, data, picture, at):
    path = fuzz_dir / "geofence.json"
    path.write_bytes(data)
    fence = refused_or_done(load_json, path, Geofence, "geofence")
    if fence is None:
        return
    refused_or_done(check_drawing, "geofence", path, fence.image_wh, fence.polygon_px, picture)
    assert all(math.isfinite(c) for c in fence.centroid_px)
    controller = WanderController(fence, ROTATION, WanderConfig())
    for k, (u, v) in enumerate(at):
        assert math.isfinite(fence.signed_distance_px(u, v))
        twist = controller.step(0.1 * k, box_at(u, v))
        assert abs(twist.v_mps) <= WanderConfig().v_mps
        assert abs(twist.omega_radps) <= ROTATION.commanded_omega_radps


@fuzz(200)
@given(data=as_file(PATH, paths()), picture=picture_wh, at=st.lists(points, min_size=1, max_size=6))
def test_a_path_file_is_refused_in_one_line_or_keeps_its_promises(fuzz_dir, data, picture, at):
    path = fuzz_dir / "path.json"
    path.write_bytes(data)
    drawn = refused_or_done(load_json, path, ImagePath, "path")
    if drawn is None:
        return
    refused_or_done(check_drawing, "path", path, drawn.image_wh, drawn.corners_px, picture)
    cfg = FollowerConfig()
    for compensate in (True, False):
        follower = PathFollower(
            drawn,
            cfg.model_copy(update={"compensate_projection": compensate}),
            drawn.robot_size_px,
        )
        for k, (u, v) in enumerate(at):
            assert math.isfinite(distance_to_path_px(drawn, u, v))
            twist = follower.step(RobotPose(u, v, 0.3 * k, box_at(u, v), 0.1 * k))
            assert abs(twist.v_mps) <= cfg.v_mps
            assert abs(twist.omega_radps) <= max(cfg.max_omega_radps, cfg.turn_omega_radps)
