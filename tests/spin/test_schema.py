import json

import pytest

from camservo.config import load_json
from camservo.errors import CamservoError
from camservo.spin.schema import SpinAnnotations

GOOD_SPIN = {
    "first_frame": 10,
    "last_frame": 50,
    "first_box_xyxy_px": [10, 10, 40, 60],
    "last_box_xyxy_px": [11, 10, 41, 60],
}


def write(tmp_path, doc):
    path = tmp_path / "annotations.json"
    path.write_text(doc if isinstance(doc, str) else json.dumps(doc))
    return path


def doc(*spins, image_wh=(160, 120)):
    return {
        "schema": "camservo.spin_annotations",
        "version": 1,
        "image_wh": list(image_wh),
        "spins": list(spins),
    }


def test_good_file_loads(tmp_path):
    ann = load_json(write(tmp_path, doc(GOOD_SPIN)), SpinAnnotations, "annotations")
    assert ann.spins[0].last_box_xyxy_px == (11, 10, 41, 60)


def test_written_file_names_its_schema(tmp_path):
    from camservo.config import write_json

    ann = SpinAnnotations.model_validate(doc(GOOD_SPIN))
    data = json.loads(write_json(ann, tmp_path / "a.json").read_text())
    assert data["schema"] == "camservo.spin_annotations" and data["version"] == 1


@pytest.mark.parametrize(
    ("spin", "match"),
    [
        (
            {k: v for k, v in GOOD_SPIN.items() if k != "last_box_xyxy_px"},
            "last_box_xyxy_px: Field required",
        ),
        ({**GOOD_SPIN, "first_box_xyxy_px": [100, 10, 170, 60]}, "outside the 160x120 image"),
        ({**GOOD_SPIN, "first_box_xyxy_px": [40, 10, 10, 60]}, "u1 < u2"),
        ({**GOOD_SPIN, "last_frame": 11}, "spin 0 has no frames between"),
        ({**GOOD_SPIN, "last_frame": 5}, "spin 0 has no frames between"),
        ({**GOOD_SPIN, "first_frame": -1}, "first_frame"),
    ],
)
def test_bad_annotations_are_one_line_naming_file_and_problem(tmp_path, spin, match):
    path = write(tmp_path, doc(spin))
    with pytest.raises(CamservoError, match=match) as err:
        load_json(path, SpinAnnotations, "annotations")
    assert str(path) in str(err.value) and "\n" not in str(err.value)


def test_nan_box_is_refused(tmp_path):
    text = json.dumps(doc(GOOD_SPIN)).replace("[10, 10, 40, 60]", "[10, NaN, 40, 60]")
    with pytest.raises(CamservoError, match="finite"):
        load_json(write(tmp_path, text), SpinAnnotations, "annotations")


@pytest.mark.parametrize(
    ("content", "match"),
    [
        ("{not json", "is not valid JSON"),
        (json.dumps(doc()), "spins"),
        (json.dumps({**doc(GOOD_SPIN), "version": 2}), "version"),
        (
            json.dumps(doc(GOOD_SPIN, {**GOOD_SPIN, "first_frame": 40, "last_frame": 90})),
            "starts before",
        ),
    ],
)
def test_bad_files(tmp_path, content, match):
    with pytest.raises(CamservoError, match=match):
        load_json(write(tmp_path, content), SpinAnnotations, "annotations")


def test_unreadable_and_missing_files(tmp_path):
    binary = tmp_path / "annotations.json"
    binary.write_bytes(b"\xff\xfe\x00garbage")
    with pytest.raises(CamservoError, match=r"annotations .* (cannot be read|is not valid JSON)"):
        load_json(binary, SpinAnnotations, "annotations")
    with pytest.raises(CamservoError, match="does not exist"):
        load_json(tmp_path / "missing.json", SpinAnnotations, "annotations")
