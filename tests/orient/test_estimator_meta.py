"""OnnxOrientationEstimator takes its crop and normalisation from the file's metadata."""

import math

import cv2
import numpy as np
import onnxruntime as ort
import pytest
from tests.test_model_meta import copy_with, tiny_heading_onnx, without_metadata

from camservo.errors import CamservoError
from camservo.io.base import RECORDING_JPEG_QUALITY
from camservo.onnx import HeadingModelMeta, session_metadata, write_metadata
from camservo.orient.config import OrientNetConfig
from camservo.orient.crops import jpeg_square_crop, square_crop
from camservo.orient.estimator import OnnxOrientationEstimator, sidecar
from camservo.types import Box, Frame

BOXES = [Box(40, 30, 70, 62), Box(0, 0, 24, 20), Box(100, 70, 159, 119)]


@pytest.fixture(scope="module")
def heading_onnx(tmp_path_factory):
    return tiny_heading_onnx(tmp_path_factory.mktemp("heading"))


@pytest.fixture(scope="module")
def frame():
    rng = np.random.default_rng(0)
    image = rng.integers(0, 255, (120, 160, 3), np.uint8)
    image[:, :, 2] //= 3  # channels that differ, so that their order matters
    return Frame(np.ascontiguousarray(image), 0.0, 0)


def meta_of(path) -> HeadingModelMeta:
    return session_metadata(ort.InferenceSession(str(path)), HeadingModelMeta, str(path))


def test_the_export_carries_every_key_and_writes_no_sidecar(heading_onnx):
    props = ort.InferenceSession(str(heading_onnx)).get_modelmeta().custom_metadata_map
    assert set(HeadingModelMeta.model_fields) <= set(props)
    meta = meta_of(heading_onnx)
    assert meta.input_hw == (32, 32) and meta.crop_margin == 0.15
    assert meta.colour_order == "RGB" and meta.mean == pytest.approx((0.485, 0.456, 0.406))
    assert meta.network_head == "bins" and meta.n_bins == 100
    assert not sidecar(heading_onnx).exists()


def test_the_loader_crops_with_the_files_margin(heading_onnx, frame, tmp_path):
    wide = tmp_path / "wide.onnx"
    wide.write_bytes(heading_onnx.read_bytes())
    write_metadata(wide, meta_of(heading_onnx).model_copy(update={"crop_margin": 0.5}))
    est = OnnxOrientationEstimator(wide)
    crops = est.crops(frame, BOXES[:1])
    quality = est.meta.trained_on_jpeg_quality
    assert quality == RECORDING_JPEG_QUALITY
    assert np.array_equal(crops[0], jpeg_square_crop(frame.image_bgr, BOXES[0], 0.5, 32, quality))
    assert not np.array_equal(
        crops[0], jpeg_square_crop(frame.image_bgr, BOXES[0], 0.15, 32, quality)
    )
    before = OnnxOrientationEstimator(heading_onnx).estimate_batch(frame, BOXES)
    assert est.estimate_batch(frame, BOXES) != before


def test_the_loader_uses_the_files_colour_order(heading_onnx, frame, tmp_path):
    bgr = copy_with(heading_onnx, tmp_path / "bgr.onnx", colour_order="BGR")
    rgb_out = OnnxOrientationEstimator(heading_onnx).estimate_batch(frame, BOXES)
    bgr_out = OnnxOrientationEstimator(bgr).estimate_batch(frame, BOXES)
    assert all(abs(a[0] - b[0]) > 1e-6 for a, b in zip(rgb_out, bgr_out, strict=True))


def test_an_older_file_loads_from_its_sidecar_with_the_same_answer(heading_onnx, frame, tmp_path):
    old = without_metadata(heading_onnx, tmp_path / "orientation.onnx")
    cfg = OrientNetConfig(pretrained=False, crop_px=32, margin=0.15)
    sidecar(old).write_text(cfg.model_dump_json())
    est = OnnxOrientationEstimator(old)
    assert est.meta.crop_margin == 0.15 and est.meta.input_hw == (32, 32)
    expected = OnnxOrientationEstimator(heading_onnx).estimate_batch(frame, BOXES)
    for (p1, c1), (p2, c2) in zip(est.estimate_batch(frame, BOXES), expected, strict=True):
        assert abs(math.remainder(p1 - p2, 2 * math.pi)) < 1e-6 and c1 == pytest.approx(c2)


def test_an_older_file_without_its_sidecar_is_one_line(heading_onnx, tmp_path):
    old = without_metadata(heading_onnx, tmp_path / "orientation.onnx")
    with pytest.raises(CamservoError, match=r"has no metadata and no orientation\.json"):
        OnnxOrientationEstimator(old)
    sidecar(old).write_text('{"margin": "wide"}')
    with pytest.raises(CamservoError, match=r"sidecar .*orientation\.json' is malformed"):
        OnnxOrientationEstimator(old)


def test_a_sidecar_that_disagrees_with_the_metadata_is_one_line(heading_onnx, tmp_path):
    path = tmp_path / "orientation.onnx"
    path.write_bytes(heading_onnx.read_bytes())
    sidecar(path).write_text(OrientNetConfig(crop_px=32, margin=0.3).model_dump_json())
    with pytest.raises(CamservoError, match=r"orientation.onnx'.*'crop_margin' 0.15 disagrees"):
        OnnxOrientationEstimator(path)
    sidecar(path).write_text(OrientNetConfig(crop_px=32, margin=0.15).model_dump_json())
    assert OnnxOrientationEstimator(path).meta.crop_margin == 0.15  # agreeing: fine


@pytest.mark.parametrize(
    ("changes", "key"),
    [
        ({"crop_margin": "wide"}, "crop_margin"),
        ({"input_hw": "[64, 64]"}, "input_hw"),
        ({"input_name": "images"}, "input_name"),
        ({"crop": "stretch"}, "crop"),
    ],
)
def test_malformed_metadata_is_one_line_naming_file_and_key(heading_onnx, tmp_path, changes, key):
    bad = copy_with(heading_onnx, tmp_path / "bad.onnx", **changes)
    with pytest.raises(CamservoError) as err:
        OnnxOrientationEstimator(bad)
    message = str(err.value)
    assert "bad.onnx" in message and f"'{key}'" in message and "\n" not in message


def test_a_new_export_removes_a_stale_sidecar(heading_onnx, tmp_path):
    from camservo.orient.estimator import export_onnx

    out = tmp_path / "orientation.onnx"
    sidecar(out).write_text(OrientNetConfig(crop_px=96, margin=0.3).model_dump_json())
    export_onnx(heading_onnx.with_suffix(".pt"), out)
    assert not sidecar(out).exists()
    assert OnnxOrientationEstimator(out).meta.input_hw == (32, 32)


def test_live_crops_go_through_the_training_frames_codec(heading_onnx, frame, tmp_path):
    raw = tmp_path / "raw.onnx"
    raw.write_bytes(heading_onnx.read_bytes())
    write_metadata(raw, meta_of(heading_onnx).model_copy(update={"trained_on_jpeg_quality": None}))
    plain = OnnxOrientationEstimator(raw).crops(frame, BOXES[:1])[0]
    assert np.array_equal(plain, square_crop(frame.image_bgr, BOXES[0], 0.15, 32))
    coded = OnnxOrientationEstimator(heading_onnx).crops(frame, BOXES[:1])[0]
    assert not np.array_equal(coded, plain)  # the frame is noise: the codec changes it


def test_a_recorded_frame_looks_the_same_through_the_codec_again():
    rng = np.random.default_rng(0)
    raw = cv2.GaussianBlur(rng.integers(0, 256, (120, 160, 3), dtype=np.uint8), (5, 5), 0)
    _, coded = cv2.imencode(".jpg", raw, [cv2.IMWRITE_JPEG_QUALITY, RECORDING_JPEG_QUALITY])
    recorded = cv2.imdecode(coded, cv2.IMREAD_COLOR)
    box = Box(37.5, 41.0, 81.0, 77.5)
    again = jpeg_square_crop(recorded, box, 0.15, 32, RECORDING_JPEG_QUALITY).astype(int)
    as_is = square_crop(recorded, box, 0.15, 32).astype(int)
    first = jpeg_square_crop(raw, box, 0.15, 32, RECORDING_JPEG_QUALITY).astype(int)
    assert np.abs(again - as_is).mean() < 3.0  # cut on the frame's blocks: coded alike
    assert np.abs(first - again).mean() < 3.0
    # A box at the picture's edge still gets a full, centred crop.
    assert jpeg_square_crop(raw, Box(-10, -10, 20, 20), 0.15, 32, 90).shape == (32, 32, 3)
