"""Does the box-size check on the labels help the network, or only the test set?

Table I scores each row on its own labelled test frames, so the size-checked row is
scored without the frames its labels dropped. This scores the default model and the
size-checked one on both test sets, against the true heading:

    .venv/bin/python benchmarks/orient_label_check.py --room workshop

Needs both rows trained by benchmarks/orientation.py. Writes
benchmarks/results/orient_label_check.json.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).parent))
from camservo.deployment import open_deployment
from camservo.orient.steps import read_wander_track
from orientation import DEFAULT_MODEL, MODELS, PROFILES, model_config, run_name, score_vs_truth

RESULTS = Path(__file__).parent / "results" / "orient_label_check.json"
CHECKED = "Avg Pool - 1 FC, mirrored, size-checked labels"
LEGACY_RUNS = {DEFAULT_MODEL: "full_AvgPool1FC_mirror"}  # the name its first runs were made under


def checkpoint_of(deploy, model: str) -> Path:
    for name in (run_name("full", model), LEGACY_RUNS.get(model)):
        if name and (deploy.orient_dir / name / "orientation.pt").is_file():
            return deploy.orient_dir / name / "orientation.pt"
    raise SystemExit(f"{model!r} is not trained in {deploy.root}: run benchmarks/orientation.py")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--room", default="workshop")
    parser.add_argument("--work", type=Path, default=Path("runs/bench_orient/full"))
    args = parser.parse_args()
    deploy = open_deployment(args.work / args.room)
    track = read_wander_track(deploy)
    base = deploy.load_config().orient_labels
    label_sets = {
        "all labels": track.labels(base),
        "size-checked labels": track.labels(base.model_copy(update=MODELS[CHECKED]["labels"])),
    }
    rows = {}
    for model in (DEFAULT_MODEL, CHECKED):
        cfg = model_config(PROFILES["full"], model, "full", 0)
        checkpoint = checkpoint_of(deploy, model)
        for test_name, labels in label_sets.items():
            truth = score_vs_truth(deploy, {"checkpoint": str(checkpoint)}, cfg, labels)
            rows[f"{model} | test on {test_name}"] = truth
            print(f"{model:50s} test on {test_name:20s} {json.dumps(truth)}")
    RESULTS.write_text(json.dumps({"room": args.room, "rows": rows}, indent=1) + "\n")
    print(f"wrote {RESULTS}")


if __name__ == "__main__":
    main()
