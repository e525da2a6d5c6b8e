import re
import shutil

import numpy as np
import pytest

from camservo.config import write_json
from camservo.events import Message
from camservo.io.recording import Recording
from camservo.paths import DeploymentPaths
from camservo.spin.interpolate import interpolate_spins, linear_boxes
from camservo.spin.schema import SPINS_FILE, SpinAnnotation, SpinSession, SpinSpan
from camservo.spin.steps import label_spins
from camservo.types import Box


def test_linear_boxes_run_edge_by_edge_from_first_to_last():
    spin = SpinAnnotation(
        first_frame=10,
        last_frame=14,
        first_box_xyxy_px=(0, 0, 4, 4),
        last_box_xyxy_px=(4, 8, 12, 12),
    )
    boxes = linear_boxes(spin)
    assert sorted(boxes) == [10, 11, 12, 13, 14]
    assert boxes[10] == Box(0, 0, 4, 4)
    assert boxes[12] == Box(2, 4, 8, 8)
    assert boxes[14] == Box(4, 8, 12, 12)


def _median_iou(boxes, truth):
    return float(np.median([boxes[i][1].iou(truth[i]) for i in truth]))


def test_motion_method_follows_the_changing_silhouette(spin_recording):
    path, annotations, truth = spin_recording
    with Recording(path) as rec:
        linear, _ = interpolate_spins(rec, annotations, "linear")
        motion, fallbacks = interpolate_spins(rec, annotations, "motion")
    assert set(linear) == set(motion) == set(truth)
    assert _median_iou(linear, truth) < 0.8
    assert _median_iou(motion, truth) > 0.95
    assert fallbacks < len(truth) // 10
    # Each frame is labelled with the spin it belongs to.
    assert {k for k, _ in motion.values()} == {0, 1, 2}


def test_motion_method_keeps_the_linear_box_when_nothing_changed(spin_recording):
    path, annotations, _ = spin_recording
    # Annotate a spin where no robot is: there is no motion to refine with.
    empty = annotations.spins[0].model_copy(
        update={"first_box_xyxy_px": (100, 10, 120, 30), "last_box_xyxy_px": (100, 10, 120, 30)}
    )
    ann = annotations.model_copy(update={"spins": [empty]})
    with Recording(path) as rec:
        boxes, fallbacks = interpolate_spins(rec, ann, "motion")
    assert fallbacks == len(boxes)
    assert all(b == Box(100, 10, 120, 30) for _, b in boxes.values())


@pytest.mark.parametrize("method", ["linear", "motion"])
def test_every_frame_between_first_and_last_gets_a_box(spin_recording, method):
    path, annotations, _ = spin_recording
    with Recording(path) as rec:
        boxes, _ = interpolate_spins(rec, annotations, method)
    for spin in annotations.spins:
        assert all(i in boxes for i in range(spin.first_frame, spin.last_frame + 1))


def _damage(path, frame):
    """Flip a byte inside the JPEG of one frame (each frame's checksum comment marks it)."""
    mcap = next(path.glob("*.mcap"))
    data = bytearray(mcap.read_bytes())
    data[[m.start() for m in re.finditer(rb"camservo crc32=", data)][frame] + 300] ^= 0x5A
    mcap.write_bytes(bytes(data))


def _deployment(tmp_path, recording, annotations):
    deploy = DeploymentPaths(tmp_path / "deploy")
    deploy.spin_recording.parent.mkdir(parents=True)
    shutil.copytree(recording, deploy.spin_recording)
    spans = [
        SpinSpan(
            first_frame=s.first_frame,
            last_frame=s.last_frame,
            t_first_s=s.first_frame * 0.1,
            t_last_s=s.last_frame * 0.1,
        )
        for s in annotations.spins
    ]
    session = SpinSession(
        image_wh=annotations.image_wh, commanded_omega_radps=1.5, turns=1, spins=spans
    )
    write_json(session, deploy.spin_recording / SPINS_FILE)
    write_json(annotations, deploy.spin_annotations)
    return deploy


@pytest.mark.parametrize("method", ["linear", "motion"])
def test_a_damaged_frame_gets_no_label_and_the_step_says_so(tmp_path, spin_recording, method):
    path, annotations, _ = spin_recording
    bad = annotations.spins[1].first_frame + 5
    _damage(path, bad)
    deploy = _deployment(tmp_path, path, annotations)
    events = []
    summary = label_spins(deploy, method, events.append)
    labelled = {f.frame for f in summary.labels.frames}
    spin_frames = {i for s in annotations.spins for i in range(s.first_frame, s.last_frame + 1)}
    assert labelled == spin_frames - {bad}
    warnings = [e.text for e in events if isinstance(e, Message) and e.level == "warn"]
    with Recording(path) as rec:
        frames = len(rec)
    assert warnings == [
        f"1 of the {frames} frames of recording {str(deploy.spin_recording)!r} "
        f"were unreadable and skipped (frames {bad}: its bytes fail their checksum)"
    ]
