"""Fuzz the spin step's files: annotations.json (what a person draws) and spins.json
(the recording's metadata) read by `label spins`, and the files it writes as the next
steps read them: rotation.json by the wander's turns, labels.json by the detector's
dataset.

Each is refused in one line (CamservoError), or works: labels on the recording's frames,
a turn model whose turns last a finite time."""

from __future__ import annotations

import json
import math
import shutil

import pytest
from hypothesis import given
from hypothesis import strategies as st

from camservo.config import load_json
from camservo.deployment import Deployment
from camservo.detect.config import DetectorTrainConfig
from camservo.detect.dataset import build_dataset, split_groups
from camservo.detect.sources import spin_images
from camservo.io.recording import Recording
from camservo.spin.schema import SPINS_FILE, RotationCalibration, SpinLabels
from camservo.spin.steps import label_spins
from camservo.wander.controller import WanderConfig, WanderController
from camservo.wander.geofence import Geofence
from fuzz.kit import (
    SPIN_ANNOTATIONS,
    SPIN_FRAMES,
    SPIN_SESSION,
    SPIN_WH,
    damaged_bytes,
    fuzz,
    json_values,
    mutated,
    refused_or_done,
    write_spin_recording,
)

FENCE = Geofence(image_wh=SPIN_WH, polygon_px=[(2, 2), (62, 2), (62, 46), (2, 46)])
ROTATION = {
    "schema": "camservo.rotation",
    "version": 1,
    "commanded_omega_radps": 1.5,
    "s_per_rad": 0.7,
    "s_per_rad_std": 0.01,
    "effective_omega_radps": 1.43,
    "per_spin_s_per_rad": [0.69, 0.71],
}
LABELS = {
    "schema": "camservo.spin_labels",
    "version": 1,
    "method": "linear",
    "image_wh": list(SPIN_WH),
    "frames": [
        {"frame": i, "spin": 0 if i < 12 else 1, "box_xyxy_px": [10 + i, 10, 22 + i, 22]}
        for i in range(2, 23, 4)
    ],
}


@pytest.fixture(scope="module")
def deploy(tmp_path_factory):
    root = tmp_path_factory.mktemp("spin_deploy")
    deploy = Deployment(root)
    write_spin_recording(deploy.spin_recording)
    return deploy


def as_file(valid: dict):
    text = json.dumps(valid).encode()
    dump = lambda d: json.dumps(d).encode()  # noqa: E731
    return st.one_of(
        st.just(text),
        mutated(valid, max_changes=1).map(dump),
        mutated(valid, max_changes=3).map(dump),
        damaged_bytes(text),
        json_values.map(dump),
    )


def _valid(doc: dict):
    return st.just(json.dumps(doc).encode())


# One of the two files changed, or both.
spin_files = st.one_of(
    st.tuples(as_file(SPIN_ANNOTATIONS), _valid(SPIN_SESSION)),
    st.tuples(_valid(SPIN_ANNOTATIONS), as_file(SPIN_SESSION)),
    st.tuples(as_file(SPIN_ANNOTATIONS), as_file(SPIN_SESSION)),
)


@fuzz(150)
@given(files=spin_files, method=st.sampled_from(["linear", "motion"]))
def test_label_spins_refuses_bad_files_in_one_line_or_labels_the_recording(deploy, files, method):
    annotations, session = files
    deploy.spin_annotations.parent.mkdir(parents=True, exist_ok=True)
    deploy.spin_annotations.write_bytes(annotations)
    (deploy.spin_recording / SPINS_FILE).write_bytes(session)
    for written in (deploy.spin_labels, deploy.rotation_calibration):
        written.unlink(missing_ok=True)
    done = refused_or_done(label_spins, deploy, method)
    if done is None:
        return
    labels = load_json(deploy.spin_labels, SpinLabels, "labels")
    rotation = load_json(deploy.rotation_calibration, RotationCalibration, "rotation")
    assert labels.frames and all(0 <= f.frame < SPIN_FRAMES for f in labels.frames)
    assert math.isfinite(rotation.s_per_rad) and rotation.s_per_rad > 0


@fuzz(80)
@given(data=as_file(ROTATION), angle_deg=st.floats(-360, 360), fence_side=st.booleans())
def test_a_rotation_file_is_refused_in_one_line_or_turns_for_a_finite_time(
    fuzz_dir, data, angle_deg, fence_side
):
    path = fuzz_dir / "rotation.json"
    path.write_bytes(data)
    rotation = refused_or_done(load_json, path, RotationCalibration, "rotation")
    if rotation is None:
        return
    controller = WanderController(FENCE, rotation, WanderConfig())
    twist = controller._start_turn(0.0, math.radians(angle_deg), "straight")
    assert math.isfinite(controller.turn.until_s)
    assert math.isfinite(twist.omega_radps)


@fuzz(60)
@given(data=as_file(LABELS))
def test_a_labels_file_is_refused_in_one_line_or_makes_a_dataset(deploy, fuzz_dir, data):
    deploy.spin_labels.parent.mkdir(parents=True, exist_ok=True)
    deploy.spin_labels.write_bytes(data)
    labels = refused_or_done(load_json, deploy.spin_labels, SpinLabels, "labels")
    if labels is None:
        return
    cfg = DetectorTrainConfig(crops_per_frame=1, crop_px=64, val_spins=1, min_epoch_crops=1)
    out = fuzz_dir / "dataset"

    def build() -> None:
        n_spins = max(f.spin for f in labels.frames) + 1
        with Recording(deploy.spin_recording) as rec:
            split = split_groups(list(range(n_spins)), cfg.val_spins)
            build_dataset(spin_images(rec, labels), cfg, out, split)

    refused_or_done(build)
    shutil.rmtree(out, ignore_errors=True)
