"""Opening a GUI session (camera, robot, the simulator as a service) and serving it.

The devices are the deployment's (`devices:`, the flags on top), opened by
`camservo.deploy.devices.open_devices`. The simulator runs as `camservo sim serve` in a
child process, reached exactly as a real camera and robot: OpenCvCamera on its MJPEG URL,
ZenohRobotLink to its Zenoh port. On every way out (Ctrl-C, SIGTERM, SIGHUP, an error)
the running step is stopped, zero is sent, the link and camera are closed and the
simulator ends. `camservo gui` handles those signals itself: uvicorn's own handlers
re-raise the signal once it has served, which would end the process before the session
closes, and uvicorn leaves SIGHUP (a closed terminal) to kill the process outright.
"""

from __future__ import annotations

import contextlib
import importlib
import os
import secrets
import signal
import socket
import sys
import threading
import time
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field
from pathlib import Path
from types import FrameType

import uvicorn

from camservo.deploy.devices import open_devices, override_devices, robot_entries
from camservo.deployment import Deployment, open_deployment
from camservo.errors import CamservoError
from camservo.events import EventSink, Message, ignore
from camservo.gui.app import create_app, is_loopback
from camservo.gui.hub import Hub
from camservo.gui.steps import LookFactory, PerceptionFactory, StepRunner, deployment_look_of
from camservo.io.base import FrameSource, RobotLink
from camservo.io.devices import AbsentOperator, Devices

EXIT_SIGNALS = (signal.SIGINT, signal.SIGTERM, signal.SIGHUP)
GIL_SLICE_S = 0.001


def resolve_token(host: str, token: str | None) -> str | None:
    """The token the session asks for: the one given, a new one for any address other
    than loopback (printed once at start), or none on loopback."""
    if token:
        return token
    return None if is_loopback(host) else secrets.token_urlsafe(24)


# A camera and the first robot's link, and maybe the other robots' links by name.
GivenDevices = tuple[FrameSource, RobotLink] | tuple[FrameSource, RobotLink, dict[str, RobotLink]]


@dataclass
class GuiSession:
    deploy: Deployment
    hub: Hub
    runner: StepRunner
    app: object
    token: str | None
    devices: Devices
    _closed: bool = field(default=False, repr=False)

    def close(self) -> None:
        """Stop the step, zero the robot, release the devices, end the simulator."""
        if self._closed:
            return
        self._closed = True
        try:
            self.runner.shutdown()
        finally:
            try:
                self.hub.close()
            finally:
                try:
                    self.app.state.stopper.shutdown(wait=False)  # type: ignore[attr-defined]
                    self.app.state.spins.close()  # type: ignore[attr-defined]
                finally:
                    self.devices.close()


def open_session(
    deployment: Path,
    camera: str | None = None,
    zenoh_connect: list[str] | None = None,
    key: str | None = None,
    token: str | None = None,
    perception: PerceptionFactory | None = None,
    devices: GivenDevices | None = None,
    zenoh: dict[str, object] | None = None,
    events: EventSink = ignore,
    look: LookFactory = deployment_look_of,
) -> GuiSession:
    """A session on the deployment's devices (the flags on top), or on devices given:
    a camera and a robot link, and the other robots' links by name.

    The page needs a live camera: the in-process simulator runs as `camservo sim serve`.
    events: what opening the devices says (a robot link nobody listens to).
    look: how the fleet step sees several robots (the deployment's detector)."""
    deploy = open_deployment(deployment, create=True)
    cfg = deploy.load_config()
    if devices is not None:
        camera_given, robot_given, *others = devices
        opened = Devices(camera_given, robot_given, AbsentOperator(), others=dict(*others))
    else:
        chosen = override_devices(cfg.devices, None, camera, zenoh_connect, key, zenoh=zenoh)
        if chosen.kind == "sim":
            chosen = chosen.model_copy(update={"kind": "sim_service"})
        deploy.save_config(cfg.model_copy(update={"devices": chosen}))
        cfg = deploy.load_config()
        opened = open_devices(cfg, events, operator=AbsentOperator())
    try:
        hub = Hub(opened.camera, opened.robot, cfg.gui, opened.others, opened.robot_name)
        runner = StepRunner(hub, deploy, perception, look)
        app = create_app(hub, runner, deploy, token, robot_entries(cfg))
    except BaseException:
        opened.close()
        raise
    return GuiSession(deploy, hub, runner, app, token, opened)


def _said(say: Callable[[str], None]) -> EventSink:
    """The messages of opening the devices, as lines for the person starting the page."""

    def sink(event: object) -> None:
        if isinstance(event, Message):
            say(f"camservo gui: {'warning: ' if event.level == 'warn' else ''}{event.text}")

    return sink


def load_perception_factory(spec: str) -> PerceptionFactory:
    """'package.module:function', a function taking the Deployment, giving a Perception."""
    module_name, _, attr = spec.partition(":")
    if not module_name or not attr:
        raise CamservoError(f"--perception {spec!r}: expected 'package.module:function'")
    try:
        factory = getattr(importlib.import_module(module_name), attr)
    except (ImportError, AttributeError) as err:
        raise CamservoError(f"--perception {spec!r}: {err}") from err
    if not callable(factory):
        raise CamservoError(f"--perception {spec!r} is not callable")
    return factory


class SignalStop:
    """SIGINT, SIGTERM and SIGHUP end `camservo gui` one way: the robot gets zero at once,
    the server ends, then the session closes (run_gui's cleanup).

    A signal handler runs between two bytecodes of the main thread, which serves the page
    and may hold any lock at that moment: the handler only notes the signal, tells the
    server to end and wakes a thread of its own, which stops the robot. A second Ctrl-C
    ends the server without waiting for open connections, or, before it serves, the
    start-up (KeyboardInterrupt).
    """

    def __init__(self) -> None:
        self.received: list[int] = []
        self.server: uvicorn.Server | None = None
        self.starting = False  # opening the devices: a second Ctrl-C interrupts it
        self.on_signal: Callable[[], None] | None = None
        self._wake_r = self._wake_w = -1

    def _handle(self, signum: int, frame: FrameType | None) -> None:
        again = bool(self.received) and signum == signal.SIGINT
        self.received.append(signum)
        if self.server is not None:
            self.server.should_exit = True
            self.server.force_exit = self.server.force_exit or again
        os.write(self._wake_w, b"!")
        if again and self.starting:
            raise KeyboardInterrupt

    def _watch(self) -> None:
        while os.read(self._wake_r, 1) == b"!":  # "." when the block ends
            on_signal = self.on_signal
            if on_signal is not None:
                with contextlib.suppress(Exception):  # the session's close tries again
                    on_signal()

    @contextlib.contextmanager
    def installed(self) -> Iterator[SignalStop]:
        """The handlers within the block (the main thread only: elsewhere, none)."""
        if threading.current_thread() is not threading.main_thread():
            yield self
            return
        self._wake_r, self._wake_w = os.pipe()
        watcher = threading.Thread(target=self._watch, name="gui-signals", daemon=True)
        watcher.start()
        previous = {sig: signal.signal(sig, self._handle) for sig in EXIT_SIGNALS}
        try:
            yield self
        finally:
            for sig, handler in previous.items():
                signal.signal(sig, handler)
            os.write(self._wake_w, b".")
            watcher.join(timeout=5.0)
            os.close(self._wake_r)
            os.close(self._wake_w)


class GuiServer(uvicorn.Server):
    """uvicorn as the GUI serves: the signals are SignalStop's (uvicorn's own handlers
    re-raise them once served), and the GIL changes hands every GIL_SLICE_S."""

    @contextlib.contextmanager
    def capture_signals(self) -> Iterator[None]:
        yield

    async def serve(self, sockets: list[socket.socket] | None = None) -> None:
        # A request that computes on a worker thread keeps the GIL for a slice at a time,
        # and the stop's answer needs it back on the event loop and on the stop's thread:
        # with Python's 5 ms slices a pool full of such requests makes that tens of ms.
        sys.setswitchinterval(GIL_SLICE_S)
        await super().serve(sockets)


class ServerThread:
    """uvicorn serving an app on a thread (tests, benchmarks); port 0 picks a free one."""

    def __init__(self, app, host: str = "127.0.0.1", port: int = 0) -> None:
        config = uvicorn.Config(
            app, host=host, port=port, log_level="warning", timeout_graceful_shutdown=1
        )
        self.server = GuiServer(config)
        self.thread = threading.Thread(target=self.server.run, name="gui-uvicorn", daemon=True)
        self.thread.start()
        deadline = time.monotonic() + 30
        while not self.server.started:
            if not self.thread.is_alive() or time.monotonic() > deadline:
                raise CamservoError(f"the GUI server did not start on {host}:{port}")
            time.sleep(0.02)
        self.port = self.server.servers[0].sockets[0].getsockname()[1]
        self.url = f"http://{host}:{self.port}"

    def close(self) -> None:
        self.server.should_exit = True
        self.thread.join(timeout=10)


def run_gui(
    deployment: Path,
    host: str = "127.0.0.1",
    port: int = 8000,
    camera: str | None = None,
    zenoh_connect: list[str] | None = None,
    key: str | None = None,
    token: str | None = None,
    perception: str | None = None,
    say: Callable[[str], None] = print,
    zenoh: dict[str, object] | None = None,
) -> None:
    """`camservo gui`: serve the deployment's page until Ctrl-C; the robot stops on exit."""
    factory = load_perception_factory(perception) if perception else None
    token = resolve_token(host, token)
    signals = SignalStop()
    with signals.installed():
        if (
            camera is None
            and open_deployment(deployment, create=True).load_config().devices.kind != "real"
        ):
            say("starting the simulator (camservo sim serve) for the deployment's room ...")
        signals.starting = True
        session = open_session(
            deployment, camera, zenoh_connect, key, token, factory, zenoh=zenoh, events=_said(say)
        )
        signals.starting = False
        try:
            signals.on_signal = session.runner.stop_motion
            where = f"[{host}]" if ":" in host else host
            url = f"http://{where}:{port}/" + (f"?token={token}" if token else "")
            config = uvicorn.Config(
                session.app, host=host, port=port, log_level="warning", timeout_graceful_shutdown=2
            )
            signals.server = server = GuiServer(config)
            if not signals.received:  # else a signal came during the start-up
                say(f"camservo gui: open {url}  (Ctrl-C stops the robot and the server)")
                server.run()
        finally:
            session.close()
            say("camservo gui: robot stopped, server closed")
