"""Reading the mirrored crop too: each deployment's heading network on its test minutes,
with and without `orient.net.mirror_average`, against the labels and the truth.

    .venv/bin/python -m benchmarks.orient_mirror_average runs/demo-a runs/demo-b ...

Each folder is a simulated deployment with a trained heading network (`camservo demo`
makes one); without folders, orientation's rooms for the profile. The same checkpoint
is read both ways, so the difference is the averaging alone. Writes
benchmarks/results/orient_mirror_average.json (or --out), a row per folder.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from benchmarks.common import score_deployments
from camservo.config import load_config
from camservo.deployment import open_deployment
from camservo.orient.config import OrientTrainConfig
from camservo.orient.metrics import error_summary
from camservo.orient.steps import OrientationLabels
from camservo.sim.scoring import held_out_estimates


def score(folder: Path, model: str) -> dict:
    """Both readings of one deployment's network on its test minutes."""
    deploy = open_deployment(folder)
    model_dir = deploy.orient_dir / model
    # the settings it was trained with (its splits), else the deployment's
    settings = model_dir / "orient_config.yaml"
    cfg = (
        load_config(settings, OrientTrainConfig)
        if settings.is_file()
        else deploy.load_config().orient
    )
    labels = OrientationLabels.load(deploy.orientation_labels)
    checkpoint = model_dir / "orientation.pt"
    row: dict[str, object] = {"labelled_frames": len(labels.labelled)}
    for name, on in (("one_crop", False), ("mirror_average", True)):
        t = held_out_estimates(deploy, checkpoint, cfg, labels, mirror_average=on)
        row[name] = {
            "vs_labels": error_summary(t.phi_hat_rad, t.label_phi_rad),
            "vs_truth": error_summary(t.phi_hat_rad, t.true_phi_rad),
            "unsure_share": float(np.mean(t.confidence < 0.5)),
        }
    return row


def report(folder: Path, row: dict) -> str:
    one, two = (row[k] for k in ("one_crop", "mirror_average"))
    return (
        f"{folder}: median vs labels {one['vs_labels']['median_deg']:.2f} -> "
        f"{two['vs_labels']['median_deg']:.2f}, vs truth {one['vs_truth']['median_deg']:.2f}"
        f" -> {two['vs_truth']['median_deg']:.2f} deg; flips vs truth "
        f"{one['vs_truth']['flip_rate']:.4f} -> {two['vs_truth']['flip_rate']:.4f}"
    )


def main(argv: list[str] | None = None) -> int:
    return score_deployments(argv, __doc__, "orient_mirror_average", score, report)


if __name__ == "__main__":
    raise SystemExit(main())
