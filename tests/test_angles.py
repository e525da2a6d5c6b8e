import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from camservo.angles import (
    TWO_PI,
    angle_diff,
    circular_mean,
    from_deg,
    image_heading,
    to_deg,
    wrap_2pi,
    wrap_pi,
)

EPS = 1e-9
# Values at and just around the places where wrapping goes wrong.
EDGES = [0.0, math.pi, TWO_PI, -math.pi, -TWO_PI, 3 * math.pi, -3 * math.pi]
edge_angles = st.sampled_from(EDGES).flatmap(
    lambda e: st.sampled_from([e, e + 1e-12, e - 1e-12, np.nextafter(e, 10), np.nextafter(e, -10)])
)
angles = st.one_of(st.floats(-1e4, 1e4, allow_nan=False), edge_angles)


@given(angles)
def test_wrap_2pi_is_in_range_and_same_direction(a):
    w = wrap_2pi(a)
    assert 0.0 <= w < TWO_PI
    assert math.cos(w) == pytest.approx(math.cos(a), abs=1e-6)
    assert math.sin(w) == pytest.approx(math.sin(a), abs=1e-6)


@given(angles)
def test_wrap_pi_is_in_half_open_range(a):
    w = wrap_pi(a)
    assert -math.pi < w <= math.pi
    assert math.cos(w) == pytest.approx(math.cos(a), abs=1e-6)
    assert math.sin(w) == pytest.approx(math.sin(a), abs=1e-6)


@given(angles, angles)
def test_angle_diff_undoes_addition(a, b):
    d = angle_diff(a, b)
    assert -math.pi < d <= math.pi
    assert math.cos(b + d) == pytest.approx(math.cos(a), abs=1e-6)
    assert math.sin(b + d) == pytest.approx(math.sin(a), abs=1e-6)


@given(angles)
def test_angle_diff_antisymmetric_except_at_pi(a):
    b = a + 1.0
    assert angle_diff(a, b) == pytest.approx(-angle_diff(b, a), abs=1e-9)


@pytest.mark.parametrize(
    ("a", "expected"),
    [
        (0.0, 0.0),
        (math.pi, math.pi),
        (-math.pi, math.pi),
        (TWO_PI, 0.0),
        (-TWO_PI, 0.0),
        (3 * math.pi, math.pi),
        (-0.5, -0.5),
        (4.0, 4.0 - TWO_PI),
    ],
)
def test_wrap_pi_known_values(a, expected):
    assert wrap_pi(a) == pytest.approx(expected, abs=EPS)


@pytest.mark.parametrize(
    ("a", "expected"),
    [(0.0, 0.0), (-1e-17, 0.0), (TWO_PI, 0.0), (-math.pi / 2, 1.5 * math.pi), (7.0, 7.0 - TWO_PI)],
)
def test_wrap_2pi_known_values(a, expected):
    assert wrap_2pi(a) == pytest.approx(expected, abs=EPS)


def test_wrap_works_on_arrays():
    out = wrap_2pi(np.array([-0.1, 0.0, TWO_PI + 0.1]))
    np.testing.assert_allclose(out, [TWO_PI - 0.1, 0.0, 0.1])


@given(st.lists(st.floats(-0.3, 0.3), min_size=1, max_size=20), angles)
def test_circular_mean_of_a_tight_cluster_is_its_centre_across_the_wrap(offsets, centre):
    mean, length = circular_mean([centre + o for o in offsets])
    assert abs(angle_diff(mean, centre + float(np.mean(offsets)))) < 0.05
    assert 0.9 < length <= 1.0


def test_circular_mean_across_zero():
    mean, length = circular_mean([from_deg(350), from_deg(10)])
    assert angle_diff(mean, 0.0) == pytest.approx(0.0, abs=1e-9)
    assert length == pytest.approx(math.cos(from_deg(10)))


def test_circular_mean_of_opposites_has_zero_length():
    _, length = circular_mean([0.0, math.pi])
    assert length == pytest.approx(0.0, abs=1e-12)


def test_circular_mean_weights():
    mean, _ = circular_mean([0.0, math.pi / 2], weights=[1.0, 0.0])
    assert mean == pytest.approx(0.0)


@pytest.mark.parametrize(
    ("angles_in", "weights", "match"),
    [([], None, "no angles"), ([0.0], [1.0, 2.0], "shape"), ([0.0], [0.0], "positive")],
)
def test_circular_mean_bad_input(angles_in, weights, match):
    with pytest.raises(ValueError, match=match):
        circular_mean(angles_in, weights)


@pytest.mark.parametrize(
    ("du", "dv", "expected"),
    [
        (1, 0, 0.0),
        (0, -1, math.pi / 2),
        (-1, 0, math.pi),
        (0, 1, 1.5 * math.pi),
        (1, 1, 1.75 * math.pi),
    ],
)
def test_image_heading_follows_design_convention(du, dv, expected):
    # v points down: moving up the screen is pi/2.
    assert image_heading(10, 10, 10 + du, 10 + dv) == pytest.approx(expected)


@given(st.floats(-720, 720))
def test_degrees_round_trip(d):
    assert to_deg(from_deg(d)) == pytest.approx(d, abs=1e-9)
