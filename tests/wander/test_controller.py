import math

import numpy as np
import pytest

from camservo.orient.labels import N_SECTORS as SECTORS
from camservo.spin.schema import RotationCalibration
from camservo.types import Box, Twist
from camservo.wander.controller import WanderConfig, WanderController
from camservo.wander.geofence import Geofence

FENCE = Geofence(image_wh=(640, 480), polygon_px=[(100, 100), (540, 100), (540, 400), (100, 400)])
ROTATION = RotationCalibration(
    commanded_omega_radps=1.5,
    s_per_rad=0.8,
    s_per_rad_std=0.0,
    effective_omega_radps=1.25,
    per_spin_s_per_rad=[0.8],
)


def box_at(u, v, size=20):
    """A box whose bottom centre is (u, v)."""
    return Box(u - size / 2, v - size, u + size / 2, v)


def test_drives_straight_inside_then_turns_open_loop_at_the_fence():
    cfg = WanderConfig(grace_s=0.0, seed=3, steer_to_coverage=False)
    ctl = WanderController(FENCE, ROTATION, cfg)
    t, u = 0.0, 300.0
    while True:
        cmd = ctl.step(t, box_at(u, 250))
        if cmd.omega_radps != 0.0:
            break
        assert cmd == Twist(0.25, 0.0)
        t, u = t + 0.1, u + 10.0  # moving right, toward the fence at u = 540
    assert u > 540 - 0.5 * 20 - 10  # within half a box width of the edge
    # The turn lasts angle * seconds-per-radian at the commanded rate.
    assert abs(cmd.omega_radps) == pytest.approx(1.5)
    turn = ctl.turn
    angle = (turn.until_s - t) / ROTATION.s_per_rad
    assert math.radians(30) < angle < math.radians(330)
    # Heading was known (moving right, phi = 0): it turns toward the inside (phi near pi).
    assert abs(angle - math.pi) < 1.0 + 1e-6
    while t < turn.until_s - 1e-9:
        assert ctl.step(t, box_at(u, 250)).omega_radps == cmd.omega_radps
        t += 0.1
    assert ctl.step(t + 0.1, box_at(u, 250)) == Twist(0.25, 0.0)


def test_short_misses_carry_on_and_a_long_one_stops():
    ctl = WanderController(FENCE, ROTATION, WanderConfig(blind_timeout_s=0.5))
    assert ctl.step(0.0, box_at(300, 250)) == Twist(0.25, 0.0)
    assert ctl.step(0.3, None) == Twist(0.25, 0.0)
    assert ctl.step(0.6, None) == Twist(0.0, 0.0)
    assert ctl.mode == "blind" and ctl.blind_stops == 1
    assert ctl.step(0.7, None) == Twist(0.0, 0.0)
    assert ctl.blind_stops == 1
    assert ctl.step(0.8, box_at(300, 250)) == Twist(0.25, 0.0)


def test_never_detected_means_never_moving():
    ctl = WanderController(FENCE, ROTATION, WanderConfig())
    assert ctl.step(0.0, None) == Twist(0.0, 0.0)


def test_outside_and_moving_out_turns_toward_the_centre():
    ctl = WanderController(FENCE, ROTATION, WanderConfig(grace_s=60.0, motion_window_s=0.5))
    t, v = 0.0, 380.0
    cmd = Twist(0.25, 0.0)
    while cmd.omega_radps == 0.0 and t < 5.0:
        cmd = ctl.step(t, box_at(320, v))
        t, v = t + 0.1, v + 8.0  # moving down the image, out through the bottom edge
    assert ctl.mode == "turn" and ctl.turn.then == "returning"
    # Heading 3pi/2 (down), centre is up (pi/2): a half turn.
    angle = (ctl.turn.until_s - (t - 0.1)) / ROTATION.s_per_rad
    assert angle == pytest.approx(math.pi, abs=0.1)


def test_a_box_that_stays_put_while_driving_stops_the_robot_until_it_is_found_elsewhere():
    """A latched false box (office_2's chair back) must not drive the robot on and on."""
    ctl = WanderController(FENCE, ROTATION, WanderConfig(stall_s=2.0, stall_box_widths=0.05))
    t = 0.0
    while t < 1.95:
        assert ctl.step(t, box_at(300.0 + 0.2 * (t > 1), 250)) == Twist(0.25, 0.0)
        t += 0.1
    assert ctl.step(2.0, box_at(300.3, 250)) == Twist(0.0, 0.0)  # 2 s, moved < 1 px
    assert ctl.mode == "stalled" and ctl.stall_stops == 1
    assert ctl.step(2.1, None) == Twist(0.0, 0.0)  # a miss is no reason to drive on
    assert ctl.step(5.0, None) == Twist(0.0, 0.0)
    assert ctl.step(6.0, box_at(305, 250)) == Twist(0.0, 0.0)  # the same box, a little off
    assert ctl.step(6.1, box_at(200, 300)) == Twist(0.25, 0.0)  # found elsewhere: on again
    assert ctl.stall_stops == 1


def test_a_slowly_moving_box_is_no_stall():
    ctl = WanderController(FENCE, ROTATION, WanderConfig(stall_s=2.0, stall_box_widths=0.05))
    for k in range(60):  # 6 s at 0.15 px a frame: 3 px in 2 s against a limit of 1 px
        assert ctl.step(0.1 * k, box_at(300 + 0.15 * k, 250)) == Twist(0.25, 0.0)
    assert ctl.stall_stops == 0


def drive_right_to_the_fence(ctl: WanderController) -> tuple[float, float, Twist]:
    t, u = 0.0, 300.0
    while (cmd := ctl.step(t, box_at(u, 250))).omega_radps == 0.0:
        t, u = t + 0.1, u + 10.0
    return t, u, cmd


@pytest.mark.parametrize("empty_sector", [3, 5, 7])
def test_the_turn_at_the_fence_aims_at_the_heading_driven_least(empty_sector):
    ctl = WanderController(FENCE, ROTATION, WanderConfig(grace_s=0.0, seed=1))
    ctl.coverage.per_sector[:] = 1000.0
    ctl.coverage.per_sector[empty_sector] = 0.0
    t, _, cmd = drive_right_to_the_fence(ctl)
    angle = math.copysign((ctl.turn.until_s - t) / ROTATION.s_per_rad, cmd.omega_radps)
    heading_after = math.degrees(angle) % 360.0  # it drove right: heading 0 before the turn
    assert heading_after // (360 / SECTORS) == empty_sector


def test_the_turn_aims_at_the_place_driven_least():
    ctl = WanderController(FENCE, ROTATION, WanderConfig(grace_s=0.0, seed=2))
    memory = ctl.coverage
    memory.per_cell[:] = 1000.0
    memory.per_cell[0, 3] = 0.0  # left, bottom: u in 100..210, v in 325..400
    for seed in range(5):
        u, v = memory.target(500.0, 150.0, 10.0, np.random.default_rng(seed))
        assert 100 <= u < 210 and 325 <= v <= 400


def test_straight_driving_is_counted_per_sector_and_turns_are_not():
    ctl = WanderController(FENCE, ROTATION, WanderConfig(grace_s=0.0, seed=1))
    drive_right_to_the_fence(ctl)
    counts = ctl.coverage.per_sector
    assert counts[0] > 0 and counts.sum() == counts[0]  # all of it heading right
    assert ctl.coverage.per_cell.sum() == counts.sum()


def test_a_steered_turn_that_missed_its_aim_turns_again_by_the_difference():
    ctl = WanderController(FENCE, ROTATION, WanderConfig(seed=1))
    t, u, _ = drive_right_to_the_fence(ctl)
    aim, turned = ctl.aim.heading_rad, ctl.aim.turn_rad  # it drove right: heading 0
    while ctl.step(t, box_at(u, 250)).omega_radps != 0.0:
        t += 0.1
    # It comes out of the turn 40 degrees off its aim, on the side that leads further in.
    miss = math.radians(40) * (1 if math.cos(aim + 0.7) < math.cos(aim - 0.7) else -1)
    actual, v = aim + miss, 250.0
    while (cmd := ctl.step(t, box_at(u, v))).omega_radps == 0.0:
        t, u, v = t + 0.1, u + 3 * math.cos(actual), v - 3 * math.sin(actual)
        assert t < 100
    angle = math.copysign((ctl.turn.until_s - t) / ROTATION.s_per_rad, cmd.omega_radps)
    # The turn showed as turned + miss in the picture: the correction scales by that.
    gain = (turned + miss) / turned
    assert angle == pytest.approx(-miss / gain, abs=math.radians(3))
    assert ctl.aim.retries == 1


def test_a_far_slow_box_still_tells_the_heading():
    # 3 px a second on a 12 px box: a quarter of its size, over the 0.15 box-size threshold.
    ctl = WanderController(FENCE, ROTATION, WanderConfig(grace_s=0.0))
    for i in range(12):
        ctl.step(0.1 * i, box_at(300.0, 250.0 - 0.3 * i, size=12))
    heading, _ = ctl._motion()
    assert heading == pytest.approx(math.pi / 2)


def drive_right(ctl, t=0.0, u=250.0, steps=12):
    """Straight ahead to the right (image heading 0), inside the fence."""
    for _ in range(steps):
        ctl.step(t, box_at(u, 250))
        t, u = t + 0.1, u + 5.0
    return t, u


def test_turn_away_aims_inside_the_fence_and_well_away_from_every_robot_near():
    from camservo.angles import angle_diff, image_heading

    for seed in range(5):
        ctl = WanderController(FENCE, ROTATION, WanderConfig(seed=seed, grace_s=0.0))
        t, u = drive_right(ctl)
        assert ctl.heading_from_motion() == pytest.approx(0.0, abs=1e-6)
        other, aside = box_at(u + 40, 250), box_at(u + 15, 224)  # ahead; ahead, aside
        cmd = ctl.turn_away(t, box_at(u, 250), [other, aside], 0.0)
        assert cmd.v_mps == 0.0 and ctl.mode == "turn"
        turned = math.copysign((ctl.turn.until_s - t) / ROTATION.s_per_rad, cmd.omega_radps)
        for o in (other, aside):  # well away from both
            toward = image_heading(u, 250, *o.bottom_centre_px)
            assert abs(float(angle_diff(turned, toward))) >= math.radians(120) - 1e-6
        # The new heading points at a place inside: a few box sizes along it is inside.
        assert FENCE.contains(u + 60 * math.cos(turned), 250 + 60 * math.sin(turned))


def test_restart_forgets_the_motion_before_a_hold_and_a_stall_stays():
    ctl = WanderController(FENCE, ROTATION, WanderConfig(grace_s=2.0))
    t, _ = drive_right(ctl)
    ctl.restart(t + 5.0)
    assert ctl.heading_from_motion() is None and ctl.mode == "straight"
    # At the fence it may turn at once, without driving grace_s out of it first.
    assert ctl.step(t + 5.1, box_at(535, 250)).omega_radps != 0.0
    ctl.mode = "stalled"
    ctl.restart(t + 9.0)
    assert ctl.mode == "stalled"


def test_outside_the_fence_and_heading_out_it_turns_back_toward_the_middle():
    ctl = WanderController(FENCE, ROTATION, WanderConfig(seed=1))
    outside = box_at(560, 250)  # right of the fence, u = 540
    assert ctl.leaving(outside, 0.0)  # heading right: out
    assert not ctl.leaving(outside, math.pi)  # heading left: back in
    assert not ctl.leaving(box_at(300, 250), 0.0)  # inside
    cmd = ctl.come_back(0.0, outside, 0.0)
    assert ctl.mode == "turn" and cmd.v_mps == 0.0 and ctl.turn.then == "returning"
