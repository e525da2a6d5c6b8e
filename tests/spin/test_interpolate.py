import math
import re
import shutil

import cv2
import numpy as np
import pytest

from camservo.config import load_json, write_json
from camservo.events import Message
from camservo.io.recording import Recording
from camservo.paths import DeploymentPaths
from camservo.spin.interpolate import _changed_mask, interpolate_spins, linear_boxes
from camservo.spin.schema import (
    SPINS_FILE,
    DrawnBox,
    SpinAnnotation,
    SpinAnnotations,
    SpinLabels,
    SpinSession,
    SpinSpan,
)
from camservo.spin.steps import label_spins, load_annotations
from camservo.types import Box
from spinkit import ROBOT_BGR, record_spins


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
        motion, counts = interpolate_spins(rec, annotations, "motion")
    fallbacks = sum(c.fallbacks for c in counts)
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
        boxes, counts = interpolate_spins(rec, ann, "motion")
    assert counts[0].refined == 0 and counts[0].frames == len(boxes)
    assert all(b == Box(100, 10, 120, 30) for _, b in boxes.values())


def _long_robot(place, k, n, pivot_px):
    """A 36 x 14 px body turning about a point pivot_px behind its middle, its ground
    squashed to 0.6 in height as a tilted camera sees it: polygon and true box."""
    a = 2 * math.pi * k / n
    fwd, side = np.array([math.cos(a), math.sin(a)]), np.array([-math.sin(a), math.cos(a)])
    middle = np.array(place, float) + pivot_px * fwd * [1, 0.6]
    corners = [
        middle + (sl * 18 * fwd + ss * 7 * side) * [1, 0.6]
        for sl, ss in ((1, 1), (1, -1), (-1, -1), (-1, 1))
    ]
    poly = np.round(corners).astype(np.int32)
    return poly, Box(poly[:, 0].min(), poly[:, 1].min(), poly[:, 0].max() + 1, poly[:, 1].max() + 1)


PLACES = [(40, 40), (115, 75), (45, 90)]


@pytest.fixture
def pivot_spins(tmp_path):
    """Three one-turn spins of a long robot turning about its rear (recording, annotations,
    true boxes)."""

    def draw(image, place, k):
        poly, box = _long_robot(place, k, 36, pivot_px=11)
        cv2.fillPoly(image, [poly], ROBOT_BGR)
        return box

    annotations, truth = record_spins(tmp_path / "pivot", PLACES, 36, draw, seed=1)
    return tmp_path / "pivot", annotations, truth


def test_motion_method_finds_a_robot_that_turns_about_its_rear(pivot_spins):
    path, annotations, truth = pivot_spins
    with Recording(path) as rec:
        linear, _ = interpolate_spins(rec, annotations, "linear")
        motion, counts = interpolate_spins(rec, annotations, "motion")
    ious = np.array([motion[i][1].iou(truth[i]) for i in truth])
    # The box swings around the turning point: the straight line between the drawn boxes
    # misses it for much of the turn; the boxes refined about the turning point do not.
    assert np.mean([linear[i][1].iou(truth[i]) < 0.5 for i in truth]) > 0.2
    assert np.median(ious) > 0.9 and np.mean(ious < 0.5) == 0
    assert sum(c.refined for c in counts) > 0.9 * len(truth)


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


class _Drawer:
    """An operator that draws the asked-for boxes: a fixed box on each frame asked for."""

    def __init__(self, box):
        self.box, self.asked = box, []

    def draw_more_spin_boxes(self, deploy, requests, events):
        self.asked.extend(requests)
        ann = load_annotations(deploy)
        spins = list(ann.spins)
        for k, frame in requests:
            more = [*spins[k].more_boxes, DrawnBox(frame=frame, box_xyxy_px=self.box)]
            spins[k] = spins[k].model_copy(update={"more_boxes": more})
        write_json(ann.model_copy(update={"spins": spins}), deploy.spin_annotations)
        return len(requests)


def test_an_unreliable_spin_asks_for_one_more_box_and_labels_through_it(tmp_path, spin_recording):
    path, annotations, _ = spin_recording
    # A spin annotated where no robot is: no frame finds it, so the step asks for a box
    # in the middle of the spin, and labels through it once drawn.
    empty = annotations.spins[0].model_copy(
        update={"first_box_xyxy_px": (100, 10, 120, 30), "last_box_xyxy_px": (100, 10, 120, 30)}
    )
    ann = annotations.model_copy(update={"spins": [empty, *annotations.spins[1:]]})
    deploy = _deployment(tmp_path, path, ann)
    drawer = _Drawer((104, 12, 124, 32))
    summary = label_spins(deploy, "motion", operator=drawer)
    middle = (empty.first_frame + empty.last_frame) // 2
    assert drawer.asked == [(0, middle)]  # the reliable spins ask for nothing
    boxes = {f.frame: Box.from_xyxy(f.box_xyxy_px) for f in summary.labels.frames}
    assert boxes[middle] == Box(104, 12, 124, 32)
    assert boxes[empty.first_frame] == Box(100, 10, 120, 30)
    # Without an operator to draw it, the step says which frame wants a box.
    events = []
    deploy2 = _deployment(tmp_path / "again", path, ann)
    label_spins(deploy2, "motion", events.append)
    warned = [e.text for e in events if isinstance(e, Message) and e.level == "warn"]
    assert len(warned) == 1 and f"draw one more box on frame {middle}" in warned[0]
    # The ask is in the labels file too, for the operator's page to open that frame.
    labels = load_json(deploy2.spin_labels, SpinLabels, "labels")
    assert [(w.spin, w.frame) for w in labels.wanted_boxes] == [(0, middle)]
    again = load_json(deploy.spin_labels, SpinLabels, "labels").wanted_boxes
    assert middle not in [w.frame for w in again]  # drawn there: never asked again


def test_a_box_drawn_outside_its_spin_is_refused(spin_recording):
    _, annotations, _ = spin_recording
    spin = annotations.spins[0]
    bad = spin.model_copy(
        update={"more_boxes": [DrawnBox(frame=spin.last_frame + 1, box_xyxy_px=(1, 1, 9, 9))]}
    )
    with pytest.raises(ValueError, match="lies outside the spin"):
        SpinAnnotations.model_validate(
            annotations.model_copy(update={"spins": [bad]}).model_dump(by_alias=True)
        )


def test_a_passer_by_next_to_a_robot_turning_about_its_middle_is_left_out(tmp_path):
    """A round robot's boxes all overlap the straight line between the drawn ones, so a
    box that a passer-by joined (and that the line does not overlap) is dropped."""

    def draw(image, place, k):
        cv2.circle(image, place, 9, ROBOT_BGR, -1)
        u, v = place
        if place == (115, 75) and 30 <= k < 33:  # someone walks past, touching it
            cv2.rectangle(image, (u - 9, v - 34), (u + 13, v - 8), (40, 30, 20), -1)
        return Box(u - 9, v - 9, u + 10, v + 10)

    path = tmp_path / "passer"
    annotations, truth = record_spins(path, PLACES, 80, draw, seed=2)
    with Recording(path) as rec:
        motion, _ = interpolate_spins(rec, annotations, "motion")
    assert min(motion[i][1].iou(truth[i]) for i in truth) > 0.7


def test_a_thin_part_little_unlike_the_floor_is_kept_without_growing_the_rest():
    """A dark body with a light arm 4 px thick and 15 px long beside it (a light part on a
    light floor, under the per-pixel threshold): the changed mask reaches along the arm,
    and no more than a pixel past the body's other edges."""
    rng = np.random.default_rng(0)
    background = np.full((80, 80, 3), 120.0, np.float32)
    crop = background + rng.normal(0, 6, background.shape)
    crop[30:45, 25:55] -= 80  # the body: far from the floor
    crop[36:40, 55:70] += 14  # the arm
    mask = _changed_mask(np.clip(crop, 0, 255).astype(np.uint8), background)
    rows, cols = np.nonzero(mask)
    assert cols.max() + 1 >= 66  # most of the arm is in
    assert rows.min() in (29, 30) and rows.max() + 1 in (45, 46) and cols.min() in (24, 25)
