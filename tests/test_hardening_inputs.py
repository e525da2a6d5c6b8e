"""Bad inputs that would weaken safety or crash a step: deployment.yaml's numbers, drawings
made on another picture, and drawings too big to check (issue 24)."""

import math
import time

import numpy as np
import pytest
from matplotlib.path import Path as MplPath

from camservo.config import write_json
from camservo.control.config import FollowerConfig, SafetyConfig
from camservo.control.flip_gate import FlipGateConfig
from camservo.control.path import ImagePath
from camservo.control.step import FollowOptions, follow
from camservo.deployment import DeploymentConfig, open_deployment
from camservo.errors import CamservoError
from camservo.geometry import MAX_DRAWING_POINTS, check_drawing
from camservo.io.devices import Devices, TimedOperator
from camservo.io.zenoh_link import ZenohLinkConfig
from camservo.paths import DeploymentPaths
from camservo.spin.config import SpinConfig
from camservo.wander.controller import WanderConfig
from camservo.wander.geofence import Geofence, self_crossing
from camservo.wander.step import wander
from control.fakes import TopDownWorld, WorldCamera, WorldPerception, WorldRobot
from wander.kit import ROTATION


def load(tmp_path, text):
    (tmp_path / "deployment.yaml").write_text(text)
    return open_deployment(tmp_path).load_config()


def refused(tmp_path, text, match):
    with pytest.raises(CamservoError, match=match) as err:
        load(tmp_path, text)
    assert "deployment.yaml" in str(err.value) and "\n" not in str(err.value)


# --- 1. No config value switches a safety stop off, nor crashes a step ---------------


@pytest.mark.parametrize(
    ("text", "match"),
    [
        ("safety: {frame_timeout_s: .inf}\n", "safety.frame_timeout_s: inf is not a finite"),
        ("safety: {lost_timeout_s: 1.0e+9}\n", "safety.lost_timeout_s: Input should be less"),
        ("safety: {unsure_timeout_s: .nan}\n", "safety.unsure_timeout_s: nan is not a finite"),
        ("safety: {corridor_sizes: 1.0e+6}\n", "safety.corridor_sizes: Input should be less"),
        ("safety: {give_up_s: 1.0e+6}\n", "safety.give_up_s: Input should be less"),
        ("safety: {max_accel_mps2: 1.0e+9}\n", "safety.max_accel_mps2: Input should be less"),
        ("follow: {k_cross: 1.0e+6}\n", "follow.k_cross: Input should be less"),
        ("safety: {corridor_latch_s: .inf}\n", "safety.corridor_latch_s: inf is not a finite"),
        ("follow: {flip_gate: {gate_deg: 1000}}\n", "follow.flip_gate.gate_deg: Input should"),
        ("follow: {flip_gate: {confirm_s: .nan}}\n", "follow.flip_gate.confirm_s: nan is not"),
    ],
)
def test_safety_settings_are_finite_and_bounded(tmp_path, text, match):
    refused(tmp_path, text, match)


@pytest.mark.parametrize(
    "model",
    [SafetyConfig, FollowerConfig, FlipGateConfig, SpinConfig, FollowOptions, ZenohLinkConfig],
)
def test_every_number_of_the_safety_and_control_blocks_has_a_documented_maximum(model):
    for name, field in model.model_fields.items():
        if field.annotation not in (float, int):
            continue
        bounds = [m for m in field.metadata if hasattr(m, "le") or hasattr(m, "lt")]
        assert bounds, f"{model.__name__}.{name} has no maximum"
        assert field.description, f"{model.__name__}.{name} does not say why"
    first_float = next(n for n, f in model.model_fields.items() if f.annotation is float)
    with pytest.raises(ValueError, match="finite number"):
        model.model_validate({first_float: math.nan})


@pytest.mark.parametrize(
    ("text", "match"),
    [
        # Sections whose own schema lets NaN or infinity through: the deployment does not.
        ("orient: {lr: .nan}\n", "orient.lr: nan is not a finite number"),
        ("sim: {camera: {fps: .inf}}\n", "sim.camera.fps: inf is not a finite number"),
        ("wander: {grace_s: .inf}\n", "wander.grace_s: inf is not a finite number"),
        ("wander: {seed: -1}\n", r"wander.seed: -1 is not a seed \(0 to 4294967295\)"),
        ("sim: {seed: 4294967296}\n", "sim.seed: 4294967296 is not a seed"),
        ("detector: {seed: -5}\n", "detector.seed: -5 is not a seed"),
        ("orient: {seed: -1}\n", "orient.seed: -1 is not a seed"),
    ],
)
def test_nan_infinity_and_bad_seeds_are_refused_in_every_section(tmp_path, text, match):
    refused(tmp_path, text, match)


def test_a_section_read_alone_is_held_to_the_same_numbers(tmp_path):
    (tmp_path / "deployment.yaml").write_text("wander: {seed: -1, grace_s: 1.0}\n")
    with pytest.raises(CamservoError, match=r"wander\.seed: -1 is not a seed"):
        DeploymentPaths(tmp_path).section("wander", WanderConfig)


def test_a_deployment_built_in_code_is_held_to_them_too():
    with pytest.raises(ValueError, match=r"sim\.seed: -1 is not a seed"):
        DeploymentConfig.model_validate({"sim": {"seed": -1}})
    assert DeploymentConfig.model_validate({"sim": {"seed": 2**32 - 1}}).sim.seed == 2**32 - 1


# --- 2. A drawing for another picture is refused before the robot moves --------------

FENCE = Geofence(image_wh=(400, 400), polygon_px=[(10, 10), (390, 10), (390, 390), (10, 390)])
PATH = ImagePath(image_wh=(400, 400), corners_px=[(50, 200), (300, 200), (300, 60)])


class Perception(WorldPerception):
    def reset(self):
        pass


def test_wander_refuses_a_geofence_for_another_picture_naming_the_file(tmp_path):
    deploy = DeploymentPaths(tmp_path)
    write_json(ROTATION, deploy.rotation_calibration)
    write_json(FENCE, deploy.geofence)
    world = TopDownWorld(u=200.0, v=200.0)
    devices = Devices(WorldCamera(world, image_wh=(320, 240)), WorldRobot(world), TimedOperator(1))
    # No detector in this deployment: the drawing is checked before anything is loaded.
    with pytest.raises(CamservoError) as err:
        wander(deploy, devices, WanderConfig(minutes=0.1))
    message = str(err.value)
    assert str(deploy.geofence) in message and "\n" not in message
    assert "drawn on a 400x400 picture; the camera's is 320x240" in message
    assert not deploy.wander_recording.exists()
    assert world.sent and all(twist.is_zero for _, twist in world.sent)


def test_follow_refuses_a_path_for_another_picture_naming_the_file(tmp_path):
    deploy = DeploymentPaths(tmp_path)
    write_json(PATH, deploy.path_file)
    world = TopDownWorld()
    devices = Devices(WorldCamera(world, image_wh=(640, 480)), WorldRobot(world), TimedOperator(1))
    with pytest.raises(CamservoError) as err:
        follow(deploy, devices, FollowOptions(), perception=Perception(world))
    message = str(err.value)
    assert str(deploy.path_file) in message and "\n" not in message
    assert "drawn on a 400x400 picture; the camera's is 640x480" in message
    assert not (deploy.follow_dir / "recording").exists()
    assert all(twist.is_zero for _, twist in world.sent)


@pytest.mark.parametrize(
    ("drawn_wh", "points", "match"),
    [
        ((320, 240), [(10, 10), (300, 200)], None),
        ((640, 480), [(10, 10)], "was drawn on a 640x480 picture; the camera's is 320x240"),
        ((320, 240), [(10, 10), (330, 10)], r"point 1 \(330, 10\) lies outside the camera's"),
        ((320, 240), [(10, -1)], r"point 0 \(10, -1\) lies outside"),
    ],
)
def test_one_check_of_a_drawing_against_the_camera(drawn_wh, points, match):
    if match is None:
        check_drawing("path", "path.json", drawn_wh, points, (320, 240))
        return
    with pytest.raises(CamservoError, match=match) as err:
        check_drawing("path", "path.json", drawn_wh, points, (320, 240))
    assert "'path.json'" in str(err.value)


# --- 5. A drawing's size is bounded and its check is fast -----------------------------


def circle(n, wh=(640, 480)):
    t = np.linspace(0, 2 * np.pi, n, endpoint=False)
    return [(wh[0] / 2 + 200 * math.cos(a), wh[1] / 2 + 200 * math.sin(a)) for a in t]


def test_a_geofence_of_4000_points_is_refused_in_one_line_at_once(monkeypatch):
    # At once: on the count, before the self-crossing check, whose cost grows with it.
    import camservo.wander.geofence as geofence

    def not_reached(points):
        raise AssertionError("the crossing check ran on a polygon of too many points")

    monkeypatch.setattr(geofence, "self_crossing", not_reached)
    with pytest.raises(ValueError, match=f"4000 points, at most {MAX_DRAWING_POINTS}"):
        Geofence(image_wh=(640, 480), polygon_px=circle(4000))


def test_a_path_of_too_many_points_is_refused():
    corners = [(10 + 0.5 * k, 100) for k in range(MAX_DRAWING_POINTS + 1)]
    with pytest.raises(ValueError, match="at most"):
        ImagePath(image_wh=(640, 480), corners_px=corners)


def test_the_largest_geofence_allowed_validates_fast():
    start = time.perf_counter()
    Geofence(image_wh=(640, 480), polygon_px=circle(MAX_DRAWING_POINTS))
    assert time.perf_counter() - start < 0.5
    start = time.perf_counter()
    assert self_crossing(circle(4000)) is None  # the crossing test alone, past the bound
    assert time.perf_counter() - start < 2.0


def _crossing_by_matplotlib(points):
    n = len(points)
    edges = [MplPath([points[i], points[(i + 1) % n]]) for i in range(n)]
    for i in range(n):
        for j in range(i + 2, n - (i == 0)):
            if edges[i].intersects_path(edges[j], filled=False):
                return i, j
    return None


def test_the_crossing_check_agrees_with_matplotlibs_segment_test():
    rng = np.random.default_rng(7)
    for trial in range(400):
        n = int(rng.integers(3, 12))
        # Whole pixels give touching and collinear edges; fractions give proper crossings.
        pts = rng.integers(0, 8, (n, 2)) if trial % 2 else rng.uniform(0, 100, (n, 2))
        points = [tuple(map(float, p)) for p in pts]
        if len(set(points)) < n:
            continue  # a repeated corner is a zero-length edge, which matplotlib skips
        assert self_crossing(points) == _crossing_by_matplotlib(points), points
