"""The deployment's steps, started from the page: one at a time, watched, stoppable.

Steps that move the robot (spin, wander, follow) run in this process on the hub's
camera and robot, so the stop button reaches their link at once. The others (labelling
and training) only read and write files and load the CPU: they run as `camservo`
commands in a child process, so they never hold up the live view or a control loop,
and their progress bar is read from their output.
"""

from __future__ import annotations

import json
import math
import os
import re
import signal
import subprocess
import sys
import threading
import time
import traceback
from collections import deque
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Literal

import numpy as np
from pydantic import BaseModel, ConfigDict, Field

from camservo.config import load_json
from camservo.deployment import Deployment
from camservo.errors import CamservoError
from camservo.gui.hub import ConflictError, Hub, HubCamera, HubRobot
from camservo.gui.plots import plot_detector_training, plot_loop_run
from camservo.interrupt import StopRequest
from camservo.perception.pose import Perception, PerceptionDetector

StepName = Literal[
    "spin",
    "label_spins",
    "train_detector",
    "wander",
    "label_orientation",
    "train_orientation",
    "follow",
]
ROBOT_STEPS = ("spin", "wander", "follow")
CLI_ARGS: dict[str, list[str]] = {
    "label_spins": ["label", "spins"],
    "train_detector": ["train", "detector"],
    "label_orientation": ["label", "orientation"],
    "train_orientation": ["train", "orientation"],
}
CLI = "from camservo.cli.main import main; main()"
ANSI = re.compile(r"\x1b\[[0-9;?]*[A-Za-z]")
BAR = re.compile(r"^(?P<what>.*?)\s*[━╸╺╾╼ ]+\s+(?P<pct>\d{1,3})%")
PLOTS_DIR = "gui"  # plots of finished steps, under the deployment

PerceptionFactory = Callable[[Deployment], Perception]


class StepOptions(BaseModel):
    """What the page may set for a step; everything else comes from the deployment."""

    model_config = ConfigDict(extra="forbid", frozen=True)
    minutes: float = Field(5.0, gt=0, le=600, description="wander: how long")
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
    link: HubRobot | None = None
    proc: subprocess.Popen | None = None
    placed: threading.Event = field(default_factory=threading.Event)
    spin_done: threading.Event = field(default_factory=threading.Event)
    waiting_for: str | None = None  # "placed" or "spin_done": the spin's operator buttons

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
        self, hub: Hub, deploy: Deployment, perception: PerceptionFactory | None = None
    ) -> None:
        self.hub, self.deploy = hub, deploy
        self.perception_factory = perception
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
                run.link = self.hub.step_link(name)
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
        camera = self.hub.step_camera(run.link, end_on_halt=run.name != "follow")
        state, message = "done", ""
        try:
            {"spin": self._spin, "wander": self._wander, "follow": self._follow}[run.name](
                run, camera, run.link, options
            )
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

    def _spin(self, run: StepRun, camera: HubCamera, link: HubRobot, options: StepOptions):
        from camservo.spin.real import record_spins_real

        cfg = self.deploy.load_config().spin
        operator = _ButtonOperator(run, self.hub, cfg.turns)
        session, _ = record_spins_real(camera, link, cfg, self.deploy.spin_recording, operator)
        run.result = {"spins": len(session.spins), "image_wh": list(session.image_wh)}
        run.message = (
            f"recorded {len(session.spins)} spins; draw a box on each spin's first and last "
            "frame in the Spins panel"
        )

    def _wander(self, run: StepRun, camera: HubCamera, link: HubRobot, options: StepOptions):
        from camservo.detect.steps import load_deployment_detector
        from camservo.wander.controller import WanderController
        from camservo.wander.geofence import Geofence
        from camservo.wander.real import load_rotation
        from camservo.wander.run import run_wander

        deploy, cfg = self.deploy, self.deploy.load_config()
        fence = load_json(
            deploy.require(deploy.geofence, "drawing the geofence"), Geofence, "geofence"
        )
        _same_size("geofence", fence.image_wh, self.hub.require_image_wh())
        rotation = load_rotation(deploy)
        if self.perception_factory is not None:
            detector = PerceptionDetector(self.perception_factory(deploy))
        else:
            detector = load_deployment_detector(deploy)
        controller = WanderController(fence, rotation, cfg.wander)
        watch = _WanderWatch(detector, controller, self.hub, run)
        link.on_sent = watch.sent
        run.phase = "wandering"
        summary = run_wander(
            camera, link, watch, controller, deploy.wander_recording, options.minutes * 60.0
        )
        run.result = {
            "frames": summary.frames,
            "minutes": summary.seconds / 60.0,
            "detected_share": summary.detected_share,
            "turns": summary.turns,
            "blind_stops": summary.blind_stops,
            "stall_stops": summary.stall_stops,
        }
        run.message = f"recorded {summary.seconds / 60:.1f} min in {deploy.wander_recording}"
        self._plot(run, watch.trace, "wander", fence_px=fence.polygon_px)

    def _follow(self, run: StepRun, camera: HubCamera, link: HubRobot, options: StepOptions):
        from camservo.control.follower import PathFollower
        from camservo.control.path import ImagePath
        from camservo.control.run import LoopStep, run_follow

        deploy, cfg = self.deploy, self.deploy.load_config()
        path = load_json(deploy.require(deploy.path_file, "drawing the path"), ImagePath, "path")
        _same_size("path", path.image_wh, self.hub.require_image_wh())
        if self.perception_factory is not None:
            perception = self.perception_factory(deploy)
        else:
            from camservo.perception.load import load_perception

            perception = load_perception(deploy)
        follower = PathFollower(path, cfg.follow, path.robot_size_px)
        trace: list[tuple[float, ...]] = []

        def on_step(step: LoopStep) -> None:
            pose = step.pose
            target = None if follower.done else follower.segment.b_px
            view = None if pose is None else _pose_view(pose)
            self.hub.note_loop(
                view, step.command, step.mode, target, step.reason, pose.t_s if pose else None
            )
            run.phase = f"{step.mode}, segment {follower.k + 1}/{len(follower.segments)}"
            run.progress = follower.k / len(follower.segments) if not follower.done else 1.0
            u, v = (pose.u_px, pose.v_px) if pose is not None else (math.nan, math.nan)
            conf = pose.heading_confidence if pose is not None else math.nan
            trace.append((step.t_s, u, v, step.command.v_mps, step.command.omega_radps, conf))

        summary = run_follow(
            camera,
            link,
            perception,
            follower,
            cfg.safety,
            out=_fresh(deploy.follow_dir / "recording"),
            max_duration_s=options.max_seconds,
            on_step=on_step,
            stop_request=run.stop,
        )
        run.result = {
            "completed": summary.completed,
            "frames": summary.frames,
            "seconds": summary.seconds,
            "fault": summary.fault,
            "stops": summary.stops,
        }
        if summary.completed:
            run.message = f"reached the last corner in {summary.seconds:.1f} s"
        elif summary.fault:
            run.message = f"stopped: {summary.fault}"
        self._plot(run, trace, "follow", path_px=path.corners_px)

    def _plot(self, run: StepRun, trace: list, title: str, **drawn) -> None:
        out = self.deploy.root / PLOTS_DIR / f"{title}.png"
        arr = np.array(trace, dtype=float).reshape(-1, 6)
        plot_loop_run(arr, self.hub.require_image_wh(), title, out, **drawn)
        run.plots = [str(out.relative_to(self.deploy.root))]

    # --- steps in a child process -------------------------------------------------------

    def _cli_step(self, run: StepRun, options: StepOptions) -> None:
        args = [*CLI_ARGS[run.name], "-d", str(self.deploy.root)]
        if options.epochs is not None and run.name.startswith("train"):
            args += ["--epochs", str(options.epochs)]
        # rich draws its progress bars only on a terminal; these make it draw them anyway.
        env = {**os.environ, "TTY_COMPATIBLE": "1", "TTY_INTERACTIVE": "1", "COLUMNS": "100"}
        env["PYTHONUNBUFFERED"] = "1"
        run.phase = "camservo " + " ".join(CLI_ARGS[run.name])
        try:
            run.proc = subprocess.Popen(
                [sys.executable, "-c", CLI, *args],
                stdout=subprocess.PIPE,
                stderr=subprocess.STDOUT,
                env=env,
                start_new_session=True,  # its own group: a cancel reaches its workers too
            )
            _read_progress(run)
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
            self._results_of(run)
            self._finish(run, "done", last)

    def _results_of(self, run: StepRun) -> None:
        """Key figures and plots of a finished step, from the files it wrote."""
        d = self.deploy
        try:
            if run.name == "label_spins":
                run.result = json.loads(d.rotation_calibration.read_text())
            elif run.name == "train_detector":
                run.result = json.loads((d.detector_dir / "metrics.json").read_text())
                out = d.root / PLOTS_DIR / "train_detector.png"
                if plot_detector_training(d.detector_dir / "train" / "results.csv", out):
                    run.plots = [str(out.relative_to(d.root))]
            elif run.name == "train_orientation":
                run.result = json.loads((d.orient_dir / "model" / "metrics.json").read_text())
        except (OSError, ValueError, KeyError) as err:
            run.log.append(f"(results not readable: {err})")


class _ButtonOperator:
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


class _WanderWatch:
    """The wander's detector, watched: the overlay gets each frame's box and mode."""

    def __init__(self, detector, controller, hub: Hub, run: StepRun) -> None:
        from camservo.detect.detector import RobotTracker

        self.detector, self.controller, self.hub, self.run = detector, controller, hub, run
        self.tracker = RobotTracker()  # the same choice as the loop's own tracker
        self.box = None
        self.frame_t_s: float | None = None
        self.trace: list[tuple[float, ...]] = []

    def reset(self) -> None:
        self.detector.reset()

    def detect(self, frame):
        detections = self.detector.detect(frame)
        chosen = self.tracker.choose(detections)
        self.box = chosen.box if chosen is not None else None
        self.frame_t_s = frame.t_s
        return detections

    def sent(self, command) -> None:
        view = None
        u = v = math.nan
        if self.box is not None:
            view = {"box_xyxy_px": [float(x) for x in self.box.xyxy_px], "t_s": self.frame_t_s}
            u, v = self.box.centre_px
        self.hub.note_loop(view, command, self.controller.mode, None, None, self.frame_t_s)
        self.run.phase = f"wandering: {self.controller.mode}"
        t = self.frame_t_s or 0.0
        self.trace.append((t, u, v, command.v_mps, command.omega_radps, math.nan))


def _pose_view(pose) -> dict[str, object]:
    # Estimators give numpy scalars; the page gets plain floats.
    return {
        "box_xyxy_px": [float(x) for x in pose.box.xyxy_px],
        "u_px": float(pose.u_px),
        "v_px": float(pose.v_px),
        "phi_rad": float(pose.phi_rad),
        "heading_confidence": float(pose.heading_confidence),
        "detection_score": float(pose.detection_score),
        "t_s": float(pose.t_s),
    }


def _same_size(what: str, wh: tuple[int, int], camera_wh: tuple[int, int]) -> None:
    if tuple(wh) != tuple(camera_wh):
        raise CamservoError(
            f"the {what} was drawn on a {wh[0]}x{wh[1]} picture; the camera's is "
            f"{camera_wh[0]}x{camera_wh[1]}: draw it again"
        )


def _fresh(path: Path) -> Path:
    """path, or path with a number when a run is recorded there already."""
    k, out = 1, path
    while out.exists():
        k += 1
        out = path.with_name(f"{path.name}_{k}")
    return out


def _read_progress(run: StepRun) -> None:
    """Lines of the child's output into the log; its progress bar into progress."""
    assert run.proc is not None and run.proc.stdout is not None
    buf = ""
    while True:
        chunk = run.proc.stdout.read1(4096) if hasattr(run.proc.stdout, "read1") else b""
        if not chunk:
            break
        buf += chunk.decode("utf-8", "replace")
        *pieces, buf = re.split(r"[\r\n]", buf)
        for piece in pieces:
            _take_line(run, ANSI.sub("", piece).rstrip())
    if buf.strip():
        _take_line(run, ANSI.sub("", buf).rstrip())


def _take_line(run: StepRun, line: str) -> None:
    if not line:
        return
    bar = BAR.match(line)
    if bar is not None:
        run.progress = min(1.0, int(bar["pct"]) / 100.0)
        run.phase = bar["what"].strip() or run.phase
        return
    if not run.log or run.log[-1] != line:
        run.log.append(line)
