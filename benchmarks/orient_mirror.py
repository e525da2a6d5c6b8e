"""Does left-right mirror augmentation help the default orientation model? An ablation.

For each room deployment of benchmarks/orientation.py (its wander, labels and crop cache
are reused), trains the default model (Avg Pool - 1 FC) with `mirror: true` on the full
and on the scarce data, with the same settings as the table's runs, and sets it beside
the table's cached rows without mirroring. full and scarce train in
parallel processes (--jobs), one torch thread each.

    .venv/bin/python benchmarks/orient_mirror.py --rooms workshop office_1

Writes benchmarks/results/orient_mirror.json; finished runs are cached in the room's
rows.json under "mirror|full" and "mirror|scarce".
"""

from __future__ import annotations

import argparse
import json
from concurrent.futures import ProcessPoolExecutor
from multiprocessing import get_context
from pathlib import Path

from camservo.deployment import open_deployment
from camservo.orient.steps import train_orientation_step
from orientation import DEFAULT_MODEL, PROFILES, RESULTS, model_config, run_name, score_vs_truth

KEYS = ["median_deg_labels", "median_deg_true", "p90_deg_true", "flip_rate_true", "train_min"]


def train_mirrored(root: str, data: str) -> dict:
    import torch

    torch.set_num_threads(1)
    deploy = open_deployment(Path(root))
    cfg = model_config(PROFILES["full"], DEFAULT_MODEL, data, workers=1)
    cfg = cfg.model_copy(update={"mirror": True})
    metrics = train_orientation_step(deploy, cfg, run_name(data, DEFAULT_MODEL) + "_mirror")
    truth = score_vs_truth(deploy, metrics, cfg)
    return {
        "median_deg_labels": metrics["test_vs_labels"]["median_deg"],
        "median_deg_true": truth["median_deg"],
        "p90_deg_true": truth["p90_deg"],
        "flip_rate_true": truth["flip_rate"],
        "train_min": metrics["train_min"],
        "best_epoch": metrics["best_epoch"],
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--rooms", nargs="+", default=["workshop", "office_1"])
    parser.add_argument("--work", type=Path, default=Path("runs/bench_orient/full"))
    parser.add_argument("--jobs", type=int, default=2, help="full and scarce in parallel: 2")
    args = parser.parse_args()
    out = RESULTS / "orient_mirror.json"
    result = json.loads(out.read_text()) if out.exists() else {}
    result["command"] = "python benchmarks/orient_mirror.py --rooms " + " ".join(args.rooms)
    rooms = result.setdefault("rooms", {})
    ctx = get_context("spawn")
    for room in args.rooms:
        state_path = args.work / room / "rows.json"
        state = json.loads(state_path.read_text())
        todo = [d for d in ("full", "scarce") if f"mirror|{d}" not in state["rows"]]
        with ProcessPoolExecutor(max_workers=args.jobs, mp_context=ctx) as pool:
            jobs = {d: pool.submit(train_mirrored, str(args.work / room), d) for d in todo}
            for data, job in jobs.items():
                state["rows"][f"mirror|{data}"] = job.result()
                state_path.write_text(json.dumps(state, indent=1))
        rooms[room] = {
            data: {
                "without_mirror": {k: state["rows"][f"{data}|{DEFAULT_MODEL}"][k] for k in KEYS},
                "with_mirror": state["rows"][f"mirror|{data}"],
            }
            for data in ("full", "scarce")
        }
        out.write_text(json.dumps(result, indent=1) + "\n")
        print(room, json.dumps(rooms[room], indent=1), flush=True)


if __name__ == "__main__":
    main()
