"""Training and both inference backends on tiny synthetic crops."""

import math

import cv2
import numpy as np
import pytest
from torch.utils.data import DataLoader

import camservo.orient.train as train_mod
from camservo.orient.config import OrientNetConfig, OrientTrainConfig
from camservo.orient.dataset import CropDataset, plain_transform
from camservo.orient.estimator import (
    OnnxOrientationEstimator,
    TorchOrientationEstimator,
    export_onnx,
    load_checkpoint,
)
from camservo.orient.train import (
    predict,
    predict_with_confidence,
    train_orientation,
)
from camservo.types import Box, Frame

SIZE = 32  # the smallest crop OrientNetConfig allows: Lite0 trains on it in about a second


def arrow(phi):
    """A bright arrow pointing along image heading phi on a dark crop."""
    img = np.full((SIZE, SIZE, 3), 40, np.uint8)
    c = SIZE / 2
    tip = (int(c + 12 * math.cos(phi)), int(c - 12 * math.sin(phi)))
    tail = (int(c - 8 * math.cos(phi)), int(c + 8 * math.sin(phi)))
    cv2.arrowedLine(img, tail, tip, (230, 230, 230), 3, tipLength=0.5)
    return img


def two_epochs(batch: int) -> OrientTrainConfig:
    """Two epochs of the whole untrained network on SIZE px crops, in this process."""
    return OrientTrainConfig(
        net=OrientNetConfig(pretrained=False, crop_px=SIZE, margin=0.0),
        frozen_blocks=None,
        epochs=2,
        min_steps=0,
        batch=batch,
        workers=0,
    )


@pytest.fixture(scope="module")
def trained(tmp_path_factory):
    rng = np.random.default_rng(0)
    phi = rng.uniform(0, 2 * math.pi, 48)
    crops = np.stack([arrow(p) for p in phi])
    cfg = two_epochs(batch=16)
    out = tmp_path_factory.mktemp("orient")
    result = train_orientation(crops, phi, np.arange(40), np.arange(40, 48), cfg, out)
    return result, out


def test_training_keeps_the_best_checkpoint_and_its_metrics(trained):
    result, out = trained
    assert result.checkpoint.is_file()
    assert (out / "train_metrics.json").is_file()
    assert 1 <= result.best_epoch <= 2
    assert set(result.val) == {"median_deg", "p90_deg", "flip_rate", "n"}
    assert result.train_s > 0


def test_onnx_export_matches_pytorch(trained):
    result, out = trained
    assert load_checkpoint(result.checkpoint).cfg.mirror_average  # the graph reads both
    onnx_path = export_onnx(result.checkpoint, out / "orientation.onnx")
    frame = Frame(np.ascontiguousarray(np.tile(arrow(1.0), (3, 3, 1))), 0.0, 0)
    boxes = [Box(32, 32, 64, 64), Box(0, 0, 32, 32), Box(40, 30, 70, 60)]
    torch_out = TorchOrientationEstimator(result.checkpoint).estimate_batch(frame, boxes)
    onnx_out = OnnxOrientationEstimator(onnx_path).estimate_batch(frame, boxes)
    for (p1, c1), (p2, c2) in zip(torch_out, onnx_out, strict=True):
        assert min(abs(p1 - p2), 2 * math.pi - abs(p1 - p2)) < 1e-4
        assert c1 == pytest.approx(c2, abs=1e-4)
        assert 0 <= p1 < 2 * math.pi and 0 <= c1 <= 1


def test_estimate_one_box_and_an_empty_batch(trained):
    result, _ = trained
    est = TorchOrientationEstimator(result.checkpoint)
    frame = Frame(np.ascontiguousarray(np.tile(arrow(2.0), (2, 2, 1))), 0.0, 0)
    phi, conf = est.estimate(frame, Box(0, 0, 32, 32))
    assert 0 <= phi < 2 * math.pi and 0 <= conf <= 1
    assert est.estimate_batch(frame, []) == []


def test_batch_prediction_gives_the_estimators_headings_and_confidences(trained):
    result, _ = trained
    phi = np.array([0.5, 2.0, 4.0])
    crops = np.stack([arrow(p) for p in phi])
    loader = DataLoader(CropDataset(crops, phi, plain_transform()), batch_size=2)
    net = load_checkpoint(result.checkpoint)
    phi_hat, conf = predict_with_confidence(net, loader)
    assert np.array_equal(phi_hat, predict(net, loader))
    est = TorchOrientationEstimator(result.checkpoint)
    for crop, p, c in zip(crops, phi_hat, conf, strict=True):
        frame = Frame(np.ascontiguousarray(crop), 0.0, 0)
        p_est, c_est = est.estimate(frame, Box(0, 0, SIZE, SIZE))
        assert abs(math.remainder(p - p_est, 2 * math.pi)) < 1e-4
        assert c == pytest.approx(c_est, abs=1e-4)
    empty = DataLoader(CropDataset(crops[:0], phi[:0], plain_transform()), batch_size=2)
    assert [len(a) for a in predict_with_confidence(net, empty)] == [0, 0]


def test_bad_checkpoint_is_one_line(tmp_path):
    from camservo.errors import CamservoError

    bad = tmp_path / "orientation.pt"
    bad.write_bytes(b"not a checkpoint")
    with pytest.raises(CamservoError, match="cannot be loaded"):
        TorchOrientationEstimator(bad)


def test_training_without_validation_frames_keeps_the_last_epoch(tmp_path):
    """val_share 0 leaves no validation set: the last epoch's weights are kept."""
    phi = np.linspace(0, 2 * math.pi, 16, endpoint=False)
    crops = np.stack([arrow(p) for p in phi])
    cfg = two_epochs(batch=8)
    result = train_orientation(crops, phi, np.arange(16), np.arange(0), cfg, tmp_path)
    assert result.best_epoch == 2 and result.val == {}
    assert result.checkpoint.is_file()


@pytest.mark.parametrize("frozen_blocks", [None, 15])
def test_balanced_training_draws_rare_sectors_as_often_as_common_ones(
    tmp_path, monkeypatch, frozen_blocks
):
    # 90 % of the labels point right, 10 % up: balanced, each epoch sees about as many of each.
    phi = np.radians(np.r_[np.full(54, 5.0), np.full(6, 95.0)]).astype(np.float32)
    crops = np.stack([arrow(p) for p in phi])
    seen: list[np.ndarray] = []
    real_step = train_mod._step

    def counting_step(cfg, net, optimiser, schedule, output, target):
        seen.append(target.numpy().copy())
        real_step(cfg, net, optimiser, schedule, output, target)

    monkeypatch.setattr(train_mod, "_step", counting_step)
    pretrained = frozen_blocks is not None
    cfg = two_epochs(8).model_copy(
        update={
            "frozen_blocks": frozen_blocks,
            "mirror": False,
            "feature_copies": 1,
            "net": OrientNetConfig(pretrained=pretrained, crop_px=SIZE, margin=0.0),
        }
    )
    idx = np.arange(len(phi))
    train_orientation(crops, phi, idx, idx[:4], cfg, tmp_path)
    drawn = np.degrees(np.concatenate(seen))
    up_share = float(np.mean((drawn > 90) & (drawn < 100)))
    assert 0.3 < up_share < 0.7  # unbalanced it would be 0.1
