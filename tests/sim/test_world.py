import math
import time

import numpy as np
import pytest

from camservo.angles import angle_diff, image_heading, to_deg
from camservo.sim.config import CameraConfig
from camservo.sim.rooms import ROOMS
from camservo.types import Twist


@pytest.mark.parametrize("robot", ["turtlebot2", "husky", "longbot", "minibot"])
@pytest.mark.parametrize("room", list(ROOMS))
def test_every_room_renders_with_the_robot_visible(make_sim, room, robot):
    sim = make_sim(room=room, robot=robot, seed=1)
    index, render = sim.capture()
    truth = render.truth
    assert index == 0
    assert render.image_bgr.shape == (120, 160, 3)
    assert truth.box is not None, f"robot not visible in {room}"
    assert truth.visible_fraction > 0.5
    assert 3 <= truth.box.width_px <= 80
    # The robot's pixels are not the floor's: the scene really shows something there.
    u1, v1, u2, v2 = (int(x) for x in truth.box.xyxy_px)
    inside = render.image_bgr[v1:v2, u1:u2].reshape(-1, 3).mean(axis=0)
    below = render.image_bgr[min(v2 + 4, 119) :, u1:u2].reshape(-1, 3).mean(axis=0)
    assert np.abs(inside - below).max() > 10


@pytest.mark.parametrize("room", list(ROOMS))
def test_drive_area_lies_in_view(make_sim, room):
    sim = make_sim(room=room)
    x_lo, y_lo, x_hi, y_hi = ROOMS[room].drive_area
    corners = np.array([[x_lo, y_lo, 0], [x_hi, y_lo, 0], [x_hi, y_hi, 0], [x_lo, y_hi, 0]])
    uv, in_front = sim.camera.project(corners)
    assert in_front.all()
    assert (uv[:, 0] > 0).all() and (uv[:, 0] < 160).all()
    assert (uv[:, 1] > 0).all() and (uv[:, 1] < 120).all()


def test_ground_contact_projects_inside_the_true_box(make_sim):
    sim = make_sim(room="empty_room", camera=CameraConfig(width_px=320, height_px=240))
    _, render = sim.capture()
    uv, _ = sim.camera.project(np.array([[sim.state.x_m, sim.state.y_m, 0.0]]))
    box = render.truth.box
    assert box.u1 < uv[0, 0] < box.u2
    assert box.v1 < uv[0, 1] < box.v2 + 1


@pytest.mark.parametrize("yaw_deg", [45, 100, 280])
def test_straight_drive_box_vector_matches_true_image_heading(make_sim, yaw_deg):
    sim = make_sim(
        room="office_1",
        start_yaw_deg=yaw_deg,
        actors=False,
        camera=CameraConfig(width_px=640, height_px=480, fps=10),
    )
    sim.command(Twist(0.3, 0.0))  # held from frame 0 on; only the two frames compared render
    truths = {}
    for index in (10, 25):  # 1.5 s apart, once up to speed
        sim.advance_to(index * sim.frame_period_s)
        truths[index] = sim.render(index).truth
    first, last = truths[10], truths[25]
    (u1, v1), (u2, v2) = first.box.centre_px, last.box.centre_px
    err_deg = to_deg(angle_diff(image_heading(u1, v1, u2, v2), first.phi_image_rad))
    assert abs(err_deg) < 4.0


def test_true_image_heading_convention(make_sim):
    # The camera looks along +y, so driving along +x goes right (0) and +y goes up (pi/2).
    sim = make_sim(room="empty_room", start_yaw_deg=0)
    assert abs(angle_diff(sim.true_image_heading(), 0.0)) < 1e-6
    sim = make_sim(room="empty_room", start_yaw_deg=90)
    assert abs(angle_diff(sim.true_image_heading(), math.pi / 2)) < 1e-6


def _frames(sim, n):
    out = []
    for i in range(n):
        sim.command(Twist(0.4, 0.8 if i % 4 < 2 else -0.5))
        out.append(sim.capture()[1])
    return out


def test_fixed_seed_gives_the_same_frames_twice(make_sim):
    noisy = CameraConfig(width_px=160, height_px=120, fps=10, noise_std_dn=3, jpeg_quality=80)
    a = _frames(make_sim(room="office_2", seed=7, camera=noisy), 6)
    b = _frames(make_sim(room="office_2", seed=7, camera=noisy), 6)
    c = _frames(make_sim(room="office_2", seed=8, camera=noisy), 6)
    for ra, rb in zip(a, b, strict=True):
        np.testing.assert_array_equal(ra.image_bgr, rb.image_bgr)
        assert ra.truth == rb.truth
    assert any(not np.array_equal(ra.image_bgr, rc.image_bgr) for ra, rc in zip(a, c, strict=True))


def test_robot_out_of_view_has_no_box(make_sim):
    # Behind the camera, next to the near wall.
    sim = make_sim(room="office_1", start_xy_m=(3.5, 0.6))
    truth = sim.capture()[1].truth
    assert truth.box is None
    assert truth.visible_fraction == 0.0


def test_robot_cut_by_the_image_edge_is_partly_visible(make_sim):
    sim = make_sim(room="empty_room", start_xy_m=(3.0, 3.2), start_yaw_deg=0)
    full = sim.capture()[1].truth
    # Find where the image's right edge crosses the floor at this depth, and sit on it.
    uv, _ = sim.camera.project(np.array([[3.0, 3.2, 0.0], [4.0, 3.2, 0.0]]))
    metres_per_px = 1.0 / (uv[1, 0] - uv[0, 0])
    x_edge = 3.0 + (160 - uv[0, 0]) * metres_per_px
    sim = make_sim(room="empty_room", start_xy_m=(x_edge, 3.2), start_yaw_deg=0)
    cut = sim.capture()[1].truth
    assert full.visible_fraction > 0.9
    assert 0.2 < cut.visible_fraction < 0.8
    assert cut.box.u2 == 160


def test_actor_occludes_the_robot(make_sim):
    sim = make_sim(room="office_1", start_xy_m=(3.5, 5.0))
    fractions = []
    for _ in range(120):  # 12 s: the actor crosses the room in front of the robot
        fractions.append(sim.capture()[1].truth.visible_fraction)
        if max(fractions) > 0.9 and min(fractions) < 0.6:
            break  # seen, then hidden: no need to watch the rest of the crossing
    assert max(fractions) > 0.9
    assert min(fractions) < 0.6


def test_walls_stop_the_robot(make_sim):
    sim = make_sim(room="empty_room", start_xy_m=(3.0, 5.8), start_yaw_deg=90)
    for _ in range(30):
        sim.command(Twist(0.7, 0.0))
        sim.capture()
    assert sim.state.y_m <= ROOMS["empty_room"].size_y_m - 0.6 + 1e-9


def test_realtime_clock_follows_the_wall_clock(make_sim):
    sim = make_sim(
        room="empty_room", clock="realtime", camera=CameraConfig(width_px=64, height_px=48, fps=20)
    )
    t0 = time.monotonic()
    indexes = [sim.capture()[0] for _ in range(6)]
    elapsed = time.monotonic() - t0
    assert indexes == sorted(set(indexes))
    # Six frames at 20 fps take at least five periods of real time.
    assert elapsed >= 5 * 0.05 - 0.01
    assert sim.t_s == pytest.approx(indexes[-1] * 0.05)


def test_realtime_clock_skips_frames_it_could_not_render(make_sim):
    sim = make_sim(
        room="office_1", clock="realtime", camera=CameraConfig(width_px=320, height_px=240, fps=200)
    )
    indexes = [sim.capture()[0] for _ in range(5)]
    # 320x240 takes longer than 5 ms to render here: gaps in the index are dropped frames.
    assert indexes[-1] - indexes[0] > 4
