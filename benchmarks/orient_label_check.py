"""Does a row with labels of its own help the network, or only its test set?

Table I scores each row on its own labelled test frames, so a row whose labels drop
frames (the size check) or label others (a longer interval) is scored on another test
set. This scores each model named on every model's test set, and on the test frames all
of them label, against the true heading:

    .venv/bin/python -m benchmarks.orient_label_check --room workshop \\
        --models "Avg Pool - 1 FC, mirrored" "Avg Pool - 1 FC, mirrored, 1.5 s labels"

Needs the rows trained on full data by benchmarks/orientation.py. Adds the room to
benchmarks/results/orient_label_check.json.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np

from benchmarks.common import add_profile_args, orient_rooms, read_json, results_file
from benchmarks.orientation import (
    MODELS,
    PROFILES,
    checkpoint_of,
    model_config,
    row_label_config,
)
from benchmarks.orientation_rows import CHECKED_MODEL
from camservo.deployment import open_deployment
from camservo.orient.steps import OrientationLabels, read_wander_track
from camservo.sim.scoring import score_vs_truth

ROOMS = {"full": "workshop", "quick": "office_1", "tiny": "office_1"}  # the default room


def labelled_by_all(sets: list[OrientationLabels]) -> OrientationLabels:
    """The first set's labels, kept only on frames that every set labels."""
    everywhere = np.logical_and.reduce([np.isfinite(s.phi_rad) for s in sets])
    first = sets[0]
    return OrientationLabels(
        first.times_s, first.boxes_xyxy_px, np.where(everywhere, first.phi_rad, np.nan)
    )


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    add_profile_args(parser)
    parser.add_argument("--room", help="default: workshop (quick, tiny: office_1)")
    parser.add_argument("--models", nargs="+", help="default: the analysed and size-checked")
    parser.add_argument(
        "--orient-work", "--work", type=Path, help="default: runs/bench_orient/PROFILE"
    )
    args = parser.parse_args(argv)
    args.room = args.room or ROOMS[args.profile]
    args.models = args.models or [PROFILES[args.profile]["analysed_model"], CHECKED_MODEL]
    unknown = [m for m in args.models if m not in MODELS]
    if unknown:
        raise SystemExit(f"unknown model {unknown[0]!r}; one of {', '.join(MODELS)}")
    deploy = open_deployment(orient_rooms(args, [args.room])[0])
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
        cfg = model_config(PROFILES[args.profile], model, "full", 0)
        checkpoint = checkpoint_of(deploy, "full", model)
        for test_name, labels in label_sets.items():
            truth = score_vs_truth(deploy, {"checkpoint": str(checkpoint)}, cfg, labels)
            rows[f"{model} | test on {test_name}"] = truth
            print(f"{model:50s} test on {test_name:30s} {json.dumps(truth)}")
    out = results_file(args, "orient_label_check")
    rooms = read_json(out).get("rooms", {})
    rooms[args.room] = {"models": args.models, "rows": rows}
    command = "python -m benchmarks.orient_label_check --room ROOM --models MODEL ..."
    out.write_text(json.dumps({"command": command, "rooms": rooms}, indent=1) + "\n")
    print(f"wrote {out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
