"""Fuzz the JSON lines a step in a child process writes and the page reads back
(`camservo.events.from_json_line`): a line is an event with the fields its kind
declares, of their types, or None (any other output, a library's print); never an
exception, which would end the thread reading the child."""

from __future__ import annotations

import dataclasses
import json
import math
import typing

from hypothesis import given
from hypothesis import strategies as st

from camservo.events import KINDS, Loop, Message, Progress, Result, from_json_line, to_json_line
from fuzz.kit import fuzz, json_values, mutated

EVENTS = [
    Progress("wander", "minutes", 1.5, 45.0),
    Message("spin", "place the robot", "warn"),
    Loop("follow", 1.0, 0.9, (1.0, 2.0, 11.0, 12.0), (6.0, 12.0), 0.9, 0.3, 0.8, 0.2, -0.1, "x"),
    Result("train_detector", {"map50": 0.9, "frames": [1, 2]}, "done"),
]


def lines():
    valid = [json.loads(to_json_line(e)) for e in EVENTS]
    return st.one_of(
        st.sampled_from(valid).flatmap(lambda d: mutated(d, max_changes=2)).map(json.dumps),
        json_values.map(json.dumps),
        st.integers(1, 50_000).map(lambda n: '{"event": "loop", "a": ' + "[" * n + "]" * n + "}"),
        st.integers(1, 50_000).map(lambda n: '{"event": "result", "figures": ' + "[" * n),
        st.text(max_size=40).map(lambda t: "{" + t),
    )


def of_type(value, annotation) -> bool:
    """Whether value is of the (simple) declared type of an event's field."""
    origin, args = typing.get_origin(annotation), typing.get_args(annotation)
    if annotation is float:
        return isinstance(value, int | float) and not isinstance(value, bool)
    if annotation is object:
        return True
    if origin is typing.Literal:
        return value in args
    if origin in (typing.Union, getattr(__import__("types"), "UnionType", None)):
        return any(of_type(value, a) for a in args)
    if annotation is type(None):
        return value is None
    if origin is tuple:
        return (
            isinstance(value, tuple)
            and len(value) == len(args)
            and all(of_type(v, a) for v, a in zip(value, args, strict=True))
        )
    if origin is dict:
        return isinstance(value, dict) and all(isinstance(k, str) for k in value)
    return isinstance(value, annotation)


@fuzz(150)
@given(line=lines())
def test_a_line_is_an_event_of_its_declared_types_or_none(line):
    event = from_json_line(line)
    if event is None:
        return
    assert type(event) in KINDS.values()
    hints = typing.get_type_hints(type(event))
    for f in dataclasses.fields(event):
        value = getattr(event, f.name)
        assert of_type(value, hints[f.name]), (f.name, value, hints[f.name])
        if isinstance(value, float):
            assert math.isfinite(value), (f.name, value)
