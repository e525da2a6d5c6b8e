"""The control loop's rate and latency while the heading network trains in the background.

benchmarks/latency.py with --learner: the same loop through MJPEG in and Zenoh out, with a
`HeadingLearner` kept busy on the recorded wander the whole time (the bar: at least 25
frames a second).

    .venv/bin/python -m benchmarks.latency_learner     # writes results/latency_learner.json
"""

from __future__ import annotations

import sys

from benchmarks import latency


def main(argv: list[str] | None = None) -> int:
    return latency.main([*(sys.argv[1:] if argv is None else argv), "--learner"])


if __name__ == "__main__":
    raise SystemExit(main())
