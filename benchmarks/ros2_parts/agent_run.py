"""The robot agent as it runs on a Raspberry Pi: without the laptop's heavy modules.

`blocked_agent` runs `camservo robot-agent --driver print` in an interpreter where
importing any of HEAVY fails, drives it from a camservo link for a second, then sends
SIGTERM: it must print the commands, then zero, then its `stopped:` line, and exit 0.
"""

from __future__ import annotations

import signal
import sys
import time
from pathlib import Path

from benchmarks.reliability_parts.procs import Children, endpoint, free_port
from benchmarks.ros2_parts.agent_install import HEAVY_MODULES
from camservo.io.zenoh_link import ZenohConfig, ZenohLinkConfig, ZenohRobotLink
from camservo.types import Twist

HEAVY = HEAVY_MODULES
# Installed before camservo's CLI: any import of HEAVY (or below them) raises ImportError.
BLOCKER = f"""
import sys
class _Blocked:
    def find_spec(self, name, path=None, target=None):
        if name.split(".")[0] in {HEAVY!r}:
            raise ImportError(f"{{name}} is blocked: the robot's computer does not have it")
        return None
sys.meta_path.insert(0, _Blocked())
from camservo.cli.main import main
main()
"""
DRIVE = Twist(0.2, -0.4)


def blocked_cli(children: Children, name: str, args: list[str], python: str):
    return children.start(name, [python, "-c", BLOCKER, *args])


def _drive(where: str, seconds: float) -> None:
    link = ZenohRobotLink(ZenohLinkConfig(zenoh=ZenohConfig(connect=[where], listen=[])))
    try:
        deadline = time.monotonic() + seconds
        while time.monotonic() < deadline:
            link.send(DRIVE)
            time.sleep(0.1)
    finally:
        link.close()


def _finished(child, timeout_s: float = 60.0) -> tuple[int | None, str]:
    """A short command's exit code and first line of output."""
    try:
        code = child.proc.wait(timeout=timeout_s)
    except Exception:  # subprocess.TimeoutExpired: Children ends it
        code = None
    lines = child.text().strip().splitlines()
    return code, lines[0] if lines else ""


def blocked_agent(work: Path, python: str = sys.executable) -> dict:
    """The agent driven and stopped with HEAVY blocked; what it printed and how it ended.
    python: the interpreter of the venv to run it in (this one by default)."""
    where = endpoint(free_port())
    with Children(work) as children:
        version = blocked_cli(children, "version", ["--version"], python)
        helped = blocked_cli(children, "help", ["robot-agent", "-h"], python)
        agent = blocked_cli(
            children, "agent", ["robot-agent", "--driver", "print", "--listen", where], python
        )
        agent.wait_for_line("robot agent:", 60.0)
        _drive(where, 1.5)
        time.sleep(0.3)
        how = agent.end(signal.SIGTERM)
        lines = agent.text().splitlines()
        small = {c.name: _finished(c) for c in (version, helped)}
    drove = any(line.startswith("v_mps=+0.200 omega_radps=-0.400") for line in lines)
    commands = [line for line in lines if line.startswith("v_mps=")]
    zero_last = bool(commands) and commands[-1] == "v_mps=+0.000 omega_radps=+0.000"
    stopped = any(line.startswith("stopped:") for line in lines)
    others_ok = all(code == 0 for code, _ in small.values())
    return {
        "ok": drove and zero_last and stopped and how == "exited 0" and others_ok,
        "blocked": list(HEAVY),
        "drove": drove,
        "zero_last": zero_last,
        "ended": how,
        "stopped_line": next((line for line in lines if line.startswith("stopped:")), None),
        "version_and_help": {n: {"exit": c, "first_line": t} for n, (c, t) in small.items()},
    }
