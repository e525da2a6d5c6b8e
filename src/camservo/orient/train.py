"""Training the orientation network on cached crops: best checkpoint by validation.

Crops are decoded and cropped once (the caller's cache) and kept as uint8 in memory.
By default Lite0's first blocks stay frozen and their output for a few augmented copies
of each crop is cached (camservo.orient.features), so that training runs only the last
blocks and the head; with frozen_blocks unset each epoch augments the crops afresh and
the whole network trains.
"""

from __future__ import annotations

import json
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import torch
from torch.utils.data import DataLoader, WeightedRandomSampler

from camservo.events import EventSink, ignore
from camservo.orient.config import OrientTrainConfig, epochs_for
from camservo.orient.dataset import CropDataset, plain_transform, train_augmentations
from camservo.orient.features import CachedFeatures, cached_features
from camservo.orient.labels import sector_weights
from camservo.orient.losses import orientation_loss
from camservo.orient.metrics import error_summary
from camservo.orient.model import OrientationNet

CHECKPOINT_FILE = "orientation.pt"
MIN_GAIN_DEG = 0.01  # a smaller fall of the validation median is not an improvement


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
            phi_hat, confidence = net.heading(x)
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
    cache_dir: Path | None = None,
    events: EventSink = ignore,
) -> TrainResult:
    """Train on train_idx; keep the checkpoint with the lowest validation median error.

    With cfg.frozen_blocks set, only the blocks after them train, on features cached in
    cache_dir (default out_dir); otherwise the whole network trains on the crops.
    """
    torch.manual_seed(cfg.seed)
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    net = OrientationNet(cfg.net)
    best = _Best(out_dir / CHECKPOINT_FILE, cfg, on_epoch)
    t0 = time.monotonic()
    if cfg.frozen_blocks is None:
        _train_on_crops(net, crops_bgr, phi_rad, train_idx, val_idx, cfg, best)
    else:
        features = cached_features(
            crops_bgr, phi_rad, train_idx, cfg, Path(cache_dir or out_dir), events
        )
        _train_on_features(net, features, phi_rad, train_idx, val_idx, cfg, best)
        if cfg.finetune_epochs:
            _finetune_whole(net, crops_bgr, phi_rad, train_idx, val_idx, cfg, best)
    result = TrainResult(best.checkpoint, best.epoch, best.val, time.monotonic() - t0)
    (out_dir / "train_metrics.json").write_text(
        json.dumps(
            {"best_epoch": result.best_epoch, "val": result.val, "train_s": result.train_s},
            indent=1,
        )
        + "\n"
    )
    return result


class _Best:
    """The best epoch so far by validation median error, saved; and when to stop."""

    def __init__(self, checkpoint: Path, cfg: OrientTrainConfig, on_epoch) -> None:
        self.checkpoint, self.cfg, self.on_epoch = checkpoint, cfg, on_epoch
        self.score, self.epoch, self.val = float("inf"), 0, {}
        self.offset = self.epoch_count = 0  # a second phase numbers its epochs on

    def update(self, net: OrientationNet, epoch: int, epochs: int, val: dict) -> bool:
        """Record the epoch; True when training should stop (cfg.patience epochs, no better)."""
        epoch, epochs = epoch + self.offset, epochs + self.offset
        self.epoch_count = epoch
        score = val.get("median_deg", -float(epoch))  # no validation: keep the last epoch
        if score < self.score - MIN_GAIN_DEG or not val:
            self.score, self.epoch, self.val = score, epoch, val
            state = {"config": self.cfg.net.model_dump(), "state_dict": net.state_dict()}
            torch.save(state, self.checkpoint)
        if self.on_epoch is not None:
            self.on_epoch(epoch, epochs, val)
        return bool(val) and self.cfg.patience > 0 and epoch - self.epoch >= self.cfg.patience


def _schedule(cfg: OrientTrainConfig, params, steps: int):
    optimiser = torch.optim.AdamW(params, lr=cfg.lr, weight_decay=cfg.weight_decay)
    schedule = torch.optim.lr_scheduler.OneCycleLR(
        optimiser, max_lr=cfg.lr, total_steps=max(1, steps), pct_start=0.15
    )
    return optimiser, schedule


def _step(cfg, net, optimiser, schedule, output: torch.Tensor, phi: torch.Tensor) -> None:
    loss = orientation_loss(cfg.net.head, output, phi, cfg.alpha)
    optimiser.zero_grad(set_to_none=True)
    loss.backward()
    optimiser.step()
    schedule.step()


def _train_on_crops(net, crops_bgr, phi_rad, train_idx, val_idx, cfg, best: _Best) -> None:
    """The whole network, on freshly augmented crops every epoch (the paper's way)."""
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
        shuffle=not cfg.balance_sectors,
        sampler=_balanced_sampler(phi_rad[train_idx], cfg) if cfg.balance_sectors else None,
        num_workers=cfg.workers,
        persistent_workers=cfg.workers > 0,
        drop_last=len(train_set) > cfg.batch,
    )
    val_loader = DataLoader(val_set, batch_size=cfg.batch * 2, num_workers=0)
    epochs = epochs_for(cfg, len(loader))
    optimiser, schedule = _schedule(cfg, net.parameters(), epochs * len(loader))
    for epoch in range(1, epochs + 1):
        net.train()
        for x, phi in loader:
            _step(cfg, net, optimiser, schedule, net(x), phi)
        val = error_summary(predict(net, val_loader), phi_rad[val_idx]) if len(val_set) else {}
        if best.update(net, epoch, epochs, val):
            return


def _balanced_sampler(phi_rad: np.ndarray, cfg: OrientTrainConfig) -> WeightedRandomSampler:
    weights = torch.from_numpy(sector_weights(phi_rad))
    generator = torch.Generator().manual_seed(cfg.seed)
    return WeightedRandomSampler(weights, len(phi_rad), replacement=True, generator=generator)


def _finetune_whole(net, crops_bgr, phi_rad, train_idx, val_idx, cfg, best: _Best) -> None:
    """The whole network from the best frozen-block epoch, briefly, at a tenth of the rate."""
    saved = torch.load(best.checkpoint, map_location="cpu", weights_only=True)
    net.load_state_dict(saved["state_dict"])
    for p in net.parameters():
        p.requires_grad_(True)
    whole = cfg.model_copy(
        update={"epochs": cfg.finetune_epochs, "min_steps": 0, "lr": cfg.lr / 10, "patience": 0}
    )
    best.offset = best.epoch_count
    _train_on_crops(net, crops_bgr, phi_rad, train_idx, val_idx, whole, best)


def _train_on_features(
    net, features: CachedFeatures, phi_rad, train_idx, val_idx, cfg, best: _Best
) -> None:
    """The blocks after cfg.frozen_blocks, on the cached features of the crop copies."""
    params = trainable_after(net, cfg.frozen_blocks)
    copies = np.concatenate([features.plain[train_idx][None], features.augmented])
    copies_phi = np.concatenate([phi_rad[train_idx][None], features.augmented_phi_rad])
    n = len(train_idx)
    batches = max(1, n // cfg.batch)
    epochs = epochs_for(cfg, batches)
    optimiser, schedule = _schedule(cfg, params, epochs * batches)
    rng = np.random.default_rng(cfg.seed)
    for epoch in range(1, epochs + 1):
        features_epoch(net, cfg, copies, copies_phi, optimiser, schedule, rng)
        val = {}
        if len(val_idx):
            phi_hat = predict_features(net, cfg.frozen_blocks, features.plain[val_idx])
            val = error_summary(phi_hat, phi_rad[val_idx])
        if best.update(net, epoch, epochs, val):
            return


def _channels_last(features: np.ndarray) -> torch.Tensor:
    # The depthwise convolutions of the last blocks run about a quarter faster on the CPU
    # in this layout; the network follows its input's layout.
    x = torch.from_numpy(features.astype(np.float32))
    return x.contiguous(memory_format=torch.channels_last)


def trainable_after(net: OrientationNet, frozen_blocks: int) -> list[torch.nn.Parameter]:
    """Freeze the network but for what follows its first frozen_blocks blocks; those."""
    for p in net.parameters():
        p.requires_grad_(False)
    params = net.suffix_parameters(frozen_blocks)
    for p in params:
        p.requires_grad_(True)
    return params


def features_epoch(
    net: OrientationNet,
    cfg: OrientTrainConfig,
    copies: np.ndarray,
    copies_phi: np.ndarray,
    optimiser,
    schedule,
    rng: np.random.Generator,
) -> None:
    """One pass over the training crops (K, N, C, H, W), each as one of its K copies at random."""
    net.train()
    n = copies.shape[1]
    if cfg.balance_sectors:
        order = rng.choice(n, n, p=sector_weights(copies_phi[0]) / n)
    else:
        order = rng.permutation(n)
    which = rng.integers(0, len(copies), n)
    for b in range(max(1, n // cfg.batch)):
        i = order[b * cfg.batch : (b + 1) * cfg.batch] if n > cfg.batch else order
        x = _channels_last(copies[which[i], i])
        phi = torch.from_numpy(copies_phi[which[i], i].astype(np.float32))
        _step(cfg, net, optimiser, schedule, net.forward_after(x, cfg.frozen_blocks), phi)


def predict_features(net: OrientationNet, frozen_blocks: int, features: np.ndarray) -> np.ndarray:
    """phi_rad (N,) from the frozen blocks' features (N, C, H, W)."""
    net.eval()
    x = _channels_last(features)
    with torch.no_grad():
        return torch.cat(
            [net.decode(net.forward_after(b, frozen_blocks))[0] for b in x.split(256)]
        ).numpy()
