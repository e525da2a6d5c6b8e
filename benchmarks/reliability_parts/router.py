"""A Zenoh router in a process of its own, as zenoh-bridge-ros2dds runs beside a robot:

    python -m benchmarks.reliability_parts.router LISTEN [CONNECT ...]

It listens on LISTEN, connects to each CONNECT (the simulator's Zenoh endpoint), prints
one line once open and runs until SIGTERM or SIGINT.
"""

from __future__ import annotations

import json
import signal
import sys

import zenoh


def main(argv: list[str]) -> int:
    listen, connect = argv[0], argv[1:]
    conf = zenoh.Config()
    conf.insert_json5("mode", '"router"')
    conf.insert_json5("listen/endpoints", json.dumps([listen]))
    conf.insert_json5("connect/endpoints", json.dumps(connect))
    conf.insert_json5("scouting/multicast/enabled", "false")
    signal.pthread_sigmask(signal.SIG_BLOCK, {signal.SIGTERM, signal.SIGINT})
    session = zenoh.open(conf)
    print(f"router on {listen}", flush=True)
    signal.sigwait({signal.SIGTERM, signal.SIGINT})
    session.close()
    return 0


if __name__ == "__main__":
    raise SystemExit(main(sys.argv[1:]))
