"""What a running step tells the world: progress, messages, each loop pass, its result.

Every step takes one `EventSink` (a callable) and reports through it, whatever calls it:
the CLI renders the events with rich, the operator's page shows them, a step in a child
process writes them as JSON lines (`to_json_line`) that the parent reads back
(`from_json_line`), and tests and benchmarks collect them. Nothing parses printed
progress bars.
"""

from __future__ import annotations

import functools
import json
import math
from collections.abc import Callable
from dataclasses import asdict, dataclass, field
from typing import Literal

from pydantic import ConfigDict, TypeAdapter, ValidationError

# How from_json_line checks an event's fields (pydantic reads it from each dataclass).
_AS_DECLARED = ConfigDict(extra="forbid", allow_inf_nan=False)


@dataclass(frozen=True)
class Progress:
    """`done` of `total` units of `what`; total None when it is not known."""

    __pydantic_config__ = _AS_DECLARED

    step: str
    what: str
    done: float
    total: float | None = None

    @property
    def fraction(self) -> float | None:
        if not self.total:
            return None
        return min(1.0, max(0.0, self.done / self.total))


@dataclass(frozen=True)
class Message:
    """A line for the operator; `level` warn for something they should act on."""

    __pydantic_config__ = _AS_DECLARED

    step: str
    text: str
    level: Literal["info", "warn"] = "info"


@dataclass(frozen=True)
class Loop:
    """One pass of a loop that drives the robot: what it saw and what it sent.

    box_xyxy_px, point_px (the point that stands for the robot) and phi_rad are None when
    the robot was not seen (phi_rad also when the step has no heading); frame_t_s is the
    capture time of the frame it answered."""

    __pydantic_config__ = _AS_DECLARED

    step: str
    t_s: float
    frame_t_s: float | None
    box_xyxy_px: tuple[float, float, float, float] | None
    point_px: tuple[float, float] | None
    detection_score: float | None
    phi_rad: float | None
    heading_confidence: float | None
    v_mps: float
    omega_radps: float
    mode: str
    reason: str | None = None
    target_px: tuple[float, float] | None = None
    phase: str = ""
    progress: float | None = None


@dataclass(frozen=True)
class Result:
    """A finished step's figures (JSON-safe values)."""

    __pydantic_config__ = _AS_DECLARED

    step: str
    figures: dict[str, object] = field(default_factory=dict)
    message: str = ""


Event = Progress | Message | Loop | Result
EventSink = Callable[[Event], None]
KINDS: dict[str, type] = {"progress": Progress, "message": Message, "loop": Loop, "result": Result}
_KIND_OF = {cls: name for name, cls in KINDS.items()}


def ignore(event: Event) -> None:
    """The sink of a caller that wants no events."""


def json_safe(value: object) -> object:
    """JSON has no NaN or infinity: they travel as null."""
    if isinstance(value, float) and not math.isfinite(value):
        return None
    if isinstance(value, dict):
        return {k: json_safe(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [json_safe(v) for v in value]
    return value


def to_json_line(event: Event) -> str:
    """One line of JSON: {"event": kind, ...fields}."""
    return json.dumps({"event": _KIND_OF[type(event)], **json_safe(asdict(event))})


def from_json_line(line: str) -> Event | None:
    """The event a line holds, or None for a line that is not one (other output).

    A line is an event when its fields are those its kind declares, of their types: a
    line a library printed in the child, or a damaged one, is no event rather than one
    that fails where it is read."""
    try:
        data = json.loads(line)
    except (ValueError, RecursionError):  # RecursionError: nested thousands deep
        return None
    if not isinstance(data, dict) or not isinstance(data.get("event"), str):
        return None
    cls = KINDS.get(data.pop("event"))
    if cls is None:
        return None
    try:
        return _adapter(cls).validate_python(data)
    except (ValidationError, RecursionError):
        return None


@functools.cache
def _adapter(cls: type) -> TypeAdapter:
    return TypeAdapter(cls)
