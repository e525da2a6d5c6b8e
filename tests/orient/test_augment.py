"""The augmentations beyond the paper's: box jitter keeps the heading, erasing hides a part."""

import math

import numpy as np
import pytest
import torch

from camservo.orient.crops import IMAGENET_MEAN_RGB, IMAGENET_STD_RGB
from camservo.orient.dataset import train_augmentations


def two_dots(phi_rad: float, size_px: int = 96) -> torch.Tensor:
    """A red dot at the centre and a blue one ahead of it along phi (image heading)."""
    image = torch.zeros(3, size_px, size_px, dtype=torch.uint8)
    c, r = size_px // 2, size_px // 3
    u, v = c + round(r * math.cos(phi_rad)), c - round(r * math.sin(phi_rad))
    image[0, c - 2 : c + 3, c - 2 : c + 3] = 255
    image[2, v - 2 : v + 3, u - 2 : u + 3] = 255
    return image


def centroid(weights: torch.Tensor) -> np.ndarray:
    w = weights.clamp(min=0).numpy()
    vs, us = np.mgrid[: w.shape[0], : w.shape[1]]
    return np.array([(w * us).sum(), (w * vs).sum()]) / w.sum()


@pytest.mark.parametrize("phi_rad", [0.0, 1.0, 2.5, 4.0, 6.2])
def test_box_jitter_shifts_and_scales_but_keeps_the_heading(phi_rad):
    torch.manual_seed(3)
    augment = train_augmentations(box_jitter=0.15)
    for _ in range(10):
        normalised = augment(two_dots(phi_rad))
        out = normalised * torch.tensor(IMAGENET_STD_RGB).view(3, 1, 1).float()
        out += torch.tensor(IMAGENET_MEAN_RGB).view(3, 1, 1).float()
        red = centroid(out[0] - out[1:].max(0).values)
        blue = centroid(out[2] - out[:2].max(0).values)
        du, dv = blue - red
        phi_out = math.atan2(-dv, du)
        assert abs(math.remainder(phi_out - phi_rad, 2 * math.pi)) < math.radians(6)


def test_erasing_hides_a_part_of_the_crop():
    torch.manual_seed(0)
    blank = torch.zeros(3, 64, 64, dtype=torch.uint8)
    plain = train_augmentations(erase_p=0.0)(blank)
    assert plain.std(dim=(1, 2)).max() < 1e-4  # a blank crop stays blank
    for _ in range(5):
        out = train_augmentations(erase_p=1.0)(blank)
        hidden = (out - plain).abs().amax(0) > 1e-4
        assert 0.04 <= hidden.float().mean() <= 0.31
