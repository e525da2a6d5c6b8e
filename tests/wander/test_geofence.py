import json

import pytest

from camservo.config import load_json
from camservo.errors import CamservoError
from camservo.wander.geofence import Geofence

SQUARE = [(100, 100), (300, 100), (300, 300), (100, 300)]


def fence(points, wh=(640, 480)):
    return Geofence(image_wh=wh, polygon_px=points)


def test_inside_outside_and_distance():
    g = fence(SQUARE)
    assert g.contains(200, 200) and not g.contains(50, 200)
    assert g.signed_distance_px(200, 200) == pytest.approx(100)
    assert g.signed_distance_px(90, 200) == pytest.approx(-10)
    assert g.centroid_px == pytest.approx((200, 200))


@pytest.mark.parametrize(
    ("points", "match"),
    [
        ([(0, 0), (10, 0)], "at least 3 points"),
        ([(100, 100), (300, 300), (300, 100), (100, 300)], "crosses itself"),
        ([(0, 0), (10, 0), (20, 0)], "no area"),
        ([(0, 0), (10, 0), (float("nan"), 5)], "finite"),
        ([(0, 0), (700, 0), (0, 10)], "outside the 640x480 image"),
    ],
)
def test_bad_polygons_are_refused_in_one_line(tmp_path, points, match):
    path = tmp_path / "geofence.json"
    doc = {
        "schema": "camservo.geofence",
        "version": 1,
        "image_wh": [640, 480],
        "polygon_px": points,
    }
    path.write_text(json.dumps(doc))
    with pytest.raises(CamservoError, match=match) as err:
        load_json(path, Geofence, "geofence")
    assert str(path) in str(err.value) and "\n" not in str(err.value)


def test_concave_polygon_is_fine():
    g = fence([(100, 100), (300, 100), (300, 300), (200, 150), (100, 300)])
    assert g.contains(150, 150) and not g.contains(200, 250)
