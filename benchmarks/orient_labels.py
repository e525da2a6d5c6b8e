"""Box-to-box heading labels against the true heading, for a sweep of interval and motion.

Needs a deployment whose wander recording came from the simulator (it holds truth):

    .venv/bin/camservo wander -d runs/office_1 --minutes 10
    .venv/bin/python benchmarks/orient_labels.py -d runs/office_1

Writes benchmarks/results/orient_labels.json and prints the table. The deployment's own
labels file is rewritten with its configured defaults at the end.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np

from camservo.deployment import open_deployment
from camservo.io.recording import Recording
from camservo.orient.config import OrientLabelConfig
from camservo.orient.metrics import error_summary
from camservo.orient.steps import label_orientation

RESULTS = Path(__file__).parent / "results" / "orient_labels.json"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("-d", "--deployment", type=Path, required=True)
    parser.add_argument("--intervals", type=float, nargs="+", default=[0.3, 0.5, 1.0, 1.5])
    parser.add_argument("--moves", type=float, nargs="+", default=[4.0, 8.0, 16.0])
    parser.add_argument("--out", type=Path, default=RESULTS)
    args = parser.parse_args()
    deploy = open_deployment(args.deployment)
    with Recording(deploy.wander_recording) as rec:
        true_phi = np.array([t.phi_image_rad for t in rec.truths()])
        minutes = float(rec.times_s[-1] - rec.times_s[0]) / 60.0
    rows = []
    for interval_s in args.intervals:
        for move_px in args.moves:
            labels = label_orientation(
                deploy, OrientLabelConfig(interval_s=interval_s, min_move_px=move_px)
            )
            idx = labels.labelled
            stats = error_summary(labels.phi_rad[idx], true_phi[idx])
            rows.append(
                {
                    "interval_s": interval_s,
                    "min_move_px": move_px,
                    "labelled_share": len(idx) / len(true_phi),
                    **stats,
                }
            )
            print(
                f"interval {interval_s:4.1f} s  move {move_px:4.1f} px  labelled "
                f"{rows[-1]['labelled_share']:.2f}  median {stats['median_deg']:.2f} deg  "
                f"p90 {stats['p90_deg']:.2f} deg  flips {stats['flip_rate']:.4f}"
            )
    label_orientation(deploy, deploy.load_config().orient_labels)
    args.out.parent.mkdir(parents=True, exist_ok=True)
    room = deploy.load_config().sim.room
    args.out.write_text(
        json.dumps({"room": room, "wander_minutes": minutes, "rows": rows}, indent=1) + "\n"
    )
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
