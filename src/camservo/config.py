"""Loading and writing typed configuration as YAML, with one-line readable errors."""

from __future__ import annotations

import math
from pathlib import Path
from typing import Annotated, TypeVar

import yaml
from pydantic import BaseModel, ConfigDict, Field, ValidationError

from camservo.errors import CamservoError

M = TypeVar("M", bound=BaseModel)

SEED_MAX = 2**32 - 1
# np.random.seed, which Ultralytics and the simulator's textures call, takes 0..2**32 - 1;
# anything else is a traceback deep inside a step.
Seed = Annotated[int, Field(ge=0, le=SEED_MAX, description="random seed, 0 to 2**32 - 1")]
# A robot's name: a file name (its drawn path) and a word in a Zenoh key alike.
ROBOT_NAME = r"^[A-Za-z][A-Za-z0-9_]{0,31}$"


class ConfigModel(BaseModel):
    """The base of a settings block: unknown keys refused, values frozen, and every float
    finite. An infinite timeout or a NaN limit is no limit: it switches a safety stop off."""

    model_config = ConfigDict(extra="forbid", frozen=True, allow_inf_nan=False)


def _key(part: object) -> str:
    """A key of the place an error is at, as it reads in one line: quoted when it is
    empty, has spaces around it or holds a character that is not printable ("\n")."""
    text = str(part)
    return text if text and text.isprintable() and text.strip() == text else repr(text)


def check_numbers(data: object, where: str = "") -> None:
    """Raise ValueError naming the key of the first NaN or infinite number, or of a seed
    outside 0..2**32 - 1, anywhere in a config's raw mapping (lists and nested mappings too).

    Every section of deployment.yaml passes here, whatever base its schema has. A YAML
    anchor makes one list or mapping appear at many places (ten lists of ten aliases,
    nine deep, are 10**9 places in a few lines), or inside itself: each is checked once,
    where it first appears, so that no file makes this walk forever."""
    seen: set[int] = set()
    stack = [(where, data)]
    while stack:
        name, value = stack.pop()
        if isinstance(value, dict | list | tuple):
            if id(value) in seen:
                continue
            seen.add(id(value))
        if isinstance(value, dict):
            children = []
            for key, child in value.items():
                is_seed = str(key) == "seed" or str(key).endswith("_seed")
                child_name = f"{name}.{_key(key)}" if name else _key(key)
                # A float too: 4294967296.0 is the integer 4294967296 to a schema.
                number = isinstance(child, int | float) and not isinstance(child, bool)
                if is_seed and number and not 0 <= child <= SEED_MAX:
                    raise ValueError(f"{child_name}: {child} is not a seed (0 to {SEED_MAX})")
                children.append((child_name, child))
            stack.extend(reversed(children))  # the first key is checked first
        elif isinstance(value, list | tuple):
            stack.extend(reversed([(f"{name}[{k}]", child) for k, child in enumerate(value)]))
        elif isinstance(value, float) and not math.isfinite(value):
            raise ValueError(f"{name}: {value} is not a finite number")


def describe_validation_error(err: ValidationError) -> str:
    """One line: each error's place (keys joined by dots) and message."""
    parts = []
    for e in err.errors():
        where = ".".join(_key(x) for x in e["loc"])
        msg = " ".join(e["msg"].removeprefix("Value error, ").split())
        parts.append(f"{where}: {msg}" if where else msg)
    return "; ".join(parts)


# What PyYAML raises on text it cannot read: its own errors, and for some scalars the
# error of the Python type it builds (a date 2001-13-01, `!!int x`, `!!timestamp x`), or a
# RecursionError for nesting a few hundred deep.
_YAML_ERRORS = (yaml.YAMLError, ValueError, TypeError, AttributeError, RecursionError)


def read_yaml(path: Path, what: str = "config") -> object:
    """The data of a YAML file (None when empty); a file that cannot be read or is not
    YAML is one CamservoError line naming it."""
    try:
        text = Path(path).read_text()
    except (OSError, UnicodeDecodeError) as err:
        reason = getattr(err, "strerror", None) or str(err)
        raise CamservoError(f"{what} {str(path)!r} cannot be read: {reason}") from err
    try:
        return yaml.safe_load(text)
    except _YAML_ERRORS as err:
        first = str(err).strip().splitlines()[0] if str(err).strip() else type(err).__name__
        raise CamservoError(f"{what} {str(path)!r} is not valid YAML: {first}") from err


def load_config(path: Path, model: type[M]) -> M:
    """Read a YAML file into a pydantic model; any problem is one CamservoError line."""
    path = Path(path)
    if not path.is_file():
        raise CamservoError(f"config {str(path)!r} does not exist")
    data = read_yaml(path) or {}
    if not isinstance(data, dict):
        raise CamservoError(f"config {str(path)!r} must be a mapping of keys to values")
    try:
        check_numbers(data)
    except ValueError as err:
        raise CamservoError(f"config {str(path)!r}: {err}") from err
    try:
        return model.model_validate(data)
    except ValidationError as err:
        raise CamservoError(f"config {str(path)!r}: {describe_validation_error(err)}") from err


def write_config(config: BaseModel, path: Path) -> Path:
    """Write the fully resolved config, so a run folder says exactly how it was made."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(yaml.safe_dump(config.model_dump(mode="json"), sort_keys=False))
    return path


def load_json(path: Path, model: type[M], what: str) -> M:
    """Read a JSON file into a pydantic model; any problem is one CamservoError line.

    what: how the file is named to the user ("annotations", "labels", ...).
    """
    path = Path(path)
    if not path.is_file():
        raise CamservoError(f"{what} {str(path)!r} does not exist")
    try:
        text = path.read_text()
    except (OSError, UnicodeDecodeError) as err:
        raise CamservoError(f"{what} {str(path)!r} cannot be read: {err}") from err
    try:
        return model.model_validate_json(text)
    except ValidationError as err:
        if any(e["type"] == "json_invalid" for e in err.errors()):
            raise CamservoError(f"{what} {str(path)!r} is not valid JSON") from err
        raise CamservoError(f"{what} {str(path)!r}: {describe_validation_error(err)}") from err


def write_json(model: BaseModel, path: Path) -> Path:
    """Write a model as JSON atomically: a crash mid-write leaves the old file intact."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".{path.name}.tmp")
    tmp.write_text(model.model_dump_json(indent=1, by_alias=True))
    tmp.replace(path)
    return path
