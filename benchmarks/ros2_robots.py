"""Stock ROS 2 robots (issue 25): the message types, both wires end to end, the light agent.

- msg_types: each command type camservo sends, encoded by its link and decoded by
  rosbags' Jazzy typestore to the same numbers (TwistStamped with this machine's stamp).
- rmw_zenoh_e2e_ok / bridge_e2e_ok: `follow` drives `camservo sim serve` over that wire
  (benchmarks/ros2_parts/wire_e2e.py) while a peer decodes every command as the robot's
  side does: rmw_zenoh's subscription (key with type hash, attachment, liveliness
  tokens) or zenoh-bridge-ros2dds (plain key, TwistStamped CDR).
- agent_blocked_modules_ok: `camservo robot-agent --driver print` in an interpreter that
  cannot import torch, OpenCV, pybullet, matplotlib and the rest drives commands and
  stops on SIGTERM.
- agent_venv_mb: a fresh venv with `pip install <repo>[agent]` and nothing else (the
  full profile only: it installs from the package index).

    .venv/bin/python -m benchmarks.ros2_robots                  # results/ros2_robots.json
    .venv/bin/python -m benchmarks.ros2_robots --profile tiny   # short runs, no venv
"""

from __future__ import annotations

import argparse
import json
import platform
import tempfile
import typing
from pathlib import Path

from benchmarks.common import add_profile_args, results_file, work_root, write_json
from benchmarks.ros2_parts import agent_run
from benchmarks.ros2_parts.agent_install import agent_venv
from benchmarks.ros2_parts.peers import BridgePeer, decode
from benchmarks.ros2_parts.rmw_peer import RmwCommandPeer
from benchmarks.ros2_parts.wire_e2e import run_wire
from camservo.io.ros2 import TwistType, twist_to_cdr
from camservo.sim.config import SimConfig
from camservo.types import Twist

PROFILES = {
    "full": {"follow_s": 40.0, "venv": True, "camera": {"width_px": 640, "height_px": 480}},
    "quick": {"follow_s": 20.0, "venv": False, "camera": {"width_px": 640, "height_px": 480}},
    "tiny": {"follow_s": 8.0, "venv": False, "camera": {"width_px": 320, "height_px": 240}},
}
PROBE = Twist(0.25, -0.75)


def msg_types_ok() -> list[str]:
    """The types whose bytes from camservo decode, in rosbags, to the command sent."""
    ok = []
    for msg_type in typing.get_args(TwistType):
        v_mps, omega_radps, _ = decode(twist_to_cdr(PROBE, msg_type, 1.5e9), msg_type)
        if (v_mps, omega_radps) == (PROBE.v_mps, PROBE.omega_radps):
            ok.append(msg_type)
    return ok


def wires(work: Path, profile: dict) -> list[dict]:
    sim = SimConfig.model_validate(
        {"room": "empty_room", "actors": False, "seed": 5, "camera": profile["camera"]}
    )
    runs = []
    for wire, peer in (("rmw_zenoh", RmwCommandPeer), ("bridge", BridgePeer)):

        def make_peer(where, wire_, msg_type, peer=peer):
            return peer(where, msg_type)

        runs.append(
            run_wire(wire, "TwistStamped", make_peer, work / wire, sim, profile["follow_s"])
        )
    return runs


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    add_profile_args(parser)
    parser.add_argument("--work", type=Path, help="default runs/bench_ros2")
    args = parser.parse_args(argv)
    profile = PROFILES[args.profile]
    work = args.work or work_root(args.profile) / "bench_ros2"
    runs = wires(work, profile)
    agent = agent_run.blocked_agent(work / "agent")
    venv = None
    if profile["venv"]:
        with tempfile.TemporaryDirectory(prefix="camservo-agent-venv-") as tmp:
            venv = agent_venv(Path(tmp) / "venv")
            python = str(Path(tmp) / "venv" / "bin" / "python")
            venv["agent_driven"] = agent_run.blocked_agent(work / "agent_venv", python)
    by_wire = {r["wire"]: r for r in runs}
    results = {
        "agent_venv_mb": None if venv is None else venv["venv_mb"],
        "agent_blocked_modules_ok": agent["ok"]
        and (venv is None or (venv["heavy_absent"] and venv["agent_driven"]["ok"])),
        "msg_types": msg_types_ok(),
        "rmw_zenoh_e2e_ok": by_wire["rmw_zenoh"]["ok"],
        "bridge_e2e_ok": by_wire["bridge"]["ok"],
        "command": f"python -m benchmarks.ros2_robots --profile {args.profile}",
        "machine": f"{platform.machine()}, Python {platform.python_version()}",
        "wires": runs,
        "agent_blocked": agent,
        "agent_venv": venv,
    }
    out = write_json(results_file(args, "ros2_robots"), results)
    print(json.dumps({k: results[k] for k in list(results)[:5]}))
    print(f"wrote {out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
