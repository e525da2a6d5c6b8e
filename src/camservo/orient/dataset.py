"""The crops as the network sees them in training: augmented, mirrored, normalised."""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np
import torch
from torch.utils.data import Dataset

if TYPE_CHECKING:
    from torchvision.transforms import v2

from camservo.orient.crops import IMAGENET_MEAN_RGB, IMAGENET_STD_RGB


def train_augmentations(box_jitter: float = 0.0, erase_p: float = 0.0) -> v2.Transform:
    """The paper's brightness, contrast, JPEG compression and blur, then ImageNet norm.

    box_jitter and erase_p add two the paper lacks: the crop shifted and scaled as a
    detector's box errs (never rotated: that would change the heading), and a rectangle
    of noise over part of it, as a person or a chair leg hides part of the robot.
    """
    from torchvision.transforms import v2  # its package imports every model: 2 s

    extra: list[v2.Transform] = []
    if box_jitter > 0:
        extra.append(
            v2.RandomAffine(
                degrees=0.0,
                translate=(box_jitter, box_jitter),
                scale=(1.0 - box_jitter, 1.0 + box_jitter),
            )
        )
    erase = [v2.RandomErasing(p=erase_p, scale=(0.05, 0.3), value="random")] if erase_p else []
    return v2.Compose(
        [
            *extra,
            v2.RandomApply([v2.JPEG(quality=(40, 95))], p=0.3),
            v2.RandomApply([v2.GaussianBlur(kernel_size=3, sigma=(0.1, 1.2))], p=0.3),
            v2.ColorJitter(brightness=0.3, contrast=0.3),
            v2.ToDtype(torch.float32, scale=True),
            v2.Normalize(IMAGENET_MEAN_RGB.tolist(), IMAGENET_STD_RGB.tolist()),
            *erase,
        ]
    )


def plain_transform() -> v2.Transform:
    from torchvision.transforms import v2

    return v2.Compose(
        [
            v2.ToDtype(torch.float32, scale=True),
            v2.Normalize(IMAGENET_MEAN_RGB.tolist(), IMAGENET_STD_RGB.tolist()),
        ]
    )


class CropDataset(Dataset):
    """Cached uint8 BGR crops (N, S, S, 3) and their headings, as CHW RGB tensors.

    mirror: half the items, drawn at random, are flipped left to right with the heading
    mirrored to match, phi -> pi - phi (DESIGN.md section 2: phi = atan2(-dv, du), and
    the flip negates du). Only right for a robot that looks the same in a mirror.
    """

    def __init__(
        self,
        crops_bgr: np.ndarray,
        phi_rad: np.ndarray,
        transform: v2.Transform,
        mirror: bool = False,
    ):
        # One conversion for the whole cache: no per-item copies of the channel flip.
        # copy(), not ascontiguousarray: an empty set would keep its negative stride.
        self.images = torch.from_numpy(crops_bgr[..., ::-1].transpose(0, 3, 1, 2).copy())
        self.phi = torch.from_numpy(np.asarray(phi_rad, dtype=np.float32))
        self.transform = transform
        self.mirror = mirror

    def __len__(self) -> int:
        return len(self.phi)

    def __getitem__(self, i: int) -> tuple[torch.Tensor, torch.Tensor]:
        image, phi = self.images[i], self.phi[i]
        if self.mirror and torch.rand(()) < 0.5:
            image, phi = image.flip(-1), mirrored_phi(phi)
        return self.transform(image), phi


def mirrored_phi(phi_rad: torch.Tensor) -> torch.Tensor:
    """The image heading of the left-right mirrored picture, in [0, 2*pi)."""
    return torch.remainder(math.pi - phi_rad, 2 * math.pi)
