"""`spin`, the first step that moves the robot: spin it on the spot at several places.

Before there is a detector, nothing in the picture says how far the robot has turned; the
operator does. At each place the operator puts the robot (by hand, by teleop, or the
simulated operator carrying it) and says go; camservo records a still moment, commands
the turn rate, and the operator says when the robot has made its `turns` full turns and
faces as it did at the start; camservo stops it and records another still moment. Then
the operator draws a box on each spin's first and last frame (`Operator.draw_spin_boxes`).

Only the spin windows are recorded. The robot is stopped between spins, on a camera
stall, on a spin that runs past three times its expected length, on Ctrl-C, SIGTERM and
on every way out; spins finished before an interruption are kept in spins.json.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from camservo.config import write_json
from camservo.errors import CamservoError
from camservo.events import EventSink, Message, Progress, Result, ignore
from camservo.interrupt import StopRequest, stop_on_signals
from camservo.io.base import FrameSource, RobotLink
from camservo.io.devices import Devices, Operator
from camservo.io.recording import Recorder
from camservo.paths import DeploymentPaths
from camservo.spin.config import SpinConfig
from camservo.spin.schema import SPINS_FILE, SpinSession, SpinSpan
from camservo.types import Twist

FRAME_TIMEOUT_S = 0.5
OVERRUN_FACTOR = 3.0  # a spin this many times its nominal length is a fault, not a spin
STEP = "spin"


@dataclass(frozen=True)
class SpinResult:
    session: SpinSession
    interrupted: bool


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
        self.camera.write_extras(self.rec)
        self.image_wh = frame.size_wh
        self.rec.write_command(frame.t_s, self.robot.send(twist))
        self.position += 1
        return frame.t_s

    def still(self, seconds: float, stop: StopRequest) -> None:
        t0 = self.step(Twist())
        while not stop.requested and self.step(Twist()) - t0 < seconds:
            pass


def _one_spin(
    window: _Window, cfg: SpinConfig, operator: Operator, stop: StopRequest
) -> SpinSpan | None:
    """One spin's span, or None when a stop came before it ended: the robot stops at
    once, not after the turns, and a cut-short spin is not kept (its last frame does not
    face as its first)."""
    window.still(cfg.settle_s, stop)
    turn = Twist(0.0, cfg.omega_radps)
    nominal_s = cfg.turns * 2 * math.pi / cfg.omega_radps
    t_first = window.step(turn)
    first = window.position
    t_s = t_first
    while not operator.spin_finished(t_s - t_first):
        if stop.requested:
            window.robot.stop()
            return None
        if t_s - t_first > OVERRUN_FACTOR * nominal_s:
            window.robot.stop()
            raise CamservoError(
                f"spin: still turning after {t_s - t_first:.0f} s, {OVERRUN_FACTOR:g} times "
                f"the {nominal_s:.0f} s that {cfg.turns} turns at {cfg.omega_radps} rad/s take"
            )
        t_s = window.step(turn)
    span = SpinSpan(first_frame=first, last_frame=window.position, t_first_s=t_first, t_last_s=t_s)
    window.still(cfg.settle_s, stop)
    return span


def spin(
    deploy: DeploymentPaths, devices: Devices, cfg: SpinConfig, events: EventSink = ignore
) -> SpinResult:
    """Record cfg.places spins into deploy.spin_recording, then have the operator draw
    each spin's two boxes. The spins finished so far are written to spins.json however
    the procedure ends; the robot is left stopped."""
    out = deploy.spin_recording
    if out.exists():
        raise CamservoError(f"spin recording {str(out)!r} already exists; use a new deployment")
    out.parent.mkdir(parents=True, exist_ok=True)
    camera, robot, operator = devices.camera, devices.robot, devices.operator
    spans: list[SpinSpan] = []
    window: _Window | None = None
    try:
        with stop_on_signals() as stop, Recorder(out, clock_s=camera.now_s) as rec:
            rec.listen(robot)  # the link's own repeats and zeros too
            window = _Window(camera, robot, rec)
            try:
                for place in range(cfg.places):
                    robot.stop()
                    events(Progress(STEP, "spin places", place, cfg.places))
                    if stop.requested or not operator.robot_placed(place, cfg.places):
                        break
                    span = _one_spin(window, cfg, operator, stop)
                    if span is None:
                        events(Message(STEP, f"spin {place + 1} cut short by a stop: left out"))
                        break
                    if span.last_frame - span.first_frame < 2 or span.t_last_s <= span.t_first_s:
                        # No frame between its first and last: nothing to label, no time
                        # to calibrate with (spins.json refuses such a spin).
                        events(Message(STEP, f"spin {place + 1} ended at once: left out", "warn"))
                    else:
                        spans.append(span)
                    if stop.requested:
                        break
            finally:
                robot.stop()
    finally:
        if window is not None and window.image_wh is not None:
            session = _session(window.image_wh, cfg, spans)
            write_json(session, out / SPINS_FILE)
    if window is None or window.image_wh is None:
        why = "was stopped" if window is not None and stop.requested else "ended"
        raise CamservoError(f"spin procedure {why} before the camera gave a frame; {out} kept")
    events(Progress(STEP, "spin places", len(spans), cfg.places))
    if spans and not stop.requested:
        operator.draw_spin_boxes(deploy, events)
    figures = {"spins": len(spans), "image_wh": list(session.image_wh)}
    state = "interrupted, kept" if stop.requested else "recorded"
    events(Result(STEP, figures, f"{state} {len(spans)} spins in {out}"))
    return SpinResult(session, stop.requested)


def _session(image_wh: tuple[int, int], cfg: SpinConfig, spans: list[SpinSpan]) -> SpinSession:
    return SpinSession(
        image_wh=image_wh, commanded_omega_radps=cfg.omega_radps, turns=cfg.turns, spins=spans
    )
