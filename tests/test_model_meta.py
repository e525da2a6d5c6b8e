"""The metadata inside the ONNX files: its keys, their round trip and one-line errors.

Also the tiny models that the estimator, detector and docs tests run (import them).
"""

import json
import math
from pathlib import Path

import numpy as np
import onnx
import pytest
from onnx import TensorProto, helper

from camservo.errors import CamservoError
from camservo.onnx import (
    DetectorModelMeta,
    HeadingModelMeta,
    metadata_props,
    parse_metadata,
    write_metadata,
)

HEADING = HeadingModelMeta(
    input_hw=(32, 32), crop_margin=0.15, mean=(0.4, 0.5, 0.6), std=(0.2, 0.2, 0.3)
)
DETECTOR = DetectorModelMeta(input_hw=(64, 96), class_names=("robot", "ball"))

# The tiny detector's anchors: (cx, cy, w, h) in input pixels. Two overlap (NMS keeps the
# better), one reaches past the picture into the letterbox's padding (it is clipped).
ANCHORS_CXCYWH = np.array(
    [[30, 30, 20, 16], [32, 31, 20, 16], [70, 40, 30, 60], [10, 50, 8, 8]], np.float32
).T
# Each class's score is the mean of one input channel (0 and 2) times these weights.
WEIGHTS = np.array([[1.2, 0.9, 0.7, 0.1], [0.2, 0.3, 1.1, 0.8]], np.float32)


def tiny_detector_onnx(path: Path, meta: DetectorModelMeta | None = DETECTOR) -> Path:
    """A detector-shaped graph: fixed anchors, class scores from the input's channel means.

    Its output has the exported detector's layout, and depends on the colour order,
    the scale and the letterbox, so a reader that gets any of them wrong gets other boxes.
    """
    h, w = DETECTOR.input_hw
    n_anchors = ANCHORS_CXCYWH.shape[1]
    nodes = [
        helper.make_node("ReduceMean", ["images"], ["means"], axes=[2, 3], keepdims=0),
        helper.make_node("Gather", ["means", "channels"], ["picked"], axis=1),
        helper.make_node("Unsqueeze", ["picked", "last"], ["column"]),
        helper.make_node("Mul", ["column", "weights"], ["scores"]),
        helper.make_node("Concat", ["anchors", "scores"], ["output0"], axis=1),
    ]
    inits = [
        helper.make_tensor("channels", TensorProto.INT64, [2], [0, 2]),
        helper.make_tensor("last", TensorProto.INT64, [1], [2]),
        helper.make_tensor("weights", TensorProto.FLOAT, [1, 2, n_anchors], WEIGHTS.ravel()),
        helper.make_tensor("anchors", TensorProto.FLOAT, [1, 4, n_anchors], ANCHORS_CXCYWH.ravel()),
    ]
    graph = helper.make_graph(
        nodes,
        "tiny_detector",
        [helper.make_tensor_value_info("images", TensorProto.FLOAT, [1, 3, h, w])],
        [helper.make_tensor_value_info("output0", TensorProto.FLOAT, [1, 6, n_anchors])],
        inits,
    )
    model = helper.make_model(graph, opset_imports=[helper.make_opsetid("", 17)])
    model.ir_version = 8
    model.metadata_props.add(key="names", value="{0: 'robot', 1: 'ball'}")  # Ultralytics'
    onnx.save(model, str(path))
    if meta is not None:
        write_metadata(path, meta)
    return path


def tiny_heading_onnx(out_dir: Path) -> Path:
    """A random Lite0 at 32 px, exported as `camservo train orientation` exports it."""
    import torch

    from camservo.orient.config import OrientNetConfig
    from camservo.orient.estimator import export_onnx
    from camservo.orient.model import OrientationNet

    torch.manual_seed(0)
    cfg = OrientNetConfig(pretrained=False, crop_px=32, margin=0.15)
    net = OrientationNet(cfg)
    # Lite0's own initialisation gives features of about 1e-10: every crop the same
    # heading. Random convolutions and head make the heading depend on the crop.
    for module in net.modules():
        if isinstance(module, torch.nn.Conv2d):
            torch.nn.init.kaiming_normal_(module.weight)
    torch.nn.init.normal_(net.head.weight, std=0.05)
    checkpoint = out_dir / "orientation.pt"
    torch.save({"config": cfg.model_dump(), "state_dict": net.state_dict()}, checkpoint)
    return export_onnx(checkpoint, out_dir / "orientation.onnx")


def copy_with(path: Path, out: Path, **changes) -> Path:
    """A copy of an ONNX file whose metadata values are replaced by changes (raw strings)."""
    model = onnx.load(str(path))
    for prop in model.metadata_props:
        if prop.key in changes:
            prop.value = changes.pop(prop.key)
    for key, value in changes.items():
        model.metadata_props.add(key=key, value=value)
    onnx.save(model, str(out))
    return out


def without_metadata(path: Path, out: Path) -> Path:
    """A copy as exports before the metadata wrote it."""
    model = onnx.load(str(path))
    del model.metadata_props[:]
    onnx.save(model, str(out))
    return out


@pytest.mark.parametrize("meta", [HEADING, DETECTOR], ids=["heading", "detector"])
def test_every_field_round_trips_through_the_strings(meta):
    props = metadata_props(meta)
    assert set(props) == set(type(meta).model_fields)
    assert all(isinstance(v, str) for v in props.values())
    assert parse_metadata(props, type(meta), "m") == meta


def test_text_stays_text_and_numbers_are_json():
    props = metadata_props(HEADING)
    assert props["colour_order"] == "RGB" and props["layout"] == "NCHW"
    assert json.loads(props["input_hw"]) == [32, 32]
    assert float(props["crop_margin"]) == 0.15
    assert math.isclose(float(props["pixel_scale"]) * 255, 1.0)


def test_a_file_without_our_keys_has_no_metadata():
    assert parse_metadata({"names": "{0: 'robot'}", "stride": "32"}, DetectorModelMeta, "m") is None


@pytest.mark.parametrize(
    ("key", "value", "problem"),
    [
        ("crop_margin", "wide", "is not JSON"),
        ("crop_margin", "3", "less than or equal to 1"),
        ("input_hw", "[32]", "'input_hw'"),
        ("colour_order", "YUV", "'colour_order' = 'YUV'"),
        ("camservo_schema_version", "2", "'camservo_schema_version' = '2'"),
        ("camservo_schema", "camservo.detector", "'camservo_schema' = 'camservo.detector'"),
    ],
)
def test_malformed_metadata_is_one_line_naming_the_file_and_key(key, value, problem):
    props = metadata_props(HEADING) | {key: value}
    with pytest.raises(CamservoError, match=r"orientation model 'o\.onnx'") as err:
        parse_metadata(props, HeadingModelMeta, "orientation model 'o.onnx'")
    assert problem in str(err.value) and key in str(err.value) and "\n" not in str(err.value)


def test_a_missing_key_is_named():
    props = metadata_props(HEADING)
    del props["crop_margin"]
    with pytest.raises(CamservoError, match=r"'crop_margin'.*required"):
        parse_metadata(props, HeadingModelMeta, "m")


def test_writing_keeps_the_other_keys_and_replaces_ours(tmp_path):
    path = tiny_detector_onnx(tmp_path / "d.onnx")
    write_metadata(path, DETECTOR.model_copy(update={"score_threshold": 0.4}))
    props = {p.key: p.value for p in onnx.load(str(path)).metadata_props}
    assert props["names"] == "{0: 'robot', 1: 'ball'}"  # Ultralytics' own stays
    assert props["score_threshold"] == "0.4"
    keys = [p.key for p in onnx.load(str(path)).metadata_props]
    assert len(keys) == len(set(keys))  # replaced, not added twice


def test_copy_helpers(tmp_path):
    path = tiny_detector_onnx(tmp_path / "d.onnx")
    bare = without_metadata(path, tmp_path / "bare.onnx")
    assert list(onnx.load(str(bare)).metadata_props) == []
    changed = copy_with(path, tmp_path / "c.onnx", letterbox_fill="0")
    props = {p.key: p.value for p in onnx.load(str(changed)).metadata_props}
    assert props["letterbox_fill"] == "0"
