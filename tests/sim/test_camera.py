import math

import numpy as np
import pytest

from camservo.sim.camera import PinholeCamera


def camera(k1=0.0):
    return PinholeCamera(640, 480, math.radians(60), (0.0, 0.0, 2.3), (0.0, 3.0, 0.0), k1=k1)


def test_target_projects_to_image_centre():
    uv, in_front = camera().project(np.array([[0.0, 3.0, 0.0]]))
    assert in_front[0]
    assert uv[0] == pytest.approx((320.0, 240.0), abs=1e-6)


def test_right_of_camera_is_right_in_image_and_far_is_up():
    uv, _ = camera().project(np.array([[0.5, 3.0, 0.0], [0.0, 4.0, 0.0]]))
    assert uv[0, 0] > 320
    assert uv[1, 1] < 240


def test_horizontal_field_of_view():
    cam = camera()
    # A point on the optical axis' horizontal plane at 30 degrees lands on the image edge.
    eye = np.array(cam.eye_m)
    fwd = np.array(cam.target_m) - eye
    fwd /= np.linalg.norm(fwd)
    right = np.cross(fwd, [0, 0, 1])
    right /= np.linalg.norm(right)
    p = eye + 5 * (fwd + math.tan(math.radians(30)) * right)
    uv, _ = cam.project(p[None])
    assert uv[0, 0] == pytest.approx(640.0, abs=1e-6)


def test_barrel_distortion_pulls_points_towards_centre_and_inverts():
    cam = camera(k1=0.1)
    uv_u = np.array([[600.0, 450.0], [320.0, 240.0], [100.0, 60.0]])
    uv_d = cam.distort_points(uv_u)
    assert np.linalg.norm(uv_d[0] - [320, 240]) < np.linalg.norm(uv_u[0] - [320, 240])
    assert uv_d[1] == pytest.approx(uv_u[1])
    # The image remap takes each distorted pixel back to its undistorted source.
    map_u, map_v = cam.distortion_maps
    u, v = (int(x) for x in np.floor(uv_d[0]))
    assert map_u[v, u] == pytest.approx(uv_u[0, 0] - 0.5 + (u + 0.5 - uv_d[0, 0]), abs=1.5)
    assert map_v[v, u] == pytest.approx(uv_u[0, 1] - 0.5 + (v + 0.5 - uv_d[0, 1]), abs=1.5)
