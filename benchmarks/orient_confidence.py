"""How the orientation network's confidence relates to its error, on the test minutes.

    .venv/bin/python benchmarks/orient_confidence.py

For the default model of each room benchmarks/orientation.py trained on full data:
median error against the box-to-box labels and flip share per confidence band (the mean
resultant length of the bins). Writes benchmarks/results/orient_confidence.json; it is
what the safety's min_heading_confidence is chosen from.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np
from torch.utils.data import DataLoader

from camservo.deployment import open_deployment
from camservo.orient.estimator import load_checkpoint
from camservo.orient.metrics import heading_errors_deg
from camservo.orient.splits import time_splits
from camservo.orient.steps import OrientationLabels, crop_cache
from camservo.orient.train import CropDataset, plain_transform

RESULTS = Path(__file__).parent / "results"
BANDS = [(0.0, 0.3), (0.3, 0.5), (0.5, 0.7), (0.7, 1.01)]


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
    err = heading_errors_deg(np.concatenate(phis), phi[test])
    conf = np.concatenate(confs)
    out = {}
    for lo, hi in BANDS:
        m = (conf >= lo) & (conf < hi)
        out[f"{lo:g}-{min(hi, 1.0):g}"] = {
            "share": float(m.mean()),
            "median_deg": float(np.median(err[m])) if m.any() else None,
            "flip_rate": float((err[m] > 90).mean()) if m.any() else None,
        }
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--work", type=Path, default=Path("runs/bench_orient/full"))
    parser.add_argument("--rooms", nargs="+", default=["office_1", "workshop"])
    parser.add_argument("--model", default="full_AvgPool1FC")
    args = parser.parse_args()
    result = {
        "command": "python benchmarks/orient_confidence.py",
        "rooms": {room: room_bands(args.work / room, args.model) for room in args.rooms},
    }
    (RESULTS / "orient_confidence.json").write_text(json.dumps(result, indent=2) + "\n")
    print(json.dumps(result, indent=1))


if __name__ == "__main__":
    main()
