"""Step events: a child process's JSON lines read back as the events it sent."""

import math

import pytest

from camservo.events import Loop, Message, Progress, Result, from_json_line, to_json_line

EVENTS = [
    Progress("train_detector", "epochs", 3, 10),
    Progress("wander", "seconds wandered", 12.5, None),
    Message("spin", "press Enter", "warn"),
    Result("label_spins", {"frames": 91, "nested": {"a": [1, 2]}}, "labelled 91 frames"),
    Loop("follow", 1.0, 0.9, (1.0, 2.0, 3.0, 4.0), (2.0, 3.0), 0.8, 0.5, 0.9, 0.2, -0.1, "pd"),
]


@pytest.mark.parametrize("event", EVENTS)
def test_an_event_survives_its_json_line(event):
    assert from_json_line(to_json_line(event)) == event


@pytest.mark.parametrize(
    "line",
    ["", "plain output", "{}", '{"event": "nope"}', "[1, 2]", '{"event": "progress", "step": "x"}'],
)
def test_other_output_is_no_event(line):
    assert from_json_line(line) is None


def test_nan_travels_as_null():
    line = to_json_line(Result("x", {"median_deg": math.nan, "inf": math.inf}))
    assert from_json_line(line).figures == {"median_deg": None, "inf": None}


def test_progress_fraction_is_clipped_and_unknown_without_a_total():
    assert Progress("s", "u", 15, 10).fraction == 1.0
    assert Progress("s", "u", 5, None).fraction is None


@pytest.mark.parametrize(
    "line",
    [
        '{"event": ["loop"]}',  # was a TypeError: unhashable list
        '{"event": "result", "a": ' + "[" * 5000 + "]" * 5000 + "}",  # was a RecursionError
        '{"event": "message", "step": "s", "text": "t", "level": ""}',
        '{"event": "progress", "step": "s", "what": "epochs", "done": NaN}',
        '{"event": "progress", "step": "s", "what": "epochs", "done": "three"}',
        '{"event": "loop", "step": "f", "t_s": 1, "frame_t_s": null, "box_xyxy_px": [1, 2],'
        ' "point_px": null, "detection_score": null, "phi_rad": null,'
        ' "heading_confidence": null, "v_mps": 0, "omega_radps": 0, "mode": "x"}',
    ],
)
def test_a_line_with_fields_not_of_their_declared_types_is_no_event(line):
    """Found by tests/fuzz: each of these raised, or came back as an event the page would
    fail on (a level that is neither info nor warn, a box of two numbers)."""
    assert from_json_line(line) is None
