"""Seconds per training step of the orientation network at several crop sizes.

    .venv/bin/python -m benchmarks.orient_step_cost
    .venv/bin/python -m benchmarks.orient_step_cost --profile tiny   # one step of 2 a size

EfficientNet-Lite0 (ImageNet weights), bins head, batches of 32, AdamW, on random input:
the median of 5 steps after 2 warm-up steps per size, on this machine's threads.
Writes benchmarks/results/orient_step_cost.json; it is why the default crop is 96 px.
"""

from __future__ import annotations

import argparse
import json
import time

import numpy as np
import torch

from benchmarks.common import add_profile_args, results_file
from camservo.orient.config import OrientNetConfig
from camservo.orient.losses import orientation_loss
from camservo.orient.model import OrientationNet

FULL = {"batch": 32, "steps": 5, "warmup": 2, "threads": None}  # None: all torch's threads
# one thread: on cores that other work shares, torch's threads can wait on each other
TINY = {"batch": 2, "steps": 1, "warmup": 0, "threads": 1}
PROFILES = {"full": FULL, "quick": FULL, "tiny": TINY}


def step_s(crop_px: int, batch: int = 32, steps: int = 5, warmup: int = 2) -> float:
    torch.manual_seed(0)
    net = OrientationNet(OrientNetConfig(crop_px=crop_px)).train()
    opt = torch.optim.AdamW(net.parameters(), lr=1e-3)
    x, phi = torch.randn(batch, 3, crop_px, crop_px), torch.rand(batch) * 6.28
    times = []
    for _ in range(warmup + steps):
        t0 = time.perf_counter()
        loss = orientation_loss("bins", net(x), phi, 1.0)
        opt.zero_grad()
        loss.backward()
        opt.step()
        times.append(time.perf_counter() - t0)
    return float(np.median(times[warmup:]))


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    add_profile_args(parser)
    args = parser.parse_args(argv)
    prof = dict(PROFILES[args.profile])
    threads, before = prof.pop("threads"), torch.get_num_threads()
    torch.set_num_threads(threads or before)
    try:  # put back: the harness may run other benchmarks in this process
        sizes = {str(px): step_s(px, **prof) for px in (64, 96, 128)}
    finally:
        torch.set_num_threads(before)
    result = {
        "command": f"python -m benchmarks.orient_step_cost --profile {args.profile}",
        "batch": prof["batch"],
        "threads": threads or before,
        "s_per_step_batch32": sizes,
        "ratio_128_to_96": sizes["128"] / sizes["96"],
    }
    results_file(args, "orient_step_cost").write_text(json.dumps(result, indent=2) + "\n")
    print(json.dumps(result, indent=1))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
