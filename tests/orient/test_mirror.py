"""Left-right mirror augmentation: the flipped crop's heading is pi - phi."""

import math

import cv2
import numpy as np
import pytest
import torch

from camservo.orient.dataset import CropDataset, mirrored_phi, plain_transform

SIZE = 32


def dot_at(phi):
    """A bright dot 10 px from the crop's centre along image heading phi."""
    img = np.zeros((SIZE, SIZE, 3), np.uint8)
    c = SIZE / 2
    cv2.circle(
        img, (round(c + 10 * math.cos(phi)), round(c - 10 * math.sin(phi))), 2, (255,) * 3, -1
    )
    return img


def heading_of_dot(chw: torch.Tensor) -> float:
    """atan2(-dv, du) of the brightest spot against the centre (DESIGN.md section 2)."""
    gray = chw.float().mean(0).numpy()
    v, u = np.unravel_index(np.argmax(cv2.GaussianBlur(gray, (5, 5), 0)), gray.shape)
    return math.atan2(-(v - (SIZE - 1) / 2), u - (SIZE - 1) / 2) % (2 * math.pi)


@pytest.mark.parametrize("phi", [0.0, 0.3, math.pi / 2, 2.5, math.pi, 4.0, 5.9])
def test_the_mirrored_heading_is_the_flipped_pictures_heading(phi):
    flipped = torch.from_numpy(dot_at(phi).transpose(2, 0, 1).copy()).flip(-1)
    want = float(mirrored_phi(torch.tensor(phi)))
    assert 0 <= want < 2 * math.pi
    assert abs(math.remainder(heading_of_dot(flipped) - want, 2 * math.pi)) < 0.2


def test_the_dataset_mirrors_about_half_and_keeps_labels_matching():
    torch.manual_seed(0)
    phis = np.linspace(0.1, 6.0, 40)
    crops = np.stack([dot_at(p) for p in phis])
    ds = CropDataset(crops, phis, lambda x: x, mirror=True)
    mirrored = 0
    for i, phi in enumerate(phis):
        image, label = ds[i]
        assert abs(math.remainder(heading_of_dot(image) - float(label), 2 * math.pi)) < 0.2
        mirrored += abs(math.remainder(float(label) - phi, 2 * math.pi)) > 1e-4
    assert 8 < mirrored < 32
    plain = CropDataset(crops, phis, plain_transform())  # mirror is off by default
    assert all(abs(float(plain[i][1]) - p) < 1e-6 for i, p in enumerate(phis))
