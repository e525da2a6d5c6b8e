"""How the orientation network's confidence and the box size relate to its error.

    .venv/bin/python benchmarks/orient_confidence.py

For a model of each room that benchmarks/orientation.py trained on full data, on the
test minutes: median error against the box-to-box labels and flip share per confidence
band (the mean resultant length of the bins), which is what the safety's
min_heading_confidence is chosen from; and per band of box size (the longer side), the
network's and the labels' errors against the true heading, which shows where the errors
come from. Writes benchmarks/results/orient_confidence.json.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np
from torch.utils.data import DataLoader

from camservo.deployment import open_deployment
from camservo.io.recording import Recording
from camservo.orient.estimator import load_checkpoint
from camservo.orient.metrics import heading_errors_deg
from camservo.orient.splits import time_splits
from camservo.orient.steps import OrientationLabels, crop_cache
from camservo.orient.train import CropDataset, plain_transform

RESULTS = Path(__file__).parent / "results"
BANDS = [(0.0, 0.3), (0.3, 0.5), (0.5, 0.7), (0.7, 1.01)]
SIZE_BANDS_PX = [(0, 35), (35, 50), (50, 65), (65, 1000)]


def band_stats(m: np.ndarray, err_deg: np.ndarray, prefix: str = "", suffix: str = "") -> dict:
    """Median error and flip share of the frames in band m (None for an empty band)."""
    return {
        f"{prefix}median_deg{suffix}": float(np.median(err_deg[m])) if m.any() else None,
        f"{prefix}flip_rate{suffix}": float((err_deg[m] > 90).mean()) if m.any() else None,
    }


def room_bands(root: Path, model: str) -> dict:
    deploy = open_deployment(root)
    net = load_checkpoint(deploy.orient_dir / model / "orientation.pt")
    labels = OrientationLabels.load(deploy.orientation_labels)
    crops = crop_cache(deploy, labels, net.cfg.crop_px, net.cfg.margin)
    phi = labels.phi_rad[labels.labelled]
    test = time_splits(labels.times_s[labels.labelled], 5.0, 0.1).test
    loader = DataLoader(CropDataset(crops[test], phi[test], plain_transform()), batch_size=128)
    import torch

    phis, confs = [], []
    with torch.no_grad():
        for x, _ in loader:
            p, c = net.decode(net(x))
            phis.append(p.numpy())
            confs.append(c.numpy())
    phi_hat = np.concatenate(phis)
    err = heading_errors_deg(phi_hat, phi[test])
    conf = np.concatenate(confs)
    with Recording(deploy.wander_recording) as rec:
        true_phi = np.array([t.phi_image_rad for t in rec.truths()])[labels.labelled][test]
    err_true = heading_errors_deg(phi_hat, true_phi)
    label_err_true = heading_errors_deg(phi[test], true_phi)
    boxes = labels.boxes_xyxy_px[labels.labelled][test]
    size_px = np.maximum(boxes[:, 2] - boxes[:, 0], boxes[:, 3] - boxes[:, 1])
    by_size = {}
    for lo, hi in SIZE_BANDS_PX:
        m = (size_px >= lo) & (size_px < hi)
        by_size[f"{lo}-{hi}px"] = (
            {"share": float(m.mean())}
            | band_stats(m, err_true, suffix="_true")
            | band_stats(m, label_err_true, prefix="label_", suffix="_true")
        )
    out = {}
    for lo, hi in BANDS:
        m = (conf >= lo) & (conf < hi)
        out[f"{lo:g}-{min(hi, 1.0):g}"] = {"share": float(m.mean())} | band_stats(m, err)
    return {"confidence": out, "box_size": by_size}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--work", type=Path, default=Path("runs/bench_orient/full"))
    parser.add_argument("--rooms", nargs="+", default=["office_1", "workshop"])
    parser.add_argument("--model", default="full_AvgPool1FC_mirror", help="its run folder")
    args = parser.parse_args()
    result = {
        "command": f"python benchmarks/orient_confidence.py --model {args.model}",
        "rooms": {room: room_bands(args.work / room, args.model) for room in args.rooms},
    }
    (RESULTS / "orient_confidence.json").write_text(json.dumps(result, indent=2) + "\n")
    print(json.dumps(result, indent=1))


if __name__ == "__main__":
    main()
