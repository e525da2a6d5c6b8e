"""The deployment's steps, started from the page: one at a time, watched, stoppable.

Each is the library's own step function, the one the CLI and the demo run. Steps that
move the robot (spin, wander, follow, and follow_fleet: every robot along the path
drawn for it) run in this process on the hub's camera and robots with the page as the
operator, so the stop button reaches their links at once. The others
(labelling and training) only read and write files and load the CPU: they run as
`camservo --events json` commands in a child process, so they never hold up the live
view or a control loop, and the page reads their events back line by line.
"""

from __future__ import annotations

import math
import os
import signal
import subprocess
import sys
import threading
import time
import traceback
from collections import deque
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Literal

import numpy as np
from pydantic import BaseModel, ConfigDict, Field

from camservo.control.step import FollowOptions, follow, load_path
from camservo.deployment import Deployment
from camservo.errors import CamservoError
from camservo.events import Event, Loop, Message, Progress, Result, from_json_line
from camservo.fleet.identify import Look
from camservo.fleet.run import FleetStep
from camservo.fleet.step import FleetFollowOptions, deployment_look, follow_fleet, load_paths
from camservo.gui.hub import ConflictError, Hub, HubRobot
from camservo.gui.plots import plot_detector_training, plot_loop_run
from camservo.gui.robots import robot_views
from camservo.interrupt import StopRequest
from camservo.io.devices import Devices, Operator
from camservo.perception.pose import Perception, PerceptionDetector
from camservo.spin.procedure import spin
from camservo.types import Twist
from camservo.wander.step import load_geofence, wander

StepName = Literal[
    "spin",
    "label_spins",
    "train_detector",
    "wander",
    "label_orientation",
    "train_orientation",
    "follow",
    "follow_fleet",
]
ROBOT_STEPS = ("spin", "wander", "follow", "follow_fleet")
OWN_STOP_STEPS = ("follow", "follow_fleet")  # they end cleanly on their stop request
CLI_ARGS: dict[str, list[str]] = {
    "label_spins": ["label", "spins"],
    "train_detector": ["train", "detector"],
    "label_orientation": ["label", "orientation"],
    "train_orientation": ["train", "orientation"],
}
CLI = "from camservo.cli.main import main; main()"
PLOTS_DIR = "gui"  # plots of finished steps, under the deployment

PerceptionFactory = Callable[[Deployment], Perception]
LookFactory = Callable[[Deployment], Look]


def deployment_look_of(deploy: Deployment) -> Look:
    """The deployment's detector, tracker and heading network, for several robots."""
    cfg = deploy.load_config()
    return deployment_look(deploy, cfg.tracker_fps(), cfg.tracker)


class StepOptions(BaseModel):
    """What the page may set for a step; everything else comes from the deployment."""

    model_config = ConfigDict(extra="forbid", frozen=True)
    minutes: float | None = Field(
        None, gt=0, le=600, description="wander: how long (the deployment's wander.minutes)"
    )
    max_seconds: float = Field(600.0, gt=0, le=7200, description="follow: give up after")
    epochs: int | None = Field(None, ge=1, le=1000, description="training: epochs")


@dataclass
class StepRun:
    name: str
    started_s: float = field(default_factory=time.monotonic)
    state: Literal["running", "done", "stopped", "failed"] = "running"
    phase: str = "starting"
    progress: float | None = None
    message: str = ""
    result: dict[str, object] = field(default_factory=dict)
    plots: list[str] = field(default_factory=list)
    log: deque[str] = field(default_factory=lambda: deque(maxlen=200))
    ended_s: float | None = None
    stop: StopRequest = field(default_factory=StopRequest)
    link: HubRobot | None = None  # the first robot's
    links: dict[str, HubRobot] = field(default_factory=dict)  # every robot's it drives
    proc: subprocess.Popen | None = None
    placed: threading.Event = field(default_factory=threading.Event)
    spin_done: threading.Event = field(default_factory=threading.Event)
    waiting_for: str | None = None  # "placed" or "spin_done": the spin's operator buttons
    trace: list[tuple[float, ...]] = field(default_factory=list)  # for the step's plot

    def json(self) -> dict[str, object]:
        end = self.ended_s if self.ended_s is not None else time.monotonic()
        return {
            "name": self.name,
            "state": self.state,
            "phase": self.phase,
            "progress": self.progress,
            "message": self.message,
            "result": self.result,
            "plots": self.plots,
            "log": list(self.log)[-40:],
            "elapsed_s": end - self.started_s,
            "waiting_for": self.waiting_for,
        }


class StepRunner:
    def __init__(
        self,
        hub: Hub,
        deploy: Deployment,
        perception: PerceptionFactory | None = None,
        look: LookFactory = deployment_look_of,
    ) -> None:
        self.hub, self.deploy = hub, deploy
        self.perception_factory, self.look_factory = perception, look
        self.current: StepRun | None = None
        self.finished: dict[str, StepRun] = {}
        self._lock = threading.Lock()
        self._thread: threading.Thread | None = None

    def start(self, name: StepName, client: str, options: StepOptions) -> StepRun:
        with self._lock:
            if self.current is not None and self.current.state == "running":
                raise ConflictError(f"step {self.current.name} is running; stop it or wait")
            self.hub.control.acquire(client)
            run = StepRun(name)
            self.current = run
            if name in ROBOT_STEPS:
                self.hub.control.pinned = True
                names = None if name == "follow_fleet" else [self.hub.robot_name]
                run.links = self.hub.step_links(name, names)
                run.link = run.links[self.hub.robot_name]
                target = self._robot_step
            else:
                target = self._cli_step
            self._thread = threading.Thread(
                target=target, args=(run, options), name=f"gui-step-{name}", daemon=True
            )
            self._thread.start()
        return run

    def stop_motion(self) -> None:
        """The stop button: a step that drives ends, and the robot gets zero now."""
        run = self.current
        if run is not None and run.state == "running" and run.name in ROBOT_STEPS:
            run.stop.request()
        self.hub.stop_all()

    def cancel(self) -> None:
        """End whatever step runs, a training too (it is told as by Ctrl-C)."""
        run = self.current
        if run is None or run.state != "running":
            return
        run.stop.request()
        if run.proc is not None and run.proc.poll() is None:
            os.killpg(run.proc.pid, signal.SIGINT)
        self.hub.stop_all()

    def operator(self, client: str, button: Literal["placed", "spin_done"]) -> None:
        run = self.current
        if run is None or run.name != "spin" or run.state != "running":
            raise ConflictError("no spin procedure is running")
        if run.waiting_for != button:
            raise ConflictError(f"the spin procedure is not waiting for {button!r} now")
        self.hub.control.acquire(client)
        (run.placed if button == "placed" else run.spin_done).set()

    def brief(self) -> dict[str, object] | None:
        """The running (or last) step in a few fields, for the page's 10 Hz poll."""
        run = self.current
        if run is None:
            return None
        keys = ("name", "state", "phase", "progress", "message", "waiting_for")
        return {k: getattr(run, k) for k in keys}

    def status(self) -> dict[str, object]:
        return {
            "current": self.current.json() if self.current is not None else None,
            "finished": {k: r.json() for k, r in self.finished.items()},
        }

    def shutdown(self, timeout_s: float = 10.0) -> None:
        self.cancel()
        run, thread = self.current, self._thread
        if thread is not None:
            thread.join(timeout=timeout_s)
        if run is not None and run.proc is not None and run.proc.poll() is None:
            run.proc.kill()
            run.proc.wait(timeout=5.0)

    def _finish(self, run: StepRun, state: str, message: str = "") -> None:
        run.state, run.ended_s = state, time.monotonic()  # type: ignore[assignment]
        run.message = message or run.message
        run.waiting_for = None
        self.finished[run.name] = run
        self.hub.control.pinned = False

    # --- steps that drive the robot -----------------------------------------------------

    def _robot_step(self, run: StepRun, options: StepOptions) -> None:
        assert run.link is not None
        # follow has a stop request of its own: it ends cleanly, with its results.
        camera = self.hub.step_camera(run.link, end_on_halt=run.name not in OWN_STOP_STEPS)
        turns = self.deploy.load_config().spin.turns
        first = self.hub.robot_name
        others = {n: link for n, link in run.links.items() if n != first}
        operator = PageOperator(run, self.hub, turns)
        devices = Devices(camera, run.link, operator, first, others)  # type: ignore[arg-type]
        state, message = "done", ""
        steps = {
            "spin": self._spin,
            "wander": self._wander,
            "follow": self._follow,
            "follow_fleet": self._follow_fleet,
        }
        try:
            steps[run.name](run, devices, options)
            if run.stop.requested or run.link.halted.is_set():
                state, message = "stopped", "stopped on request"
        except StopIteration:
            state, message = "stopped", "stopped on request"
        except (CamservoError, OSError, ValueError) as err:
            state, message = "failed", str(err)
        except Exception as err:  # a bug: keep the server up, show it, stop the robot
            run.log.extend(traceback.format_exc().splitlines())
            state, message = "failed", f"{type(err).__name__}: {err}"
        finally:
            try:
                self.hub.stop_all()
            finally:
                self.hub.release_step(run.link)
                self._finish(run, state, message)

    def _perception(self) -> Perception | None:
        factory = self.perception_factory
        return factory(self.deploy) if factory is not None else None

    def _spin(self, run: StepRun, devices: Devices, options: StepOptions) -> None:
        cfg = self.deploy.load_config().spin
        spin(self.deploy, devices, cfg, RunEvents(run, self.hub))

    def _wander(self, run: StepRun, devices: Devices, options: StepOptions) -> None:
        full = self.deploy.load_config()
        cfg = full.wander
        if options.minutes is not None:
            cfg = cfg.model_copy(update={"minutes": options.minutes})
        perception = self._perception()
        detector = PerceptionDetector(perception) if perception is not None else None
        events = RunEvents(run, self.hub)
        wander(self.deploy, devices, cfg, events, detector, run.stop, full.heading_training())
        fence = load_geofence(self.deploy)
        self._plot(run, "wander", fence_px=fence.polygon_px)

    def _follow(self, run: StepRun, devices: Devices, options: StepOptions) -> None:
        cfg = self.deploy.load_config()
        chosen = FollowOptions(
            follow=cfg.follow, safety=cfg.safety, max_seconds=options.max_seconds
        )
        events = RunEvents(run, self.hub)
        follow(self.deploy, devices, chosen, events, self._perception(), run.stop)
        self._plot(run, "follow", path_px=load_path(self.deploy).corners_px)

    def _follow_fleet(self, run: StepRun, devices: Devices, options: StepOptions) -> None:
        cfg = self.deploy.load_config()
        files = {n: self.deploy.robot_path_file(n) for n in devices.links}
        paths = load_paths({n: f for n, f in files.items() if f.exists()})
        if not paths:
            raise CamservoError(
                "follow_fleet: no robot has a path yet; draw one for each robot to drive "
                "(Geofence & path, path for ...)"
            )
        chosen = FleetFollowOptions(
            follow=cfg.follow, safety=cfg.safety, fleet=cfg.fleet, max_seconds=options.max_seconds
        )
        look = self.look_factory(self.deploy)

        def seen(step: FleetStep) -> None:
            self.hub.note_robots(robot_views(step, list(devices.links)))

        events = RunEvents(run, self.hub)
        follow_fleet(self.deploy, devices, paths, chosen, look, events, run.stop, seen)

    def _plot(self, run: StepRun, title: str, **drawn) -> None:
        out = self.deploy.root / PLOTS_DIR / f"{title}.png"
        arr = np.array(run.trace, dtype=float).reshape(-1, 6)
        plot_loop_run(arr, self.hub.require_image_wh(), title, out, **drawn)
        run.plots = [str(out.relative_to(self.deploy.root))]

    # --- steps in a child process -------------------------------------------------------

    def _cli_step(self, run: StepRun, options: StepOptions) -> None:
        args = [*CLI_ARGS[run.name], "-d", str(self.deploy.root)]
        if options.epochs is not None and run.name.startswith("train"):
            args += ["--epochs", str(options.epochs)]
        run.phase = "camservo " + " ".join(CLI_ARGS[run.name])
        events = RunEvents(run, self.hub)
        try:
            run.proc = subprocess.Popen(
                [sys.executable, "-c", CLI, "--events", "json", *args],
                stdout=subprocess.PIPE,
                stderr=subprocess.STDOUT,
                env={**os.environ, "PYTHONUNBUFFERED": "1"},
                start_new_session=True,  # its own group: a cancel reaches its workers too
            )
            _read_events(run, events)
            code = run.proc.wait()
        except Exception as err:
            self._finish(run, "failed", f"{type(err).__name__}: {err}")
            return
        last = run.log[-1] if run.log else ""
        if run.stop.requested:
            self._finish(run, "stopped", "cancelled")
        elif code != 0:
            self._finish(run, "failed", last or f"exited with {code}")
        else:
            run.progress = 1.0
            self._plots_of(run)
            self._finish(run, "done")

    def _plots_of(self, run: StepRun) -> None:
        if run.name != "train_detector":
            return
        d = self.deploy
        out = d.root / PLOTS_DIR / "train_detector.png"
        try:
            if plot_detector_training(d.detector_dir / "train" / "results.csv", out):
                run.plots = [str(out.relative_to(d.root))]
        except (OSError, ValueError, KeyError) as err:
            run.log.append(f"(training plot not made: {err})")


class RunEvents:
    """A step's events on the page: its phase, progress, log and result, and each loop
    pass on the live view's overlay."""

    def __init__(self, run: StepRun, hub: Hub) -> None:
        self.run, self.hub = run, hub

    def __call__(self, event: Event) -> None:
        run = self.run
        if isinstance(event, Progress):
            run.progress = event.fraction
            run.phase = f"{event.what}: {event.done:.0f}" + (
                f" of {event.total:.0f}" if event.total else ""
            )
        elif isinstance(event, Message):
            run.log.append(event.text)
            run.message = event.text
        elif isinstance(event, Result):
            run.result = dict(event.figures)
            run.message = event.message or run.message
        elif isinstance(event, Loop):
            self._loop(event)

    def _loop(self, event: Loop) -> None:
        run = self.run
        view = _pose_view(event)
        command = Twist(event.v_mps, event.omega_radps)
        self.hub.note_loop(
            view, command, event.mode, event.target_px, event.reason, event.frame_t_s
        )
        run.phase = event.phase or run.phase
        run.progress = event.progress if event.progress is not None else run.progress
        u, v = event.point_px if event.point_px is not None else (math.nan, math.nan)
        conf = event.heading_confidence if event.heading_confidence is not None else math.nan
        run.trace.append((event.t_s, u, v, event.v_mps, event.omega_radps, conf))


class PageOperator(Operator):
    """The spin procedure's operator: the page's buttons, with teleop between spins."""

    def __init__(self, run: StepRun, hub: Hub, turns: int) -> None:
        self.run, self.hub, self.turns = run, hub, turns

    def robot_placed(self, place: int, places: int) -> bool:
        run = self.run
        run.phase = f"place {place + 1}/{places}: drive the robot there, then press Robot placed"
        run.progress = place / places
        run.waiting_for = "placed"
        self.hub.teleop_allowed = True  # the operator drives it there
        while not run.placed.wait(0.1):
            if run.stop.requested or run.link is None or run.link.halted.is_set():
                self.hub.teleop_allowed = False
                return False
        run.placed.clear()
        self.hub.stop_all_teleop()
        run.waiting_for = "spin_done"
        run.phase = f"spinning at place {place + 1}/{places}: press Spin done after {self.turns}"
        run.phase += " full turns, when it faces as it did at the start"
        return True

    def spin_finished(self, elapsed_s: float) -> bool:
        if self.run.spin_done.is_set():
            self.run.spin_done.clear()
            self.run.waiting_for = None
            return True
        return self.run.stop.requested


def _pose_view(event: Loop) -> dict[str, object] | None:
    """The overlay's pose: the box, the robot's point and, with a heading, the arrow."""
    if event.box_xyxy_px is None:
        return None
    view: dict[str, object] = {"box_xyxy_px": list(event.box_xyxy_px), "t_s": event.frame_t_s}
    if event.point_px is not None:
        view["u_px"], view["v_px"] = event.point_px
    if event.phi_rad is not None:
        view["phi_rad"] = event.phi_rad
        view["heading_confidence"] = event.heading_confidence
        view["detection_score"] = event.detection_score
    return view


def _read_events(run: StepRun, events: RunEvents) -> None:
    """The child's output, line by line: its events to the page, other lines to the log."""
    assert run.proc is not None and run.proc.stdout is not None
    for raw in run.proc.stdout:
        line = raw.decode("utf-8", "replace").rstrip()
        event = from_json_line(line) if line.startswith("{") else None
        if event is not None:
            events(event)
        elif line and (not run.log or run.log[-1] != line):
            run.log.append(line)
