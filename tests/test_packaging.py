"""pyproject.toml keeps the robot's install light: the base dependencies are the agent set
(`pip install "camservo[agent]"` on a Raspberry Pi), and everything heavy is in the
laptop extra, which the Makefile installs."""

import re
import tomllib
from pathlib import Path

import pytest
from packaging.requirements import Requirement
from packaging.specifiers import SpecifierSet
from packaging.utils import canonicalize_name

REPO = Path(__file__).resolve().parents[1]
PROJECT = tomllib.loads((REPO / "pyproject.toml").read_text())["project"]
EXTRAS = PROJECT["optional-dependencies"]
# Laptop-side distributions, by name or name prefix: none builds or belongs on the Pi.
HEAVY = ("torch", "torchvision", "pybullet", "matplotlib", "onnxruntime", "fastapi", "uvicorn")
HEAVY_PREFIXES = ("ultralytics", "opencv")


def names(requirements: list[str]) -> set[str]:
    return {canonicalize_name(Requirement(r).name) for r in requirements}


def is_heavy(name: str) -> bool:
    return name in HEAVY or name.startswith(HEAVY_PREFIXES)


def test_base_dependencies_are_the_agent_set_without_anything_heavy():
    base = names(PROJECT["dependencies"])
    assert {"eclipse-zenoh", "pyserial", "pydantic", "typer", "rich", "rosbags"} <= base
    assert sorted(n for n in base if is_heavy(n)) == []
    assert EXTRAS["agent"] == []  # extras only add: the agent set is the base


def test_laptop_extra_holds_every_heavy_dependency():
    laptop = names(EXTRAS["laptop"])
    assert set(HEAVY) <= laptop
    for prefix in HEAVY_PREFIXES:
        assert any(n.startswith(prefix) for n in laptop), prefix
    # Ultralytics' own build asks for opencv-python, which clashes with the headless cv2.
    assert "ultralytics" not in laptop and "opencv-python" not in laptop


def test_every_dependency_is_pinned_exactly():
    every = PROJECT["dependencies"] + [r for reqs in EXTRAS.values() for r in reqs]
    loose = [r for r in every if not re.fullmatch(r"==[^,*]+", str(Requirement(r).specifier))]
    assert loose == []


@pytest.mark.parametrize(
    ("python", "admitted"),
    [("3.10", False), ("3.11", True), ("3.12", True), ("3.13", True), ("3.14", False)],
)
def test_requires_python_admits_3_11_to_3_13(python, admitted):
    assert SpecifierSet(PROJECT["requires-python"]).contains(python) is admitted


def test_makefile_installs_torch_as_pinned_then_the_laptop_and_dev_extras():
    makefile = (REPO / "Makefile").read_text()
    pins = {Requirement(r).name: str(Requirement(r).specifier) for r in EXTRAS["laptop"]}
    torch_line = f"pip install --quiet torch{pins['torch']} torchvision{pins['torchvision']}"
    assert torch_line in makefile
    assert 'pip install --quiet -e ".[laptop,dev]"' in makefile
    assert makefile.index(torch_line) < makefile.index('-e ".[laptop,dev]"')
