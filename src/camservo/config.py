"""Loading and writing typed configuration as YAML, with one-line readable errors."""

from __future__ import annotations

from pathlib import Path
from typing import TypeVar

import yaml
from pydantic import BaseModel, ValidationError

from camservo.errors import CamservoError

M = TypeVar("M", bound=BaseModel)


def describe_validation_error(err: ValidationError) -> str:
    parts = []
    for e in err.errors():
        where = ".".join(str(x) for x in e["loc"]) or "(top level)"
        msg = e["msg"].removeprefix("Value error, ")
        parts.append(f"{where}: {msg}")
    return "; ".join(parts)


def load_config(path: Path, model: type[M]) -> M:
    """Read a YAML file into a pydantic model; any problem is one CamservoError line."""
    path = Path(path)
    if not path.is_file():
        raise CamservoError(f"config {str(path)!r} does not exist")
    try:
        data = yaml.safe_load(path.read_text()) or {}
    except (yaml.YAMLError, UnicodeDecodeError) as err:
        first = str(err).splitlines()[0] if str(err) else type(err).__name__
        raise CamservoError(f"config {str(path)!r} is not valid YAML: {first}") from err
    if not isinstance(data, dict):
        raise CamservoError(f"config {str(path)!r} must be a mapping of keys to values")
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
