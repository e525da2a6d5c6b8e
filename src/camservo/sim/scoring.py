"""The heading network's errors on a wander's test minutes against the simulator's truth.

Evaluation code: it reads the true heading that the recording of a simulated wander
holds, which training and control never see.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from camservo.io.recording import Recording
from camservo.orient.config import OrientTrainConfig
from camservo.orient.dataset import CropDataset, plain_transform
from camservo.orient.estimator import load_checkpoint
from camservo.orient.metrics import error_summary
from camservo.orient.splits import time_splits
from camservo.orient.steps import OrientationLabels, crop_cache
from camservo.paths import DeploymentPaths as Deployment


@dataclass(frozen=True)
class HeldOutEstimates:
    """A model's estimates on the test minutes' labelled frames, with what they are scored on."""

    crops_bgr: np.ndarray
    boxes_xyxy_px: np.ndarray
    phi_hat_rad: np.ndarray
    confidence: np.ndarray
    label_phi_rad: np.ndarray
    true_phi_rad: np.ndarray
    visible_fraction: np.ndarray  # of the robot's silhouette, from the simulator's truth


def held_out_estimates(
    deploy: Deployment,
    checkpoint: Path,
    cfg: OrientTrainConfig,
    labels: OrientationLabels,
    mirror_average: bool | None = None,
) -> HeldOutEstimates:
    """Run the checkpoint on the test split that cfg's splits give the labelled frames
    (mirror_average None: reading the mirrored crops too where the checkpoint does)."""
    idx = labels.labelled
    with Recording(deploy.wander_recording) as rec:
        truths = rec.truths()
    true_phi = np.array([t.phi_image_rad for t in truths])[idx]
    visible = np.array([t.visible_fraction for t in truths])[idx]
    crops = crop_cache(deploy, labels, cfg.net.crop_px, cfg.net.margin)
    phi = labels.phi_rad[idx]
    test = time_splits(
        labels.times_s[idx], cfg.test_minutes, cfg.val_share, cfg.scarce_minutes
    ).test
    from torch.utils.data import DataLoader

    from camservo.orient.train import predict_with_confidence

    loader = DataLoader(CropDataset(crops[test], phi[test], plain_transform()), batch_size=128)
    net = load_checkpoint(checkpoint)
    if mirror_average is not None:
        net.cfg = net.cfg.model_copy(update={"mirror_average": mirror_average})
    phi_hat, confidence = predict_with_confidence(net, loader)
    return HeldOutEstimates(
        crops[test],
        labels.boxes_xyxy_px[idx][test],
        phi_hat,
        confidence,
        phi[test],
        true_phi[test],
        visible[test],
    )


def score_vs_truth(
    deploy: Deployment, metrics: dict, cfg: OrientTrainConfig, labels: OrientationLabels
) -> dict[str, float]:
    t = held_out_estimates(deploy, Path(metrics["checkpoint"]), cfg, labels)
    return error_summary(t.phi_hat_rad, t.true_phi_rad)
