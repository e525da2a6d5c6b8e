"""Training the orientation network on cached crops: best checkpoint by validation.

Crops are decoded and cropped once (the caller's cache) and kept as uint8 in memory;
each epoch only augments and normalises them.
"""

from __future__ import annotations

import json
import math
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import torch
from torch.utils.data import DataLoader, Dataset
from torchvision.transforms import v2

from camservo.orient.config import OrientTrainConfig, epochs_for
from camservo.orient.crops import IMAGENET_MEAN_RGB, IMAGENET_STD_RGB
from camservo.orient.losses import orientation_loss
from camservo.orient.metrics import error_summary
from camservo.orient.model import OrientationNet

CHECKPOINT_FILE = "orientation.pt"


def train_augmentations(box_jitter: float = 0.0, erase_p: float = 0.0) -> v2.Transform:
    """The paper's brightness, contrast, JPEG compression and blur, then ImageNet norm.

    box_jitter and erase_p add two the paper lacks: the crop shifted and scaled as a
    detector's box errs (never rotated: that would change the heading), and a rectangle
    of noise over part of it, as a person or a chair leg hides part of the robot.
    """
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


@dataclass(frozen=True)
class TrainResult:
    checkpoint: Path
    best_epoch: int
    val: dict[str, float]
    train_s: float


def predict_with_confidence(
    net: OrientationNet, loader: DataLoader
) -> tuple[np.ndarray, np.ndarray]:
    """(phi_rad (N,), confidence (N,)) of every crop the loader gives, in order."""
    net.eval()
    phis, confidences = [], []
    with torch.no_grad():
        for x, _ in loader:
            phi_hat, confidence = net.decode(net(x))
            phis.append(phi_hat.numpy())
            confidences.append(confidence.numpy())
    if not phis:
        return np.zeros(0), np.zeros(0)
    return np.concatenate(phis), np.concatenate(confidences)


def predict(net: OrientationNet, loader: DataLoader) -> np.ndarray:
    return predict_with_confidence(net, loader)[0]


def train_orientation(
    crops_bgr: np.ndarray,
    phi_rad: np.ndarray,
    train_idx: np.ndarray,
    val_idx: np.ndarray,
    cfg: OrientTrainConfig,
    out_dir: Path,
    on_epoch: Callable[[int, int, dict[str, float]], None] | None = None,
) -> TrainResult:
    """Train on train_idx; keep the checkpoint with the lowest validation median error."""
    torch.manual_seed(cfg.seed)
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    net = OrientationNet(cfg.net)
    train_set = CropDataset(
        crops_bgr[train_idx],
        phi_rad[train_idx],
        train_augmentations(cfg.box_jitter, cfg.erase_p),
        cfg.mirror,
    )
    val_set = CropDataset(crops_bgr[val_idx], phi_rad[val_idx], plain_transform())
    loader = DataLoader(
        train_set,
        batch_size=cfg.batch,
        shuffle=True,
        num_workers=cfg.workers,
        persistent_workers=cfg.workers > 0,
        drop_last=len(train_set) > cfg.batch,
    )
    val_loader = DataLoader(val_set, batch_size=cfg.batch * 2, num_workers=0)
    epochs = epochs_for(cfg, len(loader))
    optimiser = torch.optim.AdamW(net.parameters(), lr=cfg.lr, weight_decay=cfg.weight_decay)
    schedule = torch.optim.lr_scheduler.OneCycleLR(
        optimiser, max_lr=cfg.lr, total_steps=epochs * max(1, len(loader)), pct_start=0.15
    )
    best = (float("inf"), 0, {})
    checkpoint = out_dir / CHECKPOINT_FILE
    t0 = time.monotonic()
    for epoch in range(1, epochs + 1):
        net.train()
        for x, phi in loader:
            loss = orientation_loss(cfg.net.head, net(x), phi, cfg.alpha)
            optimiser.zero_grad(set_to_none=True)
            loss.backward()
            optimiser.step()
            schedule.step()
        val = error_summary(predict(net, val_loader), phi_rad[val_idx]) if len(val_set) else {}
        score = val.get("median_deg", -float(epoch))  # no validation: keep the last epoch
        if score < best[0] or not len(val_set):
            best = (score, epoch, val)
            torch.save({"config": cfg.net.model_dump(), "state_dict": net.state_dict()}, checkpoint)
        if on_epoch is not None:
            on_epoch(epoch, epochs, val)
    result = TrainResult(checkpoint, best[1], best[2], time.monotonic() - t0)
    (out_dir / "train_metrics.json").write_text(
        json.dumps(
            {"best_epoch": result.best_epoch, "val": result.val, "train_s": result.train_s},
            indent=1,
        )
        + "\n"
    )
    return result
