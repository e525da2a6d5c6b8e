"""What the robot gets and does: the commands as they reach it, and the simulator's truth.

The commands are taken as the simulator takes them: a Zenoh client of the same router,
so a router that is down hides them from both alike. The truth comes straight from the
simulator's own Zenoh endpoint (a peer link that no injected fault touches), for when
the robot really stood still and where it is for drawing a path.
"""

from __future__ import annotations

import json
import threading
import time
from pathlib import Path

import numpy as np

from camservo.errors import CamservoError
from camservo.io.ros2 import TwistType, cdr_to_twist
from camservo.io.zenoh_link import ZenohConfig, open_session

TRUTH_KEY = "camservo/sim/truth"


class Monitor:
    def __init__(
        self,
        router: str,
        sim: str,
        keys: tuple[str, ...] = ("cmd_vel",),
        msg_type: TwistType = "TwistStamped",  # the link's and sim serve's default
    ) -> None:
        self.msg_type = msg_type
        self.lock = threading.Lock()
        self.commands: dict[str, list[tuple[float, float, float]]] = {k: [] for k in keys}
        self.truth: list[tuple[float, dict]] = []
        self.malformed = 0
        self.cmd_session = open_session(ZenohConfig(mode="client", connect=[router], listen=[]))
        self.truth_session = open_session(ZenohConfig(mode="peer", connect=[sim], listen=[]))
        self.subs = [self.cmd_session.declare_subscriber(k, self._on_command(k)) for k in keys] + [
            self.truth_session.declare_subscriber(TRUTH_KEY, self._on_truth)
        ]

    def _on_command(self, key: str):
        def on_sample(sample) -> None:
            t = time.monotonic()
            try:
                twist = cdr_to_twist(sample.payload.to_bytes(), self.msg_type)
            except CamservoError:
                self.malformed += 1
                return
            with self.lock:
                self.commands[key].append((t, twist.v_mps, twist.omega_radps))

        return on_sample

    def _on_truth(self, sample) -> None:
        t = time.monotonic()
        data = json.loads(sample.payload.to_bytes())
        with self.lock:
            if self.truth and data["frame_index"] <= self.truth[-1][1]["frame_index"]:
                return  # the same frame by a second route
            self.truth.append((t, data))

    def command_array(self, key: str = "cmd_vel", since_s: float = -np.inf) -> np.ndarray:
        """(N, 3): arrival time, v_mps, omega_radps of the commands since since_s."""
        with self.lock:
            rows = [c for c in self.commands[key] if c[0] >= since_s]
        return np.array(rows, dtype=float).reshape(-1, 3)

    def truth_array(self, since_s: float = -np.inf) -> np.ndarray:
        """(N, 4): arrival time, x_m, y_m, yaw_rad of the truth since since_s."""
        with self.lock:
            rows = [(t, d["x_m"], d["y_m"], d["yaw_rad"]) for t, d in self.truth if t >= since_s]
        return np.array(rows, dtype=float).reshape(-1, 4)

    def latest_truth(self) -> dict | None:
        with self.lock:
            return self.truth[-1][1] if self.truth else None

    def moving(self, key: str = "cmd_vel", within_s: float = 0.3) -> bool:
        """Whether the newest command, no older than within_s, drives the robot."""
        with self.lock:
            rows = self.commands[key]
            if not rows or time.monotonic() - rows[-1][0] > within_s:
                return False
            return rows[-1][1] != 0.0 or rows[-1][2] != 0.0

    def save(self, path: Path) -> None:
        """Everything seen, for a look afterwards: an .npz of the arrays above."""
        arrays = {f"commands_{k}": self.command_array(k) for k in self.commands}
        np.savez_compressed(path, truth=self.truth_array(), **arrays)

    def close(self) -> None:
        for s in self.subs:
            s.undeclare()
        self.cmd_session.close()
        self.truth_session.close()
