import numpy as np
import pytest

from camservo.io.recording import Recording
from camservo.spin.interpolate import interpolate_spins, linear_boxes
from camservo.spin.schema import SpinAnnotation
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
