"""The spin procedure on a real camera and robot (or `camservo sim serve`).

Before there is a detector, nothing in the picture says how far the robot has turned; a
person does. At each place the operator puts the robot (by hand or by teleop) and says
go; camservo records a still moment, commands the turn rate, and the operator says when
the robot has made its `turns` full turns and faces as it did at the start; camservo
stops it and records another still moment. `TimedOperator` ends each spin after a fixed
time instead, for a robot whose turn rate is known (and for tests against the simulator).

Only the spin windows are recorded. The robot is stopped between spins, on a camera
stall, on a spin that runs past three times its expected length, on Ctrl-C and on exit;
spins finished before an interruption are kept in spins.json.
"""

from __future__ import annotations

import math
import queue
import sys
import threading
from dataclasses import dataclass
from pathlib import Path
from typing import Protocol

from rich.console import Console

from camservo.config import write_json
from camservo.deployment import Deployment
from camservo.errors import CamservoError
from camservo.interrupt import stop_on_signals
from camservo.io.base import FrameSource, RobotLink
from camservo.io.camera import CameraConfig
from camservo.io.real import open_camera_and_robot
from camservo.io.recording import Recorder
from camservo.io.zenoh_link import ZenohLinkConfig
from camservo.spin.config import SpinConfig
from camservo.spin.schema import SPINS_FILE, SpinSession, SpinSpan
from camservo.types import Twist

FRAME_TIMEOUT_S = 0.5
OVERRUN_FACTOR = 3.0  # a spin this many times its nominal length is a fault, not a spin


class SpinOperator(Protocol):
    def robot_placed(self, place: int, places: int) -> bool:
        """Block until the robot stands at the next place; False ends the procedure."""

    def spin_finished(self, elapsed_s: float) -> bool:
        """Polled on every frame of a spin: has the robot made its turns?"""


class ConsoleOperator:
    """The person at the keyboard: Enter to start a spin, Enter again when it is done."""

    def __init__(self, turns: int, console: Console | None = None) -> None:
        self.turns, self.console = turns, console or Console()
        self.lines: queue.Queue[str] = queue.Queue()
        threading.Thread(target=self._read_stdin, daemon=True).start()

    def _read_stdin(self) -> None:
        for line in sys.stdin:
            self.lines.put(line.strip())
        self.lines.put("q")  # stdin closed: nobody is there to go on

    def robot_placed(self, place: int, places: int) -> bool:
        self.console.print(
            f"place {place + 1}/{places}: put the robot where the camera sees it whole, "
            "clear of people, then press Enter to spin it (q and Enter to finish)"
        )
        answer = self.lines.get()
        if answer.lower() != "q":
            self.console.print(
                f"spinning: press Enter when it has made {self.turns} full turns and faces "
                "as it did at the start"
            )
        return answer.lower() != "q"

    def spin_finished(self, elapsed_s: float) -> bool:
        try:
            self.lines.get_nowait()
        except queue.Empty:
            return False
        return True


@dataclass
class TimedOperator:
    """Each spin ends after spin_s; the robot is expected to be in place already."""

    spin_s: float

    def robot_placed(self, place: int, places: int) -> bool:
        return True

    def spin_finished(self, elapsed_s: float) -> bool:
        return elapsed_s >= self.spin_s


class _Window:
    """Records frames with the command sent for each, counting their positions."""

    def __init__(self, camera: FrameSource, robot: RobotLink, rec: Recorder) -> None:
        self.camera, self.robot, self.rec, self.position = camera, robot, rec, -1
        self.image_wh: tuple[int, int] | None = None

    def step(self, twist: Twist) -> float:
        """Record one frame with `twist` sent in answer; its time."""
        frame = self.camera.read_within(FRAME_TIMEOUT_S)
        if frame is None:
            self.rec.write_command(self.camera.now_s(), self.robot.stop())
            raise CamservoError(f"camera: no frame for {FRAME_TIMEOUT_S} s during a spin")
        self.rec.write_frame(frame)
        self.image_wh = frame.size_wh
        self.rec.write_command(frame.t_s, self.robot.send(twist))
        self.position += 1
        return frame.t_s

    def still(self, seconds: float) -> None:
        t0 = self.step(Twist())
        while self.step(Twist()) - t0 < seconds:
            pass


def _one_spin(window: _Window, cfg: SpinConfig, operator: SpinOperator) -> SpinSpan:
    window.still(cfg.settle_s)
    turn = Twist(0.0, cfg.omega_radps)
    nominal_s = cfg.turns * 2 * math.pi / cfg.omega_radps
    t_first = window.step(turn)
    first = window.position
    t_s = t_first
    while not operator.spin_finished(t_s - t_first):
        if t_s - t_first > OVERRUN_FACTOR * nominal_s:
            window.robot.stop()
            raise CamservoError(
                f"spin: still turning after {t_s - t_first:.0f} s, {OVERRUN_FACTOR:g} times "
                f"the {nominal_s:.0f} s that {cfg.turns} turns at {cfg.omega_radps} rad/s take"
            )
        t_s = window.step(turn)
    span = SpinSpan(first_frame=first, last_frame=window.position, t_first_s=t_first, t_last_s=t_s)
    window.still(cfg.settle_s)
    return span


def record_spins_real(
    camera: FrameSource,
    robot: RobotLink,
    cfg: SpinConfig,
    out: Path,
    operator: SpinOperator,
) -> tuple[SpinSession, bool]:
    """Record cfg.places spins at out; (the session, whether it was interrupted).

    The spins finished so far are written to spins.json however the procedure ends.
    """
    out = Path(out)
    if out.exists():
        raise CamservoError(f"spin recording {str(out)!r} already exists; use a new deployment")
    spans: list[SpinSpan] = []
    window: _Window | None = None
    try:
        with stop_on_signals() as stop, Recorder(out) as rec, robot, camera:
            window = _Window(camera, robot, rec)
            try:
                for place in range(cfg.places):
                    robot.stop()
                    if stop.requested or not operator.robot_placed(place, cfg.places):
                        break
                    spans.append(_one_spin(window, cfg, operator))
                    if stop.requested:
                        break
            finally:
                robot.stop()
    finally:
        if window is not None and window.image_wh is not None:
            session = _session(window.image_wh, cfg, spans)
            write_json(session, out / SPINS_FILE)
    if window is None or window.image_wh is None:
        raise CamservoError(f"spin procedure ended before the camera gave a frame; {out} kept")
    return session, stop.requested


def _session(image_wh: tuple[int, int], cfg: SpinConfig, spans: list[SpinSpan]) -> SpinSession:
    return SpinSession(
        image_wh=image_wh, commanded_omega_radps=cfg.omega_radps, turns=cfg.turns, spins=spans
    )


def spin_real(
    deploy: Deployment, camera: CameraConfig, link: ZenohLinkConfig, spin_s: float | None
) -> tuple[SpinSession, bool]:
    """`camservo spin --camera ...`: the operator at the console, or timed spins."""
    cfg = deploy.load_config().spin
    operator: SpinOperator = ConsoleOperator(cfg.turns) if spin_s is None else TimedOperator(spin_s)
    source, robot = open_camera_and_robot(camera, link)
    return record_spins_real(source, robot, cfg, deploy.spin_recording, operator)
