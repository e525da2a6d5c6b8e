"""The reliability benchmark's own logic: its measures, the camera relay's faults, the
fuzz figures and the bar each fault is held to (benchmarks/reliability.py)."""

from __future__ import annotations

import io
import math
import threading
import time
import urllib.request

import numpy as np
import pytest
from benchmarks.reliability import within_bound
from benchmarks.reliability_parts import measure
from benchmarks.reliability_parts.fuzz import examples_tried
from benchmarks.reliability_parts.relay import MjpegRelay, part_bytes, read_part

from camservo.io.mjpeg import MjpegServer


def cmds(*rows: tuple[float, float, float]) -> np.ndarray:
    return np.array(rows, dtype=float).reshape(-1, 3)


# --- time to zero at the robot --------------------------------------------------------


@pytest.mark.parametrize(
    ("rows", "expected"),
    [
        ((), (10.0, "before")),  # nothing ever reached the robot
        (((9.9, 0.0, 0.0),), (10.0, "before")),  # it stood still already
        (((9.0, 0.2, 0.0),), (10.0, "before")),  # its own stop came before the fault
        (((9.9, 0.2, 0.0), (10.1, 0.2, 0.0), (10.3, 0.0, 0.0)), (10.3, "command")),
        (((9.9, 0.0, 0.5), (10.2, 0.0, 0.0)), (10.2, "command")),  # a turn is motion
        (((9.9, 0.2, 0.0), (10.1, 0.2, 0.0), (11.5, 0.2, 0.0)), (10.6, "robot_timeout")),
        (((9.9, 0.2, 0.0), (10.1, 0.2, 0.0)), (10.6, "robot_timeout")),  # silence to the end
        (((9.9, 0.2, 0.0), (10.3, 0.2, 0.0), (10.7, 0.2, 0.0), (11.0, 0.2, 0.0)), (None, None)),
    ],
)
def test_zero_time_is_a_zero_command_or_the_robots_own_stop(rows, expected):
    zero_s, how = measure.zero_time(cmds(*rows), 10.0, 11.0, robot_timeout_s=0.5)
    assert how == expected[1]
    assert zero_s == pytest.approx(expected[0]) if expected[0] is not None else zero_s is None


def test_moved_after_counts_only_commands_that_drive_in_the_window():
    rows = cmds((1.0, 0.2, 0.0), (2.0, 0.0, 0.0), (3.0, 0.0, 0.1))
    assert not measure.moved_after(rows, 1.0, 2.5)
    assert measure.moved_after(rows, 2.5, 3.0)
    assert not measure.moved_after(rows, 3.0, 9.0)


# --- the true robot -------------------------------------------------------------------


def truth_rows(v_mps: float, stop_at_s: float, dt_s: float = 0.1, n: int = 30) -> np.ndarray:
    t = np.arange(n) * dt_s
    x = np.minimum(t, stop_at_s) * v_mps
    return np.stack([t, x, np.zeros(n), np.zeros(n)], axis=1)


def test_standstill_is_the_first_of_two_still_intervals():
    truth = truth_rows(0.2, stop_at_s=1.0)
    assert measure.standstill_time(truth, 0.0) == pytest.approx(1.0)
    assert measure.standstill_time(truth_rows(0.2, stop_at_s=99.0), 0.0) is None
    assert measure.standstill_time(truth[:2], 0.0) is None


def test_true_motion_gives_distance_and_turn_from_the_first_row():
    truth = np.array([[0.0, 1.0, 1.0, 3.0], [1.0, 1.3, 1.4, -3.0], [2.0, 1.0, 1.0, 3.0]])
    dist_m, turn_rad = measure.true_motion(truth, 0.0, 2.0)
    assert dist_m == pytest.approx(0.5)
    assert turn_rad == pytest.approx(2 * math.pi - 6.0)  # wrapped, not 6 rad
    assert measure.true_motion(truth, 5.0, 6.0) == (0.0, 0.0)


# --- what a recording kept -------------------------------------------------------------


def test_silences_are_the_gaps_longer_than_gap_s():
    assert measure.silences([1.0, 1.1, 2.0, 2.1], 0.9, 2.5, 0.3) == [(1.1, 2.0), (2.1, 2.5)]
    assert measure.silences([], 0.0, 1.0, 0.3) == [(0.0, 1.0)]


@pytest.mark.parametrize(
    ("stamps", "excused", "expected_s"),
    [
        (np.arange(0.0, 10.01, 0.1), [], 0.0),  # every frame: nothing lost
        ([*np.arange(0.0, 4.01, 0.1), *np.arange(6.0, 10.01, 0.1)], [], 2.0 - 0.3),
        ([*np.arange(0.0, 4.01, 0.1), *np.arange(6.0, 10.01, 0.1)], [(4.0, 6.0)], 0.0),
        ([*np.arange(0.0, 4.01, 0.1), *np.arange(6.0, 10.01, 0.1)], [(4.0, 5.0)], 1.0 - 0.3),
        (np.arange(0.0, 9.01, 0.1), [], 1.0 - 0.3),  # the last second before the end
        ([], [], 10.0 - 0.3),
    ],
)
def test_recording_loss_is_uncovered_time_beyond_tolerance_less_excused(
    stamps, excused, expected_s
):
    lost = measure.recording_loss_s(stamps, 0.0, 10.0, excused, tolerance_s=0.3)
    assert lost == pytest.approx(expected_s, abs=1e-6)


# --- the paths the operator draws -------------------------------------------------------

SQUARE = [(20.0, 20.0), (300.0, 20.0), (300.0, 220.0), (20.0, 220.0)]


@pytest.mark.parametrize(
    ("point", "expected"),
    [((160.0, 120.0), True), ((10.0, 120.0), False), ((160.0, 230.0), False)],
)
def test_inside(point, expected):
    assert measure.inside(point, SQUARE) is expected


def test_out_and_back_goes_ahead_where_there_is_room():
    corners = measure.out_and_back((100.0, 120.0), 0.0, 20.0, (320, 240), SQUARE, legs=4)
    assert corners[0] == corners[2] == corners[4] == (100.0, 120.0)
    assert corners[1] == corners[3] == pytest.approx((180.0, 120.0))  # 4 sizes to the right


def test_out_and_back_turns_away_from_the_fence():
    """Ahead (to the right) has room for one size only: it goes 4 sizes another way."""
    corners = measure.out_and_back((280.0, 120.0), 0.0, 20.0, (320, 240), SQUARE, legs=2)
    assert corners[1][0] <= 280.0 and measure.inside(corners[1], SQUARE)
    assert math.dist(corners[0], corners[1]) == pytest.approx(4 * 20.0)


def test_out_and_back_without_room_is_an_error():
    tiny = [(95.0, 115.0), (105.0, 115.0), (105.0, 125.0), (95.0, 125.0)]
    with pytest.raises(ValueError, match="no room"):
        measure.out_and_back((100.0, 120.0), 0.0, 20.0, (320, 240), tiny, legs=2)


# --- the bar and the fuzz figures ---------------------------------------------------------


@pytest.mark.parametrize(
    ("zero_s", "bound_s", "expected"),
    [
        (None, 0.5, False),
        (0.6, 0.5, True),
        (0.61, 0.5, False),
        (0.05, 0.0, True),
        (0.2, 0.0, False),
    ],
)
def test_within_bound_allows_a_tenth_of_a_second(zero_s, bound_s, expected):
    assert within_bound({"fault_to_zero_s": zero_s, "bound_s": bound_s}) is expected


def test_examples_tried_sums_hypothesis_statistics():
    out = (
        "  - during generate phase (0.50 seconds):\n"
        "    - 100 passing examples, 2 failing examples, 5 invalid examples\n"
        "    - 40 passing, 0 failing, and 0 invalid test cases\n"
    )
    assert examples_tried(out) == 142
    assert examples_tried("1 passed in 0.1s") is None


# --- the camera relay ------------------------------------------------------------------------


def test_read_part_reads_parts_back_to_back_and_none_at_the_end():
    stream = io.BytesIO(part_bytes(b"one") + part_bytes(b"second"))
    assert read_part(stream) == b"one"
    assert read_part(stream) == b"second"
    assert read_part(stream) is None


@pytest.fixture
def relay():
    upstream = MjpegServer()
    relay = MjpegRelay(upstream.url)
    stop = threading.Event()

    def publish() -> None:
        k = 0
        while not stop.wait(0.02):
            upstream.publish_jpeg(f"jpeg {k}".encode())
            k += 1

    feeder = threading.Thread(target=publish, daemon=True)
    feeder.start()
    yield relay
    stop.set()
    feeder.join()
    relay.close()
    upstream.close()


def parts(url: str, n: int) -> list[bytes]:
    with urllib.request.urlopen(url, timeout=5.0) as stream:
        return [read_part(stream) for _ in range(n)]


def test_relay_passes_parts_then_freezes_them_then_cuts(relay):
    passed = parts(relay.url, 3)
    assert len(set(passed)) == 3 and all(p.startswith(b"jpeg ") for p in passed)
    relay.set_mode("freeze")
    assert len(set(parts(relay.url, 4))) == 1  # the same bytes, part after part
    with urllib.request.urlopen(relay.url, timeout=5.0) as stream:
        read_part(stream)
        relay.set_mode("cut")
        deadline = time.monotonic() + 3.0
        while read_part(stream) is not None:  # the open connection ends
            assert time.monotonic() < deadline
    with pytest.raises(OSError):
        parts(relay.url, 1)  # a new one is closed unanswered
    relay.set_mode("pass")
    assert len(set(parts(relay.url, 3))) == 3
    assert len(relay.delivered_s) >= 11  # every part read was noted
