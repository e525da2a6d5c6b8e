"""docs/models.md's examples, run against exported models: they give camservo's answers.

The examples use onnxruntime, numpy and OpenCV alone, so this is what a user without
camservo gets; if the files or the loaders change what they mean, the docs fail here.
"""

import math
import re
from pathlib import Path

import numpy as np
import pytest
from tests.test_model_meta import copy_with, tiny_detector_onnx, tiny_heading_onnx

from camservo.detect.detector import OnnxDetector
from camservo.orient.estimator import OnnxOrientationEstimator
from camservo.types import Box, Frame

DOC = Path(__file__).parents[1] / "docs" / "models.md"


def doc_function(name: str):
    """The function `name` from the docs' python block that defines it."""
    blocks = re.findall(r"```python\n(.*?)```", DOC.read_text(), flags=re.DOTALL)
    (block,) = [b for b in blocks if f"\ndef {name}(" in b]
    body = [line for line in block.splitlines() if line.strip() and not line.startswith("import")]
    assert len(body) <= 30, f"docs/models.md's {name} is meant to be short"
    namespace: dict = {}
    exec(compile(block, f"{DOC}:{name}", "exec"), namespace)
    return namespace[name]


@pytest.fixture(scope="module")
def image_bgr():
    rng = np.random.default_rng(1)
    image = rng.integers(0, 255, (120, 160, 3), np.uint8)
    image[:, :, 0] //= 4
    return np.ascontiguousarray(image)


def test_the_heading_example_gives_the_estimators_heading(tmp_path, image_bgr):
    heading = doc_function("heading")
    path = tiny_heading_onnx(tmp_path)
    # A margin other than the default: the example must read it from the file.
    wide = copy_with(path, tmp_path / "wide.onnx", crop_margin="0.4")
    boxes = [Box(40.5, 30, 70, 62.5), Box(120, 90, 159, 119)]  # the second at the edge
    for model in (path, wide):
        est = OnnxOrientationEstimator(model)
        estimates = est.estimate_batch(Frame(image_bgr, 0.0, 0), boxes)
        for box, (phi, conf) in zip(boxes, estimates, strict=True):
            phi_doc, conf_doc = heading(str(model), image_bgr, box.xyxy_px)
            assert abs(math.remainder(phi_doc - phi, 2 * math.pi)) < 1e-4
            assert conf_doc == pytest.approx(conf, abs=1e-4)
            assert 0 <= phi_doc < 2 * math.pi


def assert_same_detections(found_doc, found):
    assert len(found_doc) == len(found) > 0
    for (u1, v1, u2, v2, score, name), d in zip(found_doc, found, strict=True):
        assert (u1, v1, u2, v2) == pytest.approx(d.box.xyxy_px, abs=1e-3)
        assert score == pytest.approx(d.score, abs=1e-5) and isinstance(name, str)


@pytest.mark.parametrize("shape_hw", [(120, 160), (120, 120), (40, 200)])
def test_the_detector_example_gives_the_detectors_boxes(tmp_path, image_bgr, shape_hw):
    detect = doc_function("detect")
    path = tiny_detector_onnx(tmp_path / "detector.onnx")
    h, w = shape_hw
    image = np.ascontiguousarray(np.resize(image_bgr, (h, w, 3)))
    found_doc = detect(str(path), image)
    assert_same_detections(found_doc, OnnxDetector(path).detect(Frame(image, 0.0, 0)))
    assert {name for *_, name in found_doc} <= {"robot", "ball"}


@pytest.mark.slow
def test_the_detector_example_on_an_exported_yolo(tmp_path, image_bgr):
    """A random YOLOv8n through camservo's own export (about 5 s)."""
    import torch

    from camservo.detect.yolo import _yolo, export_onnx

    detect = doc_function("detect")
    yolo = _yolo()("yolov8n.yaml")
    # Untrained, its boxes and scores hardly depend on the picture (equal scores for every
    # anchor of a scale): random last layers make them depend on it, as a trained one's do.
    torch.manual_seed(0)
    head = yolo.model.model[-1]
    for branch in [*head.cv2, *head.cv3]:
        torch.nn.init.normal_(branch[-1].weight, std=0.05)
        torch.nn.init.zeros_(branch[-1].bias)
    weights = tmp_path / "w.pt"
    yolo.save(str(weights))
    path = export_onnx(weights, (160, 120), tmp_path / "detector.onnx", score_threshold=0.5)
    found = OnnxDetector(path).detect(Frame(image_bgr, 0.0, 0))
    assert_same_detections(detect(str(path), image_bgr), found)
