"""`follow` driving `camservo sim serve` over one ROS 2 wire, watched by a ROS 2 peer.

The simulator runs as its own process, taking commands as a robot on that wire would
(its subscriber decodes bridge-style CDR, or rmw_zenoh's key, attachment and tokens),
behind a Zenoh router as a robot's network has one (rmw_zenoh's rmw_zenohd, or the
bridge).
The library's `follow` runs on a deployment whose devices are the simulator's camera
stream and a Zenoh link of that wire, exactly as for a real robot, with a perception
that reads the simulator's truth (this measures the wire, not the networks). Beside
them a peer decodes every command as the robot's side of that wire does
(`benchmarks.ros2_parts.peers`). The run passes when the peer decoded every command it
got, saw the robot driven and then stopped, and the simulated robot moved.
"""

from __future__ import annotations

import math
import re
import time
from collections.abc import Callable
from pathlib import Path
from typing import Protocol

import yaml

from benchmarks.reliability_parts.measure import out_and_back
from benchmarks.reliability_parts.procs import (
    Children,
    Router,
    endpoint,
    free_port,
    start_sim_serve,
)
from benchmarks.sim_truth import SimTruth, TruthPerception
from camservo.control.path import ImagePath
from camservo.control.step import FollowOptions, follow
from camservo.deploy.devices import open_devices
from camservo.deployment import DeploymentConfig, open_deployment
from camservo.errors import CamservoError
from camservo.io.camera import CameraConfig
from camservo.io.devices import AbsentOperator, DevicesConfig
from camservo.io.ros2 import TwistType, Wire
from camservo.io.zenoh_link import ZenohConfig, ZenohLinkConfig
from camservo.sim.config import SimConfig


class Peer(Protocol):
    def summary(self) -> dict: ...

    def close(self) -> None: ...


PeerFactory = Callable[[str, Wire, TwistType], Peer]


def _wait_for_robot(truth: SimTruth, timeout_s: float) -> dict:
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        latest = truth.latest()
        if latest is not None and latest["box_xyxy_px"] is not None:
            return latest
        time.sleep(0.1)
    raise CamservoError(f"the simulator showed no robot within {timeout_s:g} s")


def draw_path(deploy_path: Path, seen: dict, image_wh: tuple[int, int]) -> None:
    """An out-and-back path from where the robot stands, as the operator would draw it."""
    x0, y0, x1, y1 = seen["box_xyxy_px"]
    size_px = max(x1 - x0, y1 - y0)
    start = ((x0 + x1) / 2, (y0 + y1) / 2)
    corners = out_and_back(start, seen["phi_image_rad"], size_px, image_wh, None, legs=2)
    path = ImagePath(image_wh=image_wh, corners_px=corners, robot_size_px=size_px)
    deploy_path.parent.mkdir(parents=True, exist_ok=True)
    deploy_path.write_text(path.model_dump_json(by_alias=True))


def _served_commands(log_text: str) -> int | None:
    found = re.findall(r"served \d+ frames; (\d+) commands", log_text)
    return int(found[-1]) if found else None


def _moved_m(first: dict, samples: list[dict]) -> float:
    return max(
        (math.dist((first["x_m"], first["y_m"]), (d["x_m"], d["y_m"])) for d in samples),
        default=0.0,
    )


def run_wire(
    wire: Wire,
    msg_type: TwistType,
    make_peer: PeerFactory,
    work: Path,
    sim: SimConfig,
    follow_s: float,
) -> dict:
    """One follow run over `wire`; what the peer and the simulator saw."""
    work.mkdir(parents=True, exist_ok=True)
    sim_yaml = work / "sim.yaml"
    sim_yaml.write_text(yaml.safe_dump(sim.model_dump(mode="json")))
    zenoh_port, router_port = free_port(), free_port()
    sim_at, where = endpoint(zenoh_port), endpoint(router_port)
    with Children(work) as children:
        wire_args = ["--wire", wire, "--msg-type", msg_type]
        url = start_sim_serve(children, sim_yaml, free_port(), zenoh_port, *wire_args)
        Router(children, router_port, [sim_at])  # rmw_zenohd's part, or the bridge's
        truth, peer = SimTruth(sim_at), make_peer(where, wire, msg_type)
        try:
            first = _wait_for_robot(truth, 60.0)
            t_start = time.monotonic()
            summary = _follow(
                work / "deployment", url, where, wire, msg_type, truth, first, sim, follow_s
            )
            time.sleep(1.0)  # the last zero and the link's goodbye reach the peer
            moved_m = _moved_m(first, truth.since(t_start))
        finally:
            seen = peer.summary()
            peer.close()
            truth.close()
        serve = children.all[0]  # sim serve, started first
        serve.end()
        served = _served_commands(serve.text())
    ok = bool(seen["ok"]) and moved_m > 0.05 and bool(served)
    return {
        "wire": wire,
        "msg_type": msg_type,
        "ok": ok,
        "peer": seen,
        "sim_serve_commands": served,
        "robot_moved_m": round(moved_m, 3),
        "follow": summary,
    }


def _follow(
    root: Path,
    url: str,
    where: str,
    wire: Wire,
    msg_type: TwistType,
    truth: SimTruth,
    first: dict,
    sim: SimConfig,
    follow_s: float,
) -> dict:
    deploy = open_deployment(root, create=True)
    link = ZenohLinkConfig(
        zenoh=ZenohConfig(connect=[where], listen=[]), wire=wire, msg_type=msg_type
    )
    devices = DevicesConfig(kind="real", camera=CameraConfig(source=url), robot=link)
    cfg = DeploymentConfig(sim=sim, devices=devices)
    deploy.save_config(cfg)
    image_wh = (sim.camera.width_px, sim.camera.height_px)
    draw_path(deploy.path_file, first, image_wh)
    options = FollowOptions(
        follow=cfg.follow, safety=cfg.safety, max_seconds=follow_s, record=False
    )
    with open_devices(cfg, operator=AbsentOperator()) as opened:
        done = follow(deploy, opened, options, perception=TruthPerception(truth))
    return {
        "completed": done.completed,
        "fault": done.fault,
        "frames": done.frames,
        "seconds": round(done.seconds, 2),
    }
