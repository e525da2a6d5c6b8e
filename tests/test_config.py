import pytest

from camservo.config import load_config, write_config
from camservo.errors import CamservoError
from camservo.sim.config import SimConfig


def test_round_trip(tmp_path):
    cfg = SimConfig(room="workshop", robot="husky", seed=3)
    path = write_config(cfg, tmp_path / "sim.yaml")
    assert load_config(path, SimConfig) == cfg


@pytest.mark.parametrize(
    ("text", "match"),
    [
        ("room: nowhere\n", "room 'nowhere' does not exist"),
        ("rooom: office_1\n", "rooom: Extra inputs are not permitted"),
        ("camera: {width_px: -3}\n", "camera.width_px"),
        ("camera: {fps: .nan}\n", "camera.fps"),
        ("robot: /no/such.urdf\n", "does not exist"),
        ("room: [unclosed\n", "not valid YAML"),
        ("- just\n- a list\n", "must be a mapping"),
    ],
)
def test_bad_config_is_one_line_naming_file_and_key(tmp_path, text, match):
    path = tmp_path / "bad.yaml"
    path.write_text(text)
    with pytest.raises(CamservoError, match=match) as err:
        load_config(path, SimConfig)
    assert str(path) in str(err.value)
    assert "\n" not in str(err.value)


def test_missing_config(tmp_path):
    with pytest.raises(CamservoError, match="does not exist"):
        load_config(tmp_path / "nope.yaml", SimConfig)


# Found by tests/fuzz: PyYAML raises its scalars' own errors, and recurses.
@pytest.mark.parametrize(
    "text",
    [
        "seed: 2001-13-01\n",  # ValueError: month must be in 1..12
        "seed: 2001-02-30\n",  # ValueError: day is out of range for month
        "seed: !!int x\n",  # ValueError
        "seed: !!float x\n",  # ValueError
        "seed: !!timestamp x\n",  # AttributeError
        "camera: " + "[" * 1000 + "]" * 1000 + "\n",  # RecursionError
    ],
)
def test_yaml_that_pyyaml_cannot_build_is_one_line_in_load_config_and_section(tmp_path, text):
    from camservo.paths import DeploymentPaths

    path = tmp_path / "deployment.yaml"
    path.write_text(text)
    with pytest.raises(CamservoError, match="is not valid YAML") as err:
        load_config(path, SimConfig)
    assert "\n" not in str(err.value)
    with pytest.raises(CamservoError, match="is not valid YAML") as err:
        DeploymentPaths(tmp_path).section("sim", SimConfig)
    assert str(path) in str(err.value) and "\n" not in str(err.value)


def test_a_yaml_error_read_by_one_section_is_one_line(tmp_path):
    from camservo.paths import DeploymentPaths

    (tmp_path / "deployment.yaml").write_text("sim:\n  room: x\n   robot: y\n")
    with pytest.raises(CamservoError, match="is not valid YAML: mapping values") as err:
        DeploymentPaths(tmp_path).section("sim", SimConfig)
    assert "\n" not in str(err.value)


def test_anchors_that_repeat_a_list_a_billion_times_or_hold_themselves_are_quick(tmp_path):
    import time

    from camservo.deployment import DeploymentConfig

    laughs = "a: &a [x, x, x, x, x, x, x, x, x, x]\n" + "".join(
        f"{k}: &{k} [{', '.join(['*' + p] * 10)}]\n"
        for p, k in zip("abcdefghi", "bcdefghij", strict=True)
    )
    path = tmp_path / "deployment.yaml"
    for text, match in [(laughs, "a: Extra inputs"), ("sim: &s {camera: *s}\n", "sim.camera")]:
        path.write_text(text)
        t0 = time.monotonic()
        with pytest.raises(CamservoError, match=match):
            load_config(path, DeploymentConfig)
        assert time.monotonic() - t0 < 1.0
    path.write_text("gui: &g {deadman_s: 0.3}\nsafety: {stall_box_widths: 0}\nx: [*g, .nan]\n")
    with pytest.raises(CamservoError, match=r"x\[1\]: nan is not a finite number"):
        load_config(path, DeploymentConfig)


# Found by tests/fuzz: each of these built a simulator that rendered from a NaN camera or
# started the robot in (or beyond) a wall.
@pytest.mark.parametrize(
    ("text", "match"),
    [
        ("camera: {eye_m: [1, 1, 2], target_m: [1, 1, 2]}\n", "0 m apart, at least 0.1 m"),
        ("camera: {eye_m: [3, 3, 2.3], target_m: [3, 3, 0]}\n", "straight up or down"),
        ("room: empty_room\ncamera: {target_m: [3.0, 0.2, 5]}\n", "straight up or down"),
        ("start_xy_m: [0.0, -1.0]\n", r"start_xy_m \(0, -1\) is not on the floor of office_1"),
        ("room: workshop\nstart_xy_m: [13.5, 3]\n", r"x 0.6 to 13.4 m"),
    ],
)
def test_a_sim_config_without_a_picture_or_a_floor_to_start_on_is_refused(tmp_path, text, match):
    path = tmp_path / "sim.yaml"
    path.write_text(text)
    with pytest.raises(CamservoError, match=match) as err:
        load_config(path, SimConfig)
    assert "\n" not in str(err.value)


def test_a_sim_config_built_in_code_refuses_nan_and_seeds_numpy_cannot_take():
    from pydantic import ValidationError

    for bad in ({"seed": -1}, {"seed": 2**40}, {"start_yaw_deg": float("nan")}):
        with pytest.raises(ValidationError):
            SimConfig(**bad)
    assert SimConfig(start_xy_m=(0.6, 0.6), seed=2**32 - 1).seed == 2**32 - 1


def test_a_key_with_a_line_break_is_named_in_one_line(tmp_path):
    """Found by tests/fuzz: a path.json holding {"\\n": null} gave a two-line error."""
    from camservo.config import load_json
    from camservo.control.path import ImagePath

    path = tmp_path / "path.json"
    path.write_text('{"\\n": null, " x": 1}')
    with pytest.raises(CamservoError, match=r"'\\n': Extra inputs .*' x': Extra") as err:
        load_json(path, ImagePath, "path")
    assert "\n" not in str(err.value)
    (tmp_path / "sim.yaml").write_text('"a\\nb": .nan\n')
    with pytest.raises(CamservoError, match=r"'a\\nb': nan is not a finite number") as err:
        load_config(tmp_path / "sim.yaml", SimConfig)
    assert "\n" not in str(err.value)


def test_a_seed_written_as_a_float_is_held_to_the_same_bounds(tmp_path):
    """Found by tests/fuzz: wander.seed 4294967296.0 loaded (the schema took the float
    as an int), and the deployment.yaml written back from it could not be read."""
    from pydantic import ValidationError

    from camservo.deployment import DeploymentConfig
    from camservo.detect.config import DetectorTrainConfig
    from camservo.orient.config import OrientTrainConfig
    from camservo.wander.controller import WanderConfig

    path = tmp_path / "deployment.yaml"
    for seed in ("4294967296.0", "-1.0", ".nan"):
        path.write_text(f"wander: {{seed: {seed}}}\n")
        with pytest.raises(CamservoError, match=r"wander.seed: .* is not a seed"):
            load_config(path, DeploymentConfig)
    for model in (WanderConfig, DetectorTrainConfig, OrientTrainConfig):
        with pytest.raises(ValidationError):
            model(seed=2**32)
        assert model(seed=2**32 - 1).seed == 2**32 - 1
