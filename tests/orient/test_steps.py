"""label orientation and train orientation on a synthetic wander recording."""

import math

import cv2
import numpy as np
import pytest

from camservo.deployment import open_deployment
from camservo.errors import CamservoError
from camservo.events import Result
from camservo.io.recording import Recorder
from camservo.onnx import HeadingModelMeta, cpu_session, session_metadata
from camservo.orient.config import OrientLabelConfig, OrientNetConfig, OrientTrainConfig
from camservo.orient.steps import (
    OrientationLabels,
    crop_cache,
    label_orientation,
    read_wander_track,
    train_orientation_step,
)
from camservo.types import Box, Frame, Twist

W, H, FPS = 160, 120, 10


def blob_wander(seconds=60.0, turn_every_s=6.0, detect=True):
    """(frame, box, command) of a dot-headed blob that drives straight, turns on the spot,
    drives on, bouncing in the image."""
    rng = np.random.default_rng(0)
    u, v, phi = 80.0, 60.0, 0.3
    for i in range(int(seconds * FPS)):
        t = i / FPS
        turning = (t % turn_every_s) > turn_every_s - 1.0
        if turning:
            phi += 1.5 / FPS
        else:
            u += 30 * math.cos(phi) / FPS
            v -= 30 * math.sin(phi) / FPS
            if not (20 < u < W - 20 and 20 < v < H - 20):
                phi += math.pi
                u, v = float(np.clip(u, 21, W - 21)), float(np.clip(v, 21, H - 21))
        img = np.full((H, W, 3), 90, np.uint8) + rng.integers(0, 8, (H, W, 3), dtype=np.uint8)
        cv2.circle(img, (int(u), int(v)), 9, (30, 30, 30), -1)
        tip = (int(u + 6 * math.cos(phi)), int(v - 6 * math.sin(phi)))
        cv2.circle(img, tip, 3, (220, 220, 220), -1)
        box = Box(u - 10, v - 10, u + 10, v + 10) if detect else None
        yield Frame(img, t, i), box, Twist(0.0, 1.5) if turning else Twist(0.3, 0.0)


def write_wander(path, seconds=60.0, turn_every_s=6.0, detect=True):
    with Recorder(path) as rec:
        for frame, box, command in blob_wander(seconds, turn_every_s, detect):
            rec.write_frame(frame)
            rec.write_detection(frame.t_s, box, 0.9)
            rec.write_command(frame.t_s, command)


@pytest.fixture
def deploy(tmp_path):
    d = open_deployment(tmp_path / "d", create=True)
    write_wander(d.wander_recording)
    return d


def test_labels_skip_turns_and_match_the_motion(deploy):
    labels = label_orientation(
        deploy, OrientLabelConfig(interval_s=0.5, min_move_px=5, turn_pad_s=0.3)
    )
    loaded = OrientationLabels.load(deploy.orientation_labels)
    np.testing.assert_array_equal(loaded.phi_rad, labels.phi_rad)
    t = labels.times_s
    in_turn = (t % 6.0) > 5.0
    assert np.isnan(labels.phi_rad[in_turn]).all()
    assert 0.3 < labels.labelled.size / len(t) < 0.9


def test_no_detections_means_a_clear_error(tmp_path):
    d = open_deployment(tmp_path / "d", create=True)
    write_wander(d.wander_recording, seconds=5, detect=False)
    with pytest.raises(CamservoError, match="gave no labelled frames"):
        label_orientation(d, OrientLabelConfig())


def test_missing_recording_names_the_step(tmp_path):
    d = open_deployment(tmp_path, create=True)
    with pytest.raises(CamservoError, match="run `camservo wander` first"):
        label_orientation(d, OrientLabelConfig())
    with pytest.raises(CamservoError, match="run `camservo label orientation` first"):
        OrientationLabels.load(d.orientation_labels)


def test_train_step_writes_model_onnx_and_metrics(tmp_path):
    deploy = open_deployment(tmp_path / "d", create=True)
    write_wander(deploy.wander_recording, seconds=30.0)
    label_orientation(deploy, OrientLabelConfig(min_move_px=5))
    cfg = OrientTrainConfig(
        net=OrientNetConfig(crop_px=32),
        frozen_blocks=15,
        epochs=1,
        min_steps=0,
        batch=32,
        workers=0,
        test_minutes=0.2,
    )
    metrics = train_orientation_step(deploy, cfg, "tiny")
    out = deploy.orient_dir / "tiny"
    for name in (
        "orientation.pt",
        "orientation.onnx",  # its crop and normalisation inside: no sidecar JSON
        "metrics.json",
        "orient_config.yaml",
    ):
        assert (out / name).is_file(), name
    assert not (out / "orientation.json").exists()
    session = cpu_session(out / "orientation.onnx", "heading model")
    assert session_metadata(session, HeadingModelMeta, "heading model") is not None
    assert metrics["test_frames"] > 0 and metrics["train_frames"] > metrics["val_frames"] > 0
    assert set(metrics["test_vs_labels"]) == {"median_deg", "p90_deg", "flip_rate", "n"}
    assert list(deploy.orient_dir.glob("crops_32px_*.npy"))  # cropped once, cached
    assert list(deploy.orient_dir.glob("features_*.npz"))  # the frozen blocks run once


def test_empty_recording_is_a_clear_error(tmp_path):
    d = open_deployment(tmp_path / "d", create=True)
    with Recorder(d.wander_recording):
        pass
    with pytest.raises(CamservoError, match="has no frames"):
        label_orientation(d, OrientLabelConfig())


def test_one_read_gives_labels_for_any_settings_with_crops_of_their_own(deploy):
    track = read_wander_track(deploy)
    loose = track.labels(OrientLabelConfig(min_move_px=5))
    strict = track.labels(OrientLabelConfig(min_move_px=5, interval_s=1.5))
    assert loose.labelled.size != strict.labelled.size
    np.testing.assert_array_equal(
        loose.phi_rad, label_orientation(deploy, OrientLabelConfig(min_move_px=5)).phi_rad
    )
    a = crop_cache(deploy, loose, 16, 0.15)
    b = crop_cache(deploy, strict, 16, 0.15)
    assert (len(a), len(b)) == (loose.labelled.size, strict.labelled.size)
    assert len(list(deploy.orient_dir.glob("crops_16px_*.npy"))) == 2
    np.testing.assert_array_equal(crop_cache(deploy, loose, 16, 0.15), a)  # from the cache


def test_the_label_step_reports_labels_per_sector_and_size_band(deploy):
    results: list[Result] = []
    labels = label_orientation(
        deploy, OrientLabelConfig(min_move_px=5), events=lambda e: results.append(e)
    )
    (result,) = [e for e in results if isinstance(e, Result)]
    per_sector = result.figures["labels_per_sector"]
    assert len(per_sector) == 12 and sum(per_sector) == labels.labelled.size
    assert result.figures["min_labels_per_sector"] == min(per_sector)
    assert sum(result.figures["band_labelled"].values()) == labels.labelled.size
    assert "emptiest 30-degree sector" in result.message
