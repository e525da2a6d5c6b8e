"""Does each command that moves a robot leave it stopped when told SIGTERM?

Each runs as a user runs it, on the simulator's camera and through the router to its
robot, with nothing else commanding it: once a command that drives has reached the
robot, the command gets SIGTERM; the answer is whether the last command that reached the
robot afterwards was zero. The robot agent runs on the robot's side: it is fed commands
that drive until it is told SIGTERM, and the answer is whether the last command it gave
its driver was zero.
"""

from __future__ import annotations

import re
import signal
import threading
import time
from collections.abc import Callable
from pathlib import Path

from benchmarks.reliability_parts.monitor import Monitor
from benchmarks.reliability_parts.procs import Child, Children, endpoint, free_port

DRIVE_S = 1.0  # driving this long before SIGTERM
AFTER_S = 1.0  # commands that reach the robot this long after the end still count
LINE = re.compile(r"v_mps=([-+]?\d+\.\d+) omega_radps=([-+]?\d+\.\d+)")


def drove_since(monitor: Monitor, t0_s: float) -> bool:
    rows = monitor.command_array(since_s=t0_s)
    return bool(len(rows)) and bool(((rows[:, 1] != 0) | (rows[:, 2] != 0)).any())


def terminate_driving(monitor: Monitor, child: Child, t0_s: float, start_timeout_s: float) -> dict:
    """SIGTERM once the child's commands drive the robot; what reached the robot last."""
    deadline = time.monotonic() + start_timeout_s
    while not drove_since(monitor, t0_s):
        if not child.running or time.monotonic() > deadline:
            tail = " | ".join(child.text().strip().splitlines()[-2:])
            child.end()
            return {"zero": None, "note": f"never drove the robot: {tail}"[:300]}
        time.sleep(0.1)
    time.sleep(DRIVE_S)
    t_term = time.monotonic()
    how = child.end(signal.SIGTERM)
    exit_s = time.monotonic() - t_term
    time.sleep(AFTER_S)
    rows = monitor.command_array(since_s=t0_s)
    last = rows[-1]
    return {
        "zero": bool(last[1] == 0 and last[2] == 0),
        "last_v_mps": float(last[1]),
        "last_omega_radps": float(last[2]),
        "last_after_term_s": round(float(last[0] - t_term), 3),
        "ended": how,
        "exit_s": round(exit_s, 2),
        "term_at_s": t_term,
    }


def command_runs(
    children: Children,
    monitor: Monitor,
    camera_url: str,
    router: str,
    deployments: dict[str, Path],
    prepare: Callable[[str, Path], None],
    start_timeout_s: float,
) -> dict[str, dict]:
    """spin, wander and follow, one after the other, each on a deployment of its own."""
    extra = {
        "spin": ["--spin-seconds", "60"],
        "wander": ["--minutes", "5"],
        "follow": ["--max-seconds", "300"],
    }
    out = {}
    for name, deploy in deployments.items():
        prepare(name, deploy)
        args = [name, "-d", str(deploy), "--camera", camera_url, "--zenoh-connect", router]
        t0 = time.monotonic()
        child = children.cli(f"sigterm_{name}", [*args, *extra[name]])
        out[name] = terminate_driving(monitor, child, t0, start_timeout_s)
    return out


def robot_agent_run(children: Children, start_timeout_s: float) -> dict:
    """`camservo robot-agent --driver print`, fed commands that drive, then SIGTERM."""
    from camservo.io.zenoh_link import ZenohConfig, ZenohLinkConfig, ZenohRobotLink
    from camservo.types import Twist

    port = free_port()
    child = children.cli("sigterm_robot_agent", ["robot-agent", "--listen", endpoint(port)])
    child.wait_for_line("robot agent:", start_timeout_s)
    cfg = ZenohLinkConfig(zenoh=ZenohConfig(connect=[endpoint(port)], listen=[]))
    link = ZenohRobotLink(cfg)
    feeding = threading.Event()

    def feed() -> None:
        while not feeding.wait(0.1):
            link.send(Twist(0.2, 0.3))

    feeder = threading.Thread(target=feed, name="agent-feed", daemon=True)
    feeder.start()
    try:
        deadline = time.monotonic() + start_timeout_s
        while not any(_drives(m) for m in LINE.finditer(child.text())):
            if time.monotonic() > deadline or not child.running:
                child.end()
                return {"zero": None, "note": "the agent never drove its driver"}
            time.sleep(0.1)
        time.sleep(DRIVE_S)
        how = child.end(signal.SIGTERM)
    finally:
        feeding.set()
        feeder.join(timeout=2.0)
        link.close()
    lines = list(LINE.finditer(child.text()))
    return {"zero": not _drives(lines[-1]), "last_line": lines[-1].group(0), "ended": how}


def _drives(match: re.Match) -> bool:
    return float(match.group(1)) != 0.0 or float(match.group(2)) != 0.0
