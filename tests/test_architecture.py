"""Guards of the layering that DESIGN.md asks for."""

import ast
import inspect
from pathlib import Path

import pytest

import camservo
from camservo import layers

SRC = Path(camservo.__file__).parent
# Modules that may handle ground truth: the simulator, and the recording format that
# stores it on its own topic for evaluation.
TRUTH_ALLOWED = ("camservo.sim", "camservo.io.recording", "camservo.eval")


def _modules():
    for path in SRC.rglob("*.py"):
        rel = path.relative_to(SRC.parent).with_suffix("")
        name = ".".join(rel.parts).removesuffix(".__init__")
        yield name, ast.parse(path.read_text())


def _imports(tree):
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            yield from (a.name for a in node.names)
        elif isinstance(node, ast.ImportFrom) and node.module:
            yield node.module


def test_only_the_simulator_imports_pybullet():
    offenders = [
        name
        for name, tree in _modules()
        if not name.startswith("camservo.sim")
        and any(m.split(".")[0] in ("pybullet", "pybullet_data") for m in _imports(tree))
    ]
    assert offenders == []


def test_ground_truth_stays_with_simulation_and_evaluation():
    offenders = [
        name
        for name, tree in _modules()
        if not name.startswith(TRUTH_ALLOWED) and "camservo.truth" in set(_imports(tree))
    ]
    assert offenders == []


def test_modules_stay_small():
    long = {p.name: n for p in SRC.rglob("*.py") if (n := len(p.read_text().splitlines())) > 500}
    assert long == {}


def test_no_import_goes_up_a_layer_or_sideways():
    assert [f"{i.module}:{i.line} -> {i.target}" for i in layers.upward_imports(SRC)] == []


def test_no_modules_import_each_other_round():
    assert layers.import_cycles(SRC) == []


def test_every_package_has_its_layer():
    parts = {name.split(".")[1] for name, _ in _modules() if name.count(".")}
    assert parts - set(layers.RANK) == set()


def test_the_layer_check_catches_an_upward_and_a_sideways_import():
    up = layers.Import("camservo.io.camera", "camservo.sim.world", 1)
    sideways = layers.Import("camservo.detect.steps", "camservo.orient.model", 1)
    down = layers.Import("camservo.gui.steps", "camservo.control.step", 1)
    a_config = layers.Import("camservo.deployment", "camservo.gui.config", 1)
    assert layers.breaks_layering(up) and layers.breaks_layering(sideways)
    assert not layers.breaks_layering(down) and not layers.breaks_layering(a_config)


def test_config_modules_are_leaves():
    """Any layer may import a package's config, so a config imports only its own package
    and the shared modules."""
    offenders = [
        f"{name} -> {imp.target}"
        for name, tree in _modules()
        if name.endswith(".config") and name.count(".") == 2
        for imp in layers.camservo_imports(name, tree)
        if layers.part(imp.target) not in (layers.part(name), *layers.SHARED)
    ]
    assert offenders == []


@pytest.mark.parametrize(
    ("caller", "step"),
    [
        ("camservo.gui.steps", "camservo.spin.procedure:spin"),
        ("camservo.gui.steps", "camservo.wander.step:wander"),
        ("camservo.gui.steps", "camservo.control.step:follow"),
        ("camservo.deploy.demo", "camservo.spin.procedure:spin"),
        ("camservo.deploy.demo", "camservo.wander.step:wander"),
        ("camservo.sim.trials", "camservo.control.step:follow"),
    ],
)
def test_the_page_the_demo_and_the_trials_run_the_one_step_function(caller, step):
    import importlib

    module_name, name = step.split(":")
    assert getattr(importlib.import_module(caller), name) is getattr(
        importlib.import_module(module_name), name
    )


def test_the_demo_follows_through_the_trials():
    from camservo.deploy import demo

    assert "run_trial(" in inspect.getsource(demo._follow_run)


@pytest.mark.parametrize(
    ("command", "step"),
    [
        ("spin", "camservo.spin.procedure"),
        ("wander", "camservo.wander.step"),
        ("follow", "camservo.control.step"),
    ],
)
def test_the_cli_runs_the_one_step_function(tmp_path, monkeypatch, command, step):
    """The command, run in this process, reaches the step function with opened devices."""
    import importlib

    from typer.testing import CliRunner

    from camservo.cli.main import app
    from camservo.io.devices import Devices

    module = importlib.import_module(step)
    calls = []

    def stand_in(deploy, devices, options, events, **extra):
        calls.append((deploy.root, devices))
        return fake_results[command]

    class Summary:
        completed, interrupted = True, False

    fake_results = {"spin": None, "wander": None, "follow": Summary()}
    monkeypatch.setattr(module, command, stand_in)
    opened = []

    class FakeDevices(Devices):
        def close(self):
            opened.append("closed")

    import camservo.deploy.devices as devices_module

    monkeypatch.setattr(
        devices_module,
        "open_devices",
        lambda cfg, *a, **k: FakeDevices(None, None, None),
    )
    result = CliRunner().invoke(app, [command, "-d", str(tmp_path)])
    assert result.exit_code == 0, result.output
    assert calls and calls[0][0] == tmp_path and isinstance(calls[0][1], Devices)
    assert opened == ["closed"]  # the command closed what it opened
