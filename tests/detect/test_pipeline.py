"""The whole detector step on tiny data, as a user runs it, with the network cut off.

A few seconds of wandering on the trained detector end the pipeline.
"""

import json
import subprocess
import sys
import textwrap

import pytest

PIPELINE = textwrap.dedent(
    """
    import socket, sys
    attempts = []
    def refuse(*args, **kwargs):
        attempts.append(repr(args)[:120])
        raise OSError("network disabled by the test")
    socket.socket.connect = refuse
    socket.create_connection = refuse
    socket.getaddrinfo = refuse

    from pathlib import Path
    import numpy as np
    from camservo.cli.main import main
    root = sys.argv[1]
    cfg = Path(root) / "deployment.yaml"
    for args in (
        ["spin", "-d", root],
        ["label", "spins", "-d", root],
        ["train", "detector", "-d", root],
        ["wander", "-d", root, "--minutes", "0.05"],
    ):
        sys.argv = ["camservo", *args]
        try:
            main()
        except SystemExit as done:
            assert done.code in (0, None), (args, done.code)
    print("NETWORK_ATTEMPTS", len(attempts), attempts[:3])
    """
)

TINY_DEPLOYMENT = """
sim:
  room: empty_room
  actors: false
  camera: {width_px: 160, height_px: 120, fps: 10}
spin: {places: 3, turns: 1, omega_radps: 3.0, settle_s: 0.2}
detector: {epochs: 1, crop_px: 64, batch: 8, frame_stride: 1, infer_imgsz: 160, min_val_map50: 0}
"""


@pytest.fixture(scope="module")
def tiny_deployment(tmp_path_factory):
    """Runs spin, label and train once, in a process whose sockets all fail."""
    root = tmp_path_factory.mktemp("tiny") / "deploy"
    root.mkdir()
    (root / "deployment.yaml").write_text(TINY_DEPLOYMENT)
    # A relative deployment path, as a user types it (Ultralytics treats those its own way).
    out = subprocess.run(
        [sys.executable, "-c", PIPELINE, "deploy"],
        capture_output=True,
        text=True,
        timeout=600,
        cwd=root.parent,
    )
    return root, out


@pytest.mark.slow
def test_spin_label_train_export_offline(tiny_deployment):
    root, out = tiny_deployment
    assert out.returncode == 0, out.stdout[-3000:] + out.stderr[-3000:]
    assert "NETWORK_ATTEMPTS 0" in out.stdout, out.stdout[-2000:]
    for path in (
        "spin/recording/spins.json",
        "spin/annotations.json",
        "spin/labels.json",
        "spin/rotation.json",
        "detector/detector.pt",
        "detector/detector.onnx",
        "detector/metrics.json",
        "detector/detector_config.yaml",
        "detector/detector_window.onnx",
        "wander/recording",
    ):
        assert (root / path).exists(), path
    metrics = json.loads((root / "detector/metrics.json").read_text())
    assert metrics["val_groups"] == [2] and metrics["train_images"] > 0
    rotation = json.loads((root / "spin/rotation.json").read_text())
    assert 0.2 < rotation["s_per_rad"] < 0.6  # about 1 / 3.0 rad/s, plus spin-up


def _max_edge_px(a, b):
    return max(abs(x - y) for x, y in zip(a.box.xyxy_px, b.box.xyxy_px, strict=True))


@pytest.mark.slow
def test_onnx_and_pytorch_give_the_same_boxes(tiny_deployment):
    root, out = tiny_deployment
    assert out.returncode == 0, out.stderr[-3000:]
    from camservo.detect.detector import OnnxDetector
    from camservo.detect.yolo import YoloDetector
    from camservo.io.recording import Recording

    # A barely trained model is unsure: a low threshold gives boxes to compare.
    torch_det = YoloDetector(root / "detector/detector.pt", imgsz=160, conf=0.01, iou=0.5)
    onnx_det = OnnxDetector(root / "detector/detector.onnx", conf=0.01, iou=0.5)
    with Recording(root / "spin/recording") as rec:
        frames = [rec.frame(i) for i in (0, len(rec) // 2, len(rec) - 1)]
    compared = 0
    for frame in frames:
        a = sorted(torch_det.detect(frame), key=lambda d: -d.score)[:5]
        b = onnx_det.detect(frame)
        for da in a:
            # Boxes past the frame's edge can clip to the same box: then the nearest score.
            match = min(b, key=lambda d: (round(_max_edge_px(d, da), 1), abs(d.score - da.score)))
            assert _max_edge_px(match, da) < 1.0
            assert match.score == pytest.approx(da.score, abs=0.01)
            compared += 1
    assert compared > 0
