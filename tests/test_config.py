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
