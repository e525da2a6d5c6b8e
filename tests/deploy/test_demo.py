"""`camservo demo`'s set-up: its deployment config and its refusal to reuse a folder."""

import pytest

from camservo.deploy.demo import demo_config, run_demo
from camservo.errors import CamservoError


def test_demo_config_takes_the_room_robot_and_profile():
    cfg = demo_config("workshop", "husky", "default", seed=3)
    assert (cfg.sim.room, cfg.sim.robot, cfg.sim.seed) == ("workshop", "husky", 3)
    assert (cfg.sim.camera.width_px, cfg.sim.camera.height_px) == (640, 480)
    assert cfg.orient.min_steps == 450 and cfg.orient.test_minutes == 1.0
    assert cfg.orient.net.crop_px == 96  # the rest of the config stays the defaults


def test_demo_refuses_a_folder_with_files_and_an_unknown_profile(tmp_path):
    (tmp_path / "old.txt").write_text("keep me")
    with pytest.raises(CamservoError, match="not empty"):
        run_demo(tmp_path)
    assert (tmp_path / "old.txt").read_text() == "keep me"
    with pytest.raises(CamservoError, match="profile"):
        run_demo(tmp_path / "new", profile="huge")
