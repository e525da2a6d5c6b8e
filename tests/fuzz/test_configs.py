"""Fuzz the YAML configs a person edits: deployment.yaml (whole, and each section as a
step reads it alone), the simulator's config file (`sim record/serve --config`) and a
drive file (`sim record --drive FILE.yaml`).

A file is refused in one line (CamservoError), or gives a config whose every number is
finite, which writes back as the step writes it and reads back the same."""

from __future__ import annotations

import math

import numpy as np
import pytest
import yaml
from hypothesis import given
from hypothesis import strategies as st

from camservo.cli.sim import resolve_config
from camservo.config import load_config, write_config
from camservo.deployment import Deployment, DeploymentConfig
from camservo.sim.config import SimConfig
from camservo.sim.drive import make_drive
from camservo.sim.motion import UnicycleState
from fuzz.kit import SPECIAL_TEXT, damaged_bytes, fuzz, json_values, mutated, refused_or_done

DEFAULTS = DeploymentConfig().model_dump(mode="json")
SECTIONS = {name: field.annotation for name, field in DeploymentConfig.model_fields.items()}
SIM_DEFAULTS = SimConfig().model_dump(mode="json")
DRIVE = {"segments": [{"v_mps": 0.2, "omega_radps": 0.0, "seconds": 2.0}, {"seconds": 1.0}]}

# What YAML itself can say that JSON cannot: dates, tags, anchors, recursion, nesting.
YAML_ODDITIES = [
    "2001-13-01",
    "2001-02-30",
    "2001-02-03 25:61:00",
    "!!int x",
    "!!int 0x",
    "!!float x",
    "!!timestamp x",
    "!!binary '@@@'",
    "!!set {a, b}",
    "!!omap [a: 1]",
    "!!python/object:os.system x",
    "!!str",
    "&a [*a]",
    "&a {k: *a}",
    "*undefined",
    ".nan",
    "-.inf",
    "0x_",
    "1_000",
    "0o19",
    "~",
    "[" * 300 + "]" * 300,
    "{a: " * 200 + "1" + "}" * 200,
]
LAUGHS = "a: &a [x, x, x, x, x, x, x, x, x, x]\n" + "".join(
    f"{k}: &{k} [{', '.join(['*' + p] * 10)}]\n"
    for p, k in zip("abcdefghi", "bcdefghij", strict=True)
)


def yaml_text(valid: dict):
    """A config file's text: the valid one changed, damaged, odd YAML put in, any text."""
    text = yaml.safe_dump(valid, sort_keys=False)
    dump = lambda d: yaml.safe_dump(d, sort_keys=False).encode()  # noqa: E731
    odd_at = st.tuples(st.integers(0, len(text)), st.sampled_from(YAML_ODDITIES))
    return st.one_of(
        st.just(text.encode()),
        mutated(valid, max_changes=1).map(dump),
        mutated(valid, max_changes=4).map(dump),
        damaged_bytes(text.encode()),
        odd_at.map(lambda p: (text[: p[0]] + p[1] + text[p[0] :]).encode()),
        st.sampled_from(YAML_ODDITIES).map(lambda odd: f"sim:\n  camera: {odd}\n".encode()),
        st.just(LAUGHS.encode()),
        json_values.map(dump),
        st.text(max_size=60).map(str.encode),
    )


def finite_numbers(data) -> bool:
    if isinstance(data, dict):
        return all(finite_numbers(v) for v in data.values())
    if isinstance(data, list | tuple):
        return all(finite_numbers(v) for v in data)
    return not isinstance(data, float) or math.isfinite(data)


@pytest.mark.slow  # about 4 s: make test runs it, make test-fast does not
@fuzz(200)
@given(data=yaml_text(DEFAULTS), name=st.sampled_from(sorted(SECTIONS)))
def test_deployment_yaml_is_refused_in_one_line_or_round_trips(fuzz_dir, data, name):
    deploy = Deployment(fuzz_dir / "deploy")
    deploy.root.mkdir(exist_ok=True)
    deploy.config_path.write_bytes(data)
    cfg = refused_or_done(deploy.load_config)
    section = refused_or_done(deploy.section, name, SECTIONS[name])
    if section is not None:
        assert finite_numbers(section.model_dump())
    if cfg is None:
        return
    assert finite_numbers(cfg.model_dump())
    deploy.save_config(cfg)
    assert deploy.load_config() == cfg


@fuzz(150)
@given(
    data=yaml_text(SIM_DEFAULTS),
    room=st.none() | st.sampled_from(["office_1", "workshop", "nowhere", *SPECIAL_TEXT]),
    robot=st.none() | st.sampled_from(["husky", "x.urdf", "/dev/null.urdf", *SPECIAL_TEXT]),
    seed=st.none() | st.integers(-(2**70), 2**70),
)
def test_a_sim_config_file_is_refused_in_one_line_or_round_trips(fuzz_dir, data, room, robot, seed):
    path = fuzz_dir / "sim.yaml"
    path.write_bytes(data)
    cfg = refused_or_done(load_config, path, SimConfig)
    refused_or_done(resolve_config, path, room, robot, seed)
    if cfg is None:
        return
    assert finite_numbers(cfg.model_dump())
    write_config(cfg, path)
    assert load_config(path, SimConfig) == cfg


@fuzz(100)
@given(data=yaml_text(DRIVE), at_s=st.lists(st.floats(0, 100), max_size=5))
def test_a_drive_file_is_refused_in_one_line_or_drives_with_finite_commands(fuzz_dir, data, at_s):
    path = fuzz_dir / "drive.yaml"
    path.write_bytes(data)
    drive = refused_or_done(make_drive, str(path), (0.0, 0.0, 4.0, 4.0), 0)
    if drive is None:
        return
    for t_s in at_s:
        twist = drive(t_s, UnicycleState(1.0, 1.0, 0.0))
        assert math.isfinite(twist.v_mps) and math.isfinite(twist.omega_radps)


@st.composite
def sim_settings(draw):
    """A simulator section as a person would write one: another camera pose, another
    start, any room; the picture kept small so that a case renders in milliseconds."""
    doc = {
        "room": draw(st.sampled_from(["office_1", "workshop", "empty_room"])),
        "actors": False,
        "lighting_drift": False,
        "camera": {"width_px": 32, "height_px": 24},
    }
    metres = st.floats(-30, 30)
    if draw(st.booleans()):
        doc["camera"]["eye_m"] = draw(st.tuples(metres, metres, metres))
    if draw(st.booleans()):
        doc["camera"]["target_m"] = draw(st.tuples(metres, metres, metres))
    if draw(st.booleans()):
        doc["start_xy_m"] = draw(st.tuples(metres, metres))
    doc["start_yaw_deg"] = draw(st.none() | st.floats(-1e6, 1e6))
    return yaml.safe_dump(doc).encode()


@fuzz(25)
@given(data=sim_settings())
def test_a_sim_config_is_refused_in_one_line_or_renders_a_finite_truth(fuzz_dir, data):
    from camservo.sim.world import Simulation

    path = fuzz_dir / "sim_world.yaml"
    path.write_bytes(data)
    cfg = refused_or_done(load_config, path, SimConfig)
    if cfg is None:
        return
    with Simulation(cfg) as sim:
        assert np.all(np.isfinite(sim.camera.view))
        x_lo, y_lo, x_hi, y_hi = (0.0, 0.0, sim.room.size_x_m, sim.room.size_y_m)
        assert x_lo <= sim.state.x_m <= x_hi and y_lo <= sim.state.y_m <= y_hi
        _, render = sim.capture()
    truth = render.truth
    assert all(math.isfinite(x) for x in (truth.x_m, truth.y_m, truth.phi_image_rad))
