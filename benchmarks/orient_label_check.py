"""Does a row with labels of its own help the network, or only its test set?

Table I scores each row on its own labelled test frames, so a row whose labels drop
frames (the size check) or label others (a longer interval) is scored on another test
set. This scores each model named on every model's test set, and on the test frames all
of them label, against the true heading:

    .venv/bin/python benchmarks/orient_label_check.py --room workshop \\
        --models "Avg Pool - 1 FC, mirrored" "Avg Pool - 1 FC, mirrored, 1.5 s labels"

Needs the rows trained on full data by benchmarks/orientation.py. Adds the room to
benchmarks/results/orient_label_check.json.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).parent))
from camservo.deployment import open_deployment
from camservo.orient.steps import OrientationLabels, read_wander_track
from orientation import (
    MODELS,
    PROFILES,
    checkpoint_of,
    model_config,
    row_label_config,
    score_vs_truth,
)
from orientation_rows import DEFAULT_MODEL

RESULTS = Path(__file__).parent / "results" / "orient_label_check.json"
CHECKED = "Avg Pool - 1 FC, mirrored, size-checked labels"


def labelled_by_all(sets: list[OrientationLabels]) -> OrientationLabels:
    """The first set's labels, kept only on frames that every set labels."""
    everywhere = np.logical_and.reduce([np.isfinite(s.phi_rad) for s in sets])
    first = sets[0]
    return OrientationLabels(
        first.times_s, first.boxes_xyxy_px, np.where(everywhere, first.phi_rad, np.nan)
    )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--room", default="workshop")
    parser.add_argument("--models", nargs="+", default=[DEFAULT_MODEL, CHECKED])
    parser.add_argument("--work", type=Path, default=Path("runs/bench_orient/full"))
    args = parser.parse_args()
    unknown = [m for m in args.models if m not in MODELS]
    if unknown:
        raise SystemExit(f"unknown model {unknown[0]!r}; one of {', '.join(MODELS)}")
    deploy = open_deployment(args.work / args.room)
    track = read_wander_track(deploy)
    base = deploy.load_config().orient_labels
    label_sets = {"default labels": track.labels(base)}
    for model in args.models:
        own = row_label_config(base, model)
        if own is not None:
            label_sets[f"{model}'s labels"] = track.labels(own)
    if len(label_sets) > 1:
        label_sets["frames all of them label"] = labelled_by_all(list(label_sets.values()))
    rows = {}
    for model in args.models:
        cfg = model_config(PROFILES["full"], model, "full", 0)
        checkpoint = checkpoint_of(deploy, "full", model)
        for test_name, labels in label_sets.items():
            truth = score_vs_truth(deploy, {"checkpoint": str(checkpoint)}, cfg, labels)
            rows[f"{model} | test on {test_name}"] = truth
            print(f"{model:50s} test on {test_name:30s} {json.dumps(truth)}")
    old = json.loads(RESULTS.read_text()) if RESULTS.is_file() else {}
    rooms = old.get("rooms", {})
    rooms[args.room] = {"models": args.models, "rows": rows}
    command = "python benchmarks/orient_label_check.py --room ROOM --models MODEL ..."
    RESULTS.write_text(json.dumps({"command": command, "rooms": rooms}, indent=1) + "\n")
    print(f"wrote {RESULTS}")


if __name__ == "__main__":
    main()
