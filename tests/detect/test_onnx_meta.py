"""OnnxDetector takes its input and thresholds from the file's metadata; the export writes it."""

import numpy as np
import onnxruntime as ort
import pytest
from tests.test_model_meta import DETECTOR, copy_with, tiny_detector_onnx

from camservo.detect.detector import OnnxDetector
from camservo.errors import CamservoError
from camservo.onnx import DetectorModelMeta, session_metadata
from camservo.types import Frame


@pytest.fixture
def frame():
    """A reddish picture of another aspect than the input's, so the letterbox pads it."""
    image = np.zeros((120, 120, 3), np.uint8)
    image[:, :, 2], image[:, :, 0] = 200, 60  # BGR: red high, blue low
    return Frame(image, 0.0, 0)


def scores(detections):
    return [round(d.score, 4) for d in detections]


def test_the_loader_takes_thresholds_and_size_from_the_metadata(tmp_path):
    path = tiny_detector_onnx(
        tmp_path / "d.onnx",
        DETECTOR.model_copy(update={"score_threshold": 0.3, "iou_threshold": 0.4}),
    )
    det = OnnxDetector(path)
    assert (det.conf, det.iou, det.size_hw) == (0.3, 0.4, (64, 96))
    assert OnnxDetector(path, conf=0.5, iou=0.6).conf == 0.5  # the caller's still wins


def test_the_loader_uses_the_files_colour_order_and_fill(tmp_path, frame):
    path = tiny_detector_onnx(tmp_path / "d.onnx")
    rgb = OnnxDetector(path).detect(frame)
    bgr = OnnxDetector(copy_with(path, tmp_path / "bgr.onnx", colour_order="BGR")).detect(frame)
    assert scores(rgb) != scores(bgr)
    white = OnnxDetector(copy_with(path, tmp_path / "w.onnx", letterbox_fill="255")).detect(frame)
    assert scores(white) != scores(rgb)


def test_a_file_without_metadata_loads_as_before(tmp_path, frame):
    path = tiny_detector_onnx(tmp_path / "d.onnx")
    old = tiny_detector_onnx(tmp_path / "old.onnx", meta=None)
    det = OnnxDetector(old)
    assert det.size_hw == (64, 96) and det.conf == 0.25 and det.meta.class_names == ("0", "1")
    found = det.detect(frame)
    assert found and found == OnnxDetector(path).detect(frame)


@pytest.mark.parametrize(
    ("changes", "key"),
    [
        ({"class_names": "robot"}, "class_names"),
        ({"input_hw": "[64, 64]"}, "input_hw"),
        ({"resize": "stretch"}, "resize"),
        ({"score_threshold": "2"}, "score_threshold"),
    ],
)
def test_malformed_metadata_is_one_line_naming_file_and_key(tmp_path, changes, key):
    bad = copy_with(tiny_detector_onnx(tmp_path / "d.onnx"), tmp_path / "bad.onnx", **changes)
    with pytest.raises(CamservoError) as err:
        OnnxDetector(bad)
    message = str(err.value)
    assert "bad.onnx" in message and f"'{key}'" in message and "\n" not in message


@pytest.mark.slow
def test_the_export_writes_every_key(tmp_path):
    """A random YOLOv8n exported as `camservo train detector` does (about 5 s)."""
    from camservo.detect.yolo import _yolo, export_onnx

    weights = tmp_path / "w.pt"
    _yolo()("yolov8n.yaml").save(str(weights))
    path = export_onnx(weights, (80, 60), tmp_path / "detector.onnx", score_threshold=0.3)
    session = ort.InferenceSession(str(path))
    props = session.get_modelmeta().custom_metadata_map
    assert set(DetectorModelMeta.model_fields) <= set(props) and "names" in props
    meta = session_metadata(session, DetectorModelMeta, str(path))
    assert meta.input_hw == (64, 96) and meta.score_threshold == 0.3
    assert len(meta.class_names) == session.get_outputs()[0].shape[1] - 4
    assert OnnxDetector(path).conf == 0.3
