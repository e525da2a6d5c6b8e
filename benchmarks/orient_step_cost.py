"""Seconds per training step of the orientation network at several crop sizes.

    .venv/bin/python benchmarks/orient_step_cost.py

EfficientNet-Lite0 (ImageNet weights), bins head, batches of 32, AdamW, on random input:
the median of 5 steps after 2 warm-up steps per size, on this machine's threads.
Writes benchmarks/results/orient_step_cost.json; it is why the default crop is 96 px.
"""

from __future__ import annotations

import json
import time
from pathlib import Path

import numpy as np
import torch

from camservo.orient.config import OrientNetConfig
from camservo.orient.losses import orientation_loss
from camservo.orient.model import OrientationNet

RESULTS = Path(__file__).parent / "results"


def step_s(crop_px: int, batch: int = 32) -> float:
    torch.manual_seed(0)
    net = OrientationNet(OrientNetConfig(crop_px=crop_px)).train()
    opt = torch.optim.AdamW(net.parameters(), lr=1e-3)
    x, phi = torch.randn(batch, 3, crop_px, crop_px), torch.rand(batch) * 6.28
    times = []
    for _ in range(7):
        t0 = time.perf_counter()
        loss = orientation_loss("bins", net(x), phi, 1.0)
        opt.zero_grad()
        loss.backward()
        opt.step()
        times.append(time.perf_counter() - t0)
    return float(np.median(times[2:]))


def main() -> None:
    sizes = {str(px): step_s(px) for px in (64, 96, 128)}
    result = {
        "command": "python benchmarks/orient_step_cost.py",
        "threads": torch.get_num_threads(),
        "s_per_step_batch32": sizes,
        "ratio_128_to_96": sizes["128"] / sizes["96"],
    }
    (RESULTS / "orient_step_cost.json").write_text(json.dumps(result, indent=2) + "\n")
    print(json.dumps(result, indent=1))


if __name__ == "__main__":
    main()
