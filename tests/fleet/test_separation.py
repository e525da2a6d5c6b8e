"""The priority rule by which robots keep apart in the picture."""

import pytest

from camservo.fleet.config import SeparationConfig
from camservo.fleet.separation import Give, apart_sizes, give_way
from camservo.types import Box

CFG = SeparationConfig(yield_sizes=3.0, stop_sizes=1.8)


def box_at(u, v, size=20.0):
    return Box(u - size / 2, v - size / 2, u + size / 2, v + size / 2)


def test_apart_is_in_robot_sizes():
    assert apart_sizes(box_at(0, 0), box_at(60, 0)) == pytest.approx(3.0)
    assert apart_sizes(box_at(0, 0, 10), box_at(45, 0, 20)) == pytest.approx(3.0)


def test_far_apart_nobody_gives_way():
    gives = give_way({"a": box_at(0, 0), "b": box_at(100, 0)}, ["a", "b"], CFG)
    assert gives == {"a": Give(), "b": Give()}


def test_the_lower_robot_stands_within_yield_distance_and_the_higher_drives():
    gives = give_way({"a": box_at(0, 0), "b": box_at(50, 0)}, ["a", "b"], CFG)
    assert gives == {"a": Give(), "b": Give("yield", "a")}
    gives = give_way({"a": box_at(0, 0), "b": box_at(50, 0)}, ["b", "a"], CFG)
    assert gives == {"a": Give("yield", "b"), "b": Give()}


def test_within_stop_distance_the_lower_backs_and_the_higher_stands():
    gives = give_way({"a": box_at(0, 0), "b": box_at(30, 0)}, ["a", "b"], CFG)
    assert gives == {"a": Give("yield", "b"), "b": Give("back", "a")}


def test_the_top_robot_only_ever_stands_for_a_robot_that_backs():
    """Whatever the places, the highest robot stands only while one below backs away
    from it: it always gets through (the rule cannot deadlock)."""
    import numpy as np

    rng = np.random.default_rng(0)
    for _ in range(500):
        names = ["a", "b", "c"]
        boxes = {n: box_at(*rng.uniform(0, 120, 2)) for n in names}
        gives = give_way(boxes, names, CFG)
        if gives["a"].action is not None:
            assert gives["a"].action == "yield"
            assert gives[gives["a"].to] == Give("back", "a")


def test_a_robot_not_seen_is_left_out():
    gives = give_way({"b": box_at(30, 0)}, ["a", "b"], CFG)
    assert gives == {"b": Give()}


def test_stop_must_be_within_yield():
    with pytest.raises(ValueError, match=r"stop_sizes \(3\) must be below yield_sizes \(2\)"):
        SeparationConfig(yield_sizes=2.0, stop_sizes=3.0)


def test_a_wanderer_turns_away_before_a_lower_robot_must_stand_for_it():
    with pytest.raises(
        ValueError, match=r"keep_sizes \(2\) must be above wander_yield_sizes \(2\)"
    ):
        SeparationConfig(keep_sizes=2.0)
