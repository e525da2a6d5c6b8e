"""The cached features of the frozen blocks: exact, keyed on what decides them, robust."""

import math

import numpy as np
import pytest
import torch
from tests.orient.test_train import SIZE, arrow

from camservo.events import Message
from camservo.orient.config import OrientNetConfig, OrientTrainConfig
from camservo.orient.features import cache_key, cached_features
from camservo.orient.model import OrientationNet
from camservo.orient.train import train_orientation

TRAIN = np.arange(24)


def cfg(**over) -> OrientTrainConfig:
    base = {
        "net": OrientNetConfig(crop_px=SIZE, margin=0.0),
        "frozen_blocks": 15,
        "feature_copies": 2,
        "workers": 0,
        "epochs": 2,
        "min_steps": 0,
        "batch": 8,
    }
    return OrientTrainConfig(**(base | over))


@pytest.fixture(scope="module")
def crops():
    phi = np.random.default_rng(0).uniform(0, 2 * math.pi, 32)
    return np.stack([arrow(p) for p in phi]), phi


@pytest.mark.parametrize("frozen", [0, 5, 11, 16])
def test_network_after_the_frozen_blocks_gives_the_whole_networks_output(frozen):
    net = OrientationNet(OrientNetConfig(crop_px=SIZE)).eval()
    x = torch.randn(3, 3, SIZE, SIZE)
    with torch.no_grad():
        split = net.forward_after(net.frozen_prefix(frozen)(x), frozen)
        assert torch.allclose(split, net(x), atol=1e-5)


def test_frozen_blocks_need_the_pretrained_lite0():
    with pytest.raises(ValueError, match="frozen_blocks needs the pretrained"):
        OrientTrainConfig(net=OrientNetConfig(pretrained=False), frozen_blocks=15)
    assert OrientTrainConfig(net=OrientNetConfig(pretrained=False), frozen_blocks=None)


def test_cache_key_changes_with_the_crops_the_backbone_split_and_the_augmentations(crops):
    images, phi = crops
    key = cache_key(images, phi, TRAIN, cfg())
    other_crops = images.copy()
    other_crops[0, 0, 0, 0] ^= 1
    changed = [
        cache_key(other_crops, phi, TRAIN, cfg()),
        cache_key(images, phi + 0.1, TRAIN, cfg()),
        cache_key(images, phi, TRAIN[:-1], cfg()),
        cache_key(images, phi, TRAIN, cfg(frozen_blocks=14)),
        cache_key(images, phi, TRAIN, cfg(net=OrientNetConfig(crop_px=48, margin=0.0))),
        cache_key(images, phi, TRAIN, cfg(feature_copies=3)),
        cache_key(images, phi, TRAIN, cfg(mirror=False)),
        cache_key(images, phi, TRAIN, cfg(box_jitter=0.1)),
        cache_key(images, phi, TRAIN, cfg(erase_p=0.2)),
        cache_key(images, phi, TRAIN, cfg(seed=1)),
    ]
    assert key not in changed and len(set(changed)) == len(changed)
    # Settings that do not touch the features keep the cache.
    assert cache_key(images, phi, TRAIN, cfg(lr=1e-4, epochs=9, patience=1)) == key


def test_features_are_computed_once_and_read_back_the_same(crops, tmp_path):
    images, phi = crops
    first = cached_features(images, phi, TRAIN, cfg(), tmp_path)
    (path,) = tmp_path.glob("features_*.npz")
    assert first.plain.shape[0] == len(images) and first.augmented.shape[:2] == (1, len(TRAIN))
    stamp = path.stat().st_mtime_ns
    again = cached_features(images, phi, TRAIN, cfg(), tmp_path)
    assert path.stat().st_mtime_ns == stamp  # read, not computed again
    np.testing.assert_array_equal(again.plain, first.plain)
    np.testing.assert_array_equal(again.augmented_phi_rad, first.augmented_phi_rad)


def test_mirrored_copies_carry_mirrored_headings(crops, tmp_path):
    images, phi = crops
    features = cached_features(images, phi, TRAIN, cfg(feature_copies=3), tmp_path)
    copy_phi = features.augmented_phi_rad
    mirrored = np.remainder(math.pi - phi[TRAIN], 2 * math.pi)
    same = np.isclose(copy_phi, phi[TRAIN], atol=1e-5)
    flipped = np.isclose(copy_phi, mirrored, atol=1e-5)
    assert np.all(same | flipped) and flipped.any() and same.any()


@pytest.mark.parametrize("damage", ["truncated", "garbage", "empty"])
def test_a_corrupt_cache_is_computed_again_with_a_warning(crops, tmp_path, damage):
    images, phi = crops
    good = cached_features(images, phi, TRAIN, cfg(), tmp_path)
    (path,) = tmp_path.glob("features_*.npz")
    data = path.read_bytes()
    path.write_bytes(
        {"truncated": data[: len(data) // 2], "garbage": b"x" * 100, "empty": b""}[damage]
    )
    events = []
    again = cached_features(images, phi, TRAIN, cfg(), tmp_path, events.append)
    (warning,) = [e for e in events if isinstance(e, Message)]
    assert warning.level == "warn" and "unreadable" in warning.text and str(path) in warning.text
    np.testing.assert_array_equal(again.plain, good.plain)
    assert len(list(tmp_path.glob("features_*.npz"))) == 1


@pytest.mark.slow
def test_training_on_cached_features_learns_and_touches_only_the_last_blocks(crops, tmp_path):
    images, phi = crops
    # 40 epochs were still improving at the last and left 8 held-out crops at 31 to 46
    # degrees, by machine and thread count; 80 gave 3 to 22 over three seeds, 1 and 2
    # threads.
    settings = cfg(frozen_blocks=14, epochs=80, patience=0, lr=3e-3, feature_copies=1)
    result = train_orientation(images, phi, TRAIN, np.arange(24, 32), settings, tmp_path)
    trained = torch.load(result.checkpoint, weights_only=True)["state_dict"]
    start = OrientationNet(settings.net).state_dict()
    stem = "features.net._conv_stem.weight"
    early = "features.net._blocks.13._project_conv.weight"
    late = "features.net._blocks.14._project_conv.weight"
    assert torch.equal(trained[stem], start[stem]) and torch.equal(trained[early], start[early])
    assert not torch.equal(trained[late], start[late])
    assert result.val["median_deg"] < 45.0  # a guess at random errs 90 degrees at the median


def test_training_stops_after_patience_epochs_without_improvement(crops, tmp_path):
    images, phi = crops
    settings = cfg(epochs=50, patience=2, lr=1e-9)  # nothing can improve on epoch 1 much
    epochs_seen = []
    train_orientation(
        images,
        phi,
        TRAIN,
        np.arange(24, 32),
        settings,
        tmp_path,
        lambda e, n, v: epochs_seen.append(e),
    )
    assert len(epochs_seen) < 50
