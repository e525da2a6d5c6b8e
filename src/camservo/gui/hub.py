"""The GUI session's one camera and its robots, shared by the live view, teleop and steps.

One thread pumps the camera and keeps only its newest frame; the live view and a running
step each take the newest frame from here, so a slow browser never holds up the control
loop (it skips frames instead). Every command to a robot goes through one lock, so
`stop_all` is final: once it returns, the running step's links send only zero to every
robot and teleop is off, whatever was running. Teleop drives the first robot.
"""

from __future__ import annotations

import contextlib
import statistics
import threading
import time
from collections import deque
from collections.abc import Callable
from dataclasses import dataclass, field

from camservo.errors import CamservoError
from camservo.gui.config import GuiConfig
from camservo.io.base import FrameSource, RobotLink
from camservo.io.recording_format import encode_jpeg
from camservo.types import STOP, Frame, Twist

RATE_WINDOW_S = 2.0
GIVE_UP_S = 10.0  # a step's blocking read() fails after this long without a frame


class ConflictError(CamservoError):
    """A request that cannot be served now: another client or a step holds the robot."""


class ControlLock:
    """Which client may move the robot: the first to ask, until it lets go or goes idle."""

    def __init__(self, idle_s: float) -> None:
        self.idle_s = idle_s
        self.holder: str | None = None
        self.last_s = 0.0
        self.pinned = False  # a step the holder started keeps control while it runs
        self._lock = threading.Lock()

    def acquire(self, client: str) -> None:
        """Take or renew control for client; ConflictError while another client holds it."""
        if not client:
            raise ConflictError("requests that move the robot need an X-Camservo-Client header")
        now = time.monotonic()
        with self._lock:
            free = self.holder is None or (not self.pinned and now - self.last_s > self.idle_s)
            if not free and self.holder != client:
                raise ConflictError("another client holds control of the robot; it must release it")
            self.holder, self.last_s = client, now

    def release(self, client: str) -> bool:
        with self._lock:
            if self.holder != client:
                return False
            self.holder, self.pinned = None, False
            return True

    def held_by(self, client: str) -> str | None:
        """'you', 'other' or None, as one client sees it."""
        with self._lock:
            idle = not self.pinned and time.monotonic() - self.last_s > self.idle_s
            if self.holder is None or idle:
                return None
            return "you" if self.holder == client else "other"


@dataclass
class Overlay:
    """What the picture's overlay shows: the loop's last pose, command and mode."""

    pose: dict | None = None  # box_xyxy_px, t_s, and with a heading phi_rad and confidence
    command: Twist = STOP
    mode: str = "idle"
    target_px: tuple[float, float] | None = None
    reason: str | None = None
    updated_s: float = 0.0
    loop_times: deque[float] = field(default_factory=deque)
    latencies_s: deque[tuple[float, float]] = field(default_factory=deque)


def _rate_hz(times: deque[float], now: float) -> float:
    while times and times[0] < now - RATE_WINDOW_S:
        times.popleft()
    return (len(times) - 1) / (times[-1] - times[0]) if len(times) > 2 else 0.0


class Hub:
    def __init__(
        self,
        camera: FrameSource,
        robot: RobotLink,
        cfg: GuiConfig,
        others: dict[str, RobotLink] | None = None,
        robot_name: str = "robot1",
    ) -> None:
        self.camera, self.robot, self.cfg = camera, robot, cfg
        self.robot_name, self.others = robot_name, dict(others or {})
        self.control = ControlLock(cfg.control_idle_s)
        self._frame_cond = threading.Condition()
        self._frame: Frame | None = None
        self._seq = 0
        self._jpeg: tuple[int, bytes] | None = None
        self._jpeg_lock = threading.Lock()
        self._arrivals: deque[float] = deque()
        self.camera_error: str | None = None
        self._closed = threading.Event()
        self.robot_lock = threading.Lock()
        self._step_links: list[HubRobot] = []
        self.teleop_allowed = True  # False while a step drives the robot itself
        self._teleop_last_s: float | None = None
        self.deadman_stops = 0
        self.overlay = Overlay()
        self.fleet: dict[str, dict] = {}  # per robot, the fleet loop's last pass
        self._overlay_lock = threading.Lock()
        self._threads = [
            threading.Thread(target=self._pump, name="gui-camera", daemon=True),
            threading.Thread(target=self._deadman, name="gui-deadman", daemon=True),
        ]
        for t in self._threads:
            t.start()

    # --- frames -------------------------------------------------------------------------

    def _pump(self) -> None:
        while not self._closed.is_set():
            try:
                frame = self.camera.read_within(0.5)
            except StopIteration:
                self.camera_error = "the camera stream ended"
                break
            except (CamservoError, OSError) as err:
                self.camera_error = str(err)
                time.sleep(0.5)
                continue
            if frame is None:
                continue
            with self._frame_cond:
                self._frame, self._seq = frame, self._seq + 1
                self._arrivals.append(time.monotonic())
                self._frame_cond.notify_all()
        with self._frame_cond:
            self._frame_cond.notify_all()

    def wait_frame(self, after_seq: int, timeout_s: float) -> tuple[int, Frame | None]:
        """The newest frame when newer than after_seq, waiting up to timeout_s."""
        with self._frame_cond:
            self._frame_cond.wait_for(
                lambda: self._seq > after_seq or self._closed.is_set(), timeout=timeout_s
            )
            if self._seq > after_seq:
                return self._seq, self._frame
            return self._seq, None

    def wait_jpeg(self, after_seq: int, timeout_s: float) -> tuple[int, bytes | None]:
        """The newest frame as JPEG, encoded once however many viewers want it."""
        seq, frame = self.wait_frame(after_seq, timeout_s)
        if frame is None:
            return seq, None
        with self._jpeg_lock:
            if self._jpeg is None or self._jpeg[0] != seq:
                self._jpeg = (seq, encode_jpeg(frame.image_bgr, self.cfg.jpeg_quality).tobytes())
            return self._jpeg

    @property
    def image_wh(self) -> tuple[int, int] | None:
        frame = self._frame
        return frame.size_wh if frame is not None else None

    def require_image_wh(self) -> tuple[int, int]:
        wh = self.image_wh
        if wh is None:
            raise ConflictError("no camera frame yet: the picture's size is not known")
        return wh

    @property
    def closed(self) -> bool:
        return self._closed.is_set()

    # --- the robots ---------------------------------------------------------------------

    @property
    def links(self) -> dict[str, RobotLink]:
        """Every robot's own link by name, the first robot's first."""
        return {self.robot_name: self.robot, **self.others}

    def step_link(self, owner: str) -> HubRobot:
        """A RobotLink to the first robot for a step; it drives until stop_all or its
        own close."""
        return self.step_links(owner, [self.robot_name])[self.robot_name]

    def step_links(self, owner: str, names: list[str] | None = None) -> dict[str, HubRobot]:
        """A step's RobotLink to each robot named (all by default), as step_link."""
        links = self.links
        made = {n: HubRobot(self, owner, links[n]) for n in (names or list(links))}
        with self.robot_lock:
            self._step_links = list(made.values())
            self.teleop_allowed = False
            self._teleop_last_s = None
        with self._overlay_lock:
            self.fleet = {}
        return made

    def step_camera(self, link: HubRobot, end_on_halt: bool = True) -> HubCamera:
        return HubCamera(self, link, end_on_halt)

    def release_step(self, link: HubRobot) -> None:
        with self.robot_lock:
            if link in self._step_links:
                self._step_links = []
                self.teleop_allowed = True
        self.set_mode("idle", None)

    def teleop(self, client: str, v_mps: float, omega_radps: float) -> Twist:
        """One teleop command, clipped to the limits; it lasts deadman_s unless renewed."""
        twist = Twist(v_mps, omega_radps).clipped(
            self.cfg.teleop_max_v_mps, self.cfg.teleop_max_omega_radps
        )
        if not self.teleop_allowed and not twist.is_zero:
            raise ConflictError("a step is driving the robot: stop it before teleop")
        self.control.acquire(client)
        with self.robot_lock:
            if not self.teleop_allowed and not twist.is_zero:
                raise ConflictError("a step is driving the robot: stop it before teleop")
            sent = self.robot.send(twist)
            self._teleop_last_s = None if sent.is_zero else time.monotonic()
        self.note_command(sent, "teleop" if not sent.is_zero else "idle")
        return sent

    def _deadman(self) -> None:
        while not self._closed.wait(0.05):
            with self.robot_lock:
                last = self._teleop_last_s
                if last is None or time.monotonic() - last <= self.cfg.deadman_s:
                    continue
                self._teleop_last_s = None
                self.deadman_stops += 1
                with contextlib.suppress(CamservoError, OSError):
                    self.robot.stop()  # a dead link stops the robot by its own watchdog
            self.note_command(STOP, "idle")

    def stop_all_teleop(self) -> None:
        """A step takes the robot back from the operator: teleop ends, zero first."""
        with self.robot_lock:
            self.teleop_allowed = False
            self._teleop_last_s = None
            self.robot.stop()
        self.note_command(STOP, None)

    def stop_all(self) -> Twist:
        """Zero velocity now to every robot: the running step's links turn to zero,
        teleop ends. Every link is told before the first error is raised."""
        errors: list[Exception] = []
        with self.robot_lock:
            for link in self._step_links:
                link.halt()
            self._teleop_last_s = None
            sent = STOP
            for name, link in self.links.items():
                try:
                    stopped = link.stop()
                    sent = stopped if name == self.robot_name else sent
                except (CamservoError, OSError) as err:
                    errors.append(err)
        self.note_command(sent, None)
        if errors:
            raise errors[0]
        return sent

    def close(self) -> None:
        """Stop the robot and end the hub's threads; the devices' owner closes them."""
        if self._closed.is_set():
            return
        try:
            self.stop_all()
        finally:
            self._closed.set()
            for t in self._threads:
                t.join(timeout=3.0)

    # --- what the overlay shows ---------------------------------------------------------

    def note_command(self, command: Twist, mode: str | None) -> None:
        with self._overlay_lock:
            self.overlay.command = command
            if mode is not None:
                self.overlay.mode = mode
            self.overlay.updated_s = time.monotonic()

    def set_mode(self, mode: str, target_px: tuple[float, float] | None) -> None:
        with self._overlay_lock:
            self.overlay.mode, self.overlay.target_px = mode, target_px

    def note_loop(
        self,
        pose: dict | None,
        command: Twist,
        mode: str,
        target_px: tuple[float, float] | None,
        reason: str | None,
        frame_t_s: float | None,
    ) -> None:
        """One pass of a step's loop; frame_t_s: arrival time of the frame it answered."""
        now = time.monotonic()
        with self._overlay_lock:
            o = self.overlay
            o.pose = pose if pose is not None else o.pose
            o.command, o.mode, o.target_px, o.reason, o.updated_s = (
                command,
                mode,
                target_px,
                reason,
                now,
            )
            o.loop_times.append(now)
            if frame_t_s is not None:
                o.latencies_s.append((now, now - frame_t_s))
            while o.latencies_s and o.latencies_s[0][0] < now - RATE_WINDOW_S:
                o.latencies_s.popleft()

    def note_robots(self, seen: dict[str, dict]) -> None:
        """One pass of a loop that drives several robots: each robot's view (its track,
        box, heading, command, state), as `camservo.gui.robots.robot_views` makes them."""
        now = time.monotonic()
        with self._overlay_lock:
            self.fleet = seen
            self.overlay.mode = "fleet"
            self.overlay.loop_times.append(now)
            self.overlay.updated_s = now

    def robots(self) -> list[dict]:
        """Every robot by name, with what the running (or last) fleet loop saw of it."""
        with self._overlay_lock:
            fleet = self.fleet
        return [{"name": n, **fleet.get(n, {})} for n in self.links]

    def state(self) -> dict:
        now = time.monotonic()
        with self._frame_cond:
            camera_hz = _rate_hz(self._arrivals, now)
            frame = self._frame
        with self._overlay_lock:
            o = self.overlay
            pose = o.pose
            lat = [x for _, x in o.latencies_s]
            state = {
                "image_wh": list(frame.size_wh) if frame else None,
                "frame_index": frame.index if frame else None,
                "frame_age_s": now - frame.t_s if frame else None,
                "camera_fps": camera_hz,
                "camera_error": self.camera_error,
                "loop_hz": _rate_hz(o.loop_times, now),
                "latency_ms": 1000 * statistics.median(lat) if lat else None,
                "latency_max_ms": 1000 * max(lat) if lat else None,
                "mode": o.mode,
                "target_px": list(o.target_px) if o.target_px else None,
                "reason": o.reason,
                "command": {"v_mps": o.command.v_mps, "omega_radps": o.command.omega_radps},
                "pose": {**pose, "age_s": now - pose["t_s"]} if pose is not None else None,
            }
        state["teleop"] = {
            "allowed": self.teleop_allowed,
            "active": self._teleop_last_s is not None,
            "max_v_mps": self.cfg.teleop_max_v_mps,
            "max_omega_radps": self.cfg.teleop_max_omega_radps,
            "deadman_s": self.cfg.deadman_s,
            "deadman_stops": self.deadman_stops,
        }
        state["robots"] = self.robots()
        return state


class HubRobot(RobotLink):
    """A step's link to one of the hub's robots (the first by default), until stop_all
    halts it; closing never closes the robot's link (the next step and teleop still need
    it), it only stops the robot."""

    def __init__(self, hub: Hub, owner: str, target: RobotLink | None = None) -> None:
        self.hub, self.owner = hub, owner
        self.target = target if target is not None else hub.robot
        self.halted = threading.Event()
        self.on_sent: Callable[[Twist], None] | None = None

    def halt(self) -> None:
        """Called under the hub's robot lock: from now on only zero goes out."""
        self.halted.set()

    def send(self, twist: Twist) -> Twist:
        with self.hub.robot_lock:
            if self.halted.is_set():
                twist = STOP
            sent = self.target.send(twist)
        if self.target is self.hub.robot:
            self.hub.note_command(sent, None)
        if self.on_sent is not None:
            self.on_sent(sent)
        return sent

    @property
    def reachable(self) -> bool:
        return self.target.reachable

    # A step's recorder listens to the robot's own link: what it publishes, its repeats
    # and watchdog zeros included, is what reached the robot.
    @property  # type: ignore[override]
    def published_listener(self):
        return self.target.published_listener

    @published_listener.setter
    def published_listener(self, listener) -> None:
        self.target.published_listener = listener

    @property  # type: ignore[override]
    def sim_time(self) -> bool:
        return self.target.sim_time

    def close(self) -> None:
        with self.hub.robot_lock:
            self.target.stop()


class HubCamera(FrameSource):
    """A step's camera: the hub's newest frames. When its step is halted it ends (a loop
    with no stop request of its own ends with the stream), or, with end_on_halt off,
    gives no frame (a loop that checks its stop request ends at its next pass)."""

    def __init__(self, hub: Hub, link: HubRobot, end_on_halt: bool = True) -> None:
        self.hub, self.link, self.end_on_halt = hub, link, end_on_halt
        self._seq = hub._seq  # only frames that arrive from now on
        self.last_frame_t_s: float | None = None
        self.repeats_pictures = hub.camera.repeats_pictures  # the hub's camera's, passed on

    def read_within(self, timeout_s: float) -> Frame | None:
        deadline = time.monotonic() + timeout_s
        while True:
            if self.hub.closed or (self.link.halted.is_set() and self.end_on_halt):
                raise StopIteration
            if self.link.halted.is_set():
                return None
            wait_s = min(0.1, deadline - time.monotonic())
            if wait_s <= 0:
                return None
            seq, frame = self.hub.wait_frame(self._seq, wait_s)
            if frame is not None:
                self._seq, self.last_frame_t_s = seq, frame.t_s
                return frame

    def read(self) -> Frame:
        frame = self.read_within(GIVE_UP_S)
        if frame is None:
            raise CamservoError(f"camera: no frame for {GIVE_UP_S:g} s (stream stopped)")
        return frame

    def now_s(self) -> float:
        return self.hub.camera.now_s()
