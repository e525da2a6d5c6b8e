import json

import pytest

from camservo.config import load_json
from camservo.errors import CamservoError
from camservo.spin.schema import SpinAnnotations, SpinLabels, SpinSession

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


@pytest.mark.parametrize(
    ("box", "match"),
    [
        ([10, 10, 10 + 1e-9, 60], "is 1e-09x50 px; a box needs at least 2 px a side"),
        ([10, 10, 40, 11], "needs at least 2 px a side"),
        ([10, 10, 200, 60], "outside the 160x120 image"),
    ],
)
def test_a_box_too_small_or_off_the_picture_is_refused(tmp_path, box, match):
    path = write(tmp_path, doc({**GOOD_SPIN, "first_box_xyxy_px": box}))
    with pytest.raises(CamservoError, match=match) as err:
        load_json(path, SpinAnnotations, "annotations")
    assert "spin 0 first_box_xyxy_px" in str(err.value) and "\n" not in str(err.value)


SPAN = {"first_frame": 10, "last_frame": 50, "t_first_s": 1.0, "t_last_s": 5.0}


def session(**over):
    base = {
        "schema": "camservo.spins",
        "version": 1,
        "image_wh": [160, 120],
        "commanded_omega_radps": 1.5,
        "turns": 3,
        "spins": [SPAN],
    }
    return {**base, **over}


@pytest.mark.parametrize(
    ("content", "match"),
    [
        (json.dumps(session(turns=0)), "turns: Input should be greater than or equal to 1"),
        (json.dumps(session(turns=-3)), "turns: Input should be greater than or equal to 1"),
        (json.dumps(session(turns=2.5)), "turns: Input should be a valid integer"),
        (json.dumps(session()).replace("1.5", "NaN"), "commanded_omega_radps: Input should be a"),
        (json.dumps(session(commanded_omega_radps=-1.5)), "commanded_omega_radps"),
        (json.dumps(session(spins=[{**SPAN, "t_last_s": 1.0}])), "spin 0 ends .* no later than"),
        (json.dumps(session(spins=[{**SPAN, "last_frame": 10}])), "spin 0 ends .* no later than"),
        (json.dumps(session()).replace("5.0", "Infinity"), "t_last_s: Input should be a finite"),
        (json.dumps(session(spins=[SPAN, SPAN])), "spin 1 starts before spin 0 ends"),
        (json.dumps(session(image_wh=[0, 120])), "image_wh.0"),
    ],
)
def test_spins_json_that_cannot_give_a_turn_model_is_refused(tmp_path, content, match):
    path = tmp_path / "spins.json"
    path.write_text(content)
    with pytest.raises(CamservoError, match=match) as err:
        load_json(path, SpinSession, "spin session")
    assert str(path) in str(err.value) and "\n" not in str(err.value)


def test_a_good_spins_json_loads(tmp_path):
    path = tmp_path / "spins.json"
    path.write_text(json.dumps(session()))
    assert load_json(path, SpinSession, "spin session").turns == 3


LABELLED = {"frame": 12, "spin": 0, "box_xyxy_px": [10, 10, 40, 60]}


@pytest.mark.parametrize(
    ("frames", "match"),
    [
        ([], "frames: List should have at least 1 item"),
        ([{**LABELLED, "box_xyxy_px": [12, 10, 0, 22]}], "frame 12 box_xyxy_px needs u1 < u2"),
        ([{**LABELLED, "box_xyxy_px": [150, 10, 170, 60]}], "outside the 160x120 image"),
        ([{**LABELLED, "frame": -5}], "frame: Input should be greater than or equal to 0"),
        ([{**LABELLED, "spin": -1}], "spin: Input should be greater than or equal to 0"),
    ],
)
def test_a_labels_file_the_dataset_cannot_crop_is_refused_at_load(tmp_path, frames, match):
    """Found by tests/fuzz: an inverted box in labels.json was a ValueError traceback
    out of `camservo train detector`, no frames a max() of nothing."""
    path = tmp_path / "labels.json"
    doc = {"schema": "camservo.spin_labels", "version": 1, "method": "linear"}
    path.write_text(json.dumps({**doc, "image_wh": [160, 120], "frames": frames}))
    with pytest.raises(CamservoError, match=match) as err:
        load_json(path, SpinLabels, "labels")
    assert "\n" not in str(err.value)
    thin = {**LABELLED, "box_xyxy_px": [10, 10, 10.5, 60]}  # refined boxes may be thin
    path.write_text(json.dumps({**doc, "image_wh": [160, 120], "frames": [thin]}))
    assert load_json(path, SpinLabels, "labels").frames[0].frame == 12
