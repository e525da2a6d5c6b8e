"""Reading the mirrored crop too: each deployment's heading network on its test minutes,
with and without `orient.net.mirror_average`, against the labels and the truth.

    .venv/bin/python -m benchmarks.orient_mirror_average runs/demo-a runs/demo-b ...

Each folder is a simulated deployment with a trained heading network (`camservo demo`
makes one). The same checkpoint is read both ways, so the difference is the averaging
alone. Writes benchmarks/results/orient_mirror_average.json (or --out), a row per folder.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np

from benchmarks.common import write_json
from camservo.deployment import open_deployment
from camservo.orient.metrics import error_summary
from camservo.orient.steps import OrientationLabels
from camservo.sim.scoring import held_out_estimates

RESULTS = Path(__file__).parent / "results" / "orient_mirror_average.json"


def score(folder: Path) -> dict:
    """Both readings of one deployment's network on its test minutes."""
    deploy = open_deployment(folder)
    cfg = deploy.load_config().orient
    labels = OrientationLabels.load(deploy.orientation_labels)
    checkpoint = deploy.orient_dir / "model" / "orientation.pt"
    row: dict[str, object] = {"labelled_frames": len(labels.labelled)}
    for name, on in (("one_crop", False), ("mirror_average", True)):
        t = held_out_estimates(deploy, checkpoint, cfg, labels, mirror_average=on)
        row[name] = {
            "vs_labels": error_summary(t.phi_hat_rad, t.label_phi_rad),
            "vs_truth": error_summary(t.phi_hat_rad, t.true_phi_rad),
            "unsure_share": float(np.mean(t.confidence < 0.5)),
        }
    return row


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("folders", nargs="+", type=Path, help="deployment folders")
    parser.add_argument("--out", type=Path, default=RESULTS)
    args = parser.parse_args(argv)
    results = json.loads(args.out.read_text()) if args.out.exists() else {"deployments": {}}
    for folder in args.folders:
        row = score(folder)
        results["deployments"][str(folder)] = row
        write_json(args.out, results)
        one, two = (row[k] for k in ("one_crop", "mirror_average"))
        print(
            f"{folder}: median vs labels {one['vs_labels']['median_deg']:.2f} -> "
            f"{two['vs_labels']['median_deg']:.2f}, vs truth {one['vs_truth']['median_deg']:.2f}"
            f" -> {two['vs_truth']['median_deg']:.2f} deg; flips vs truth "
            f"{one['vs_truth']['flip_rate']:.4f} -> {two['vs_truth']['flip_rate']:.4f}",
            flush=True,
        )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
