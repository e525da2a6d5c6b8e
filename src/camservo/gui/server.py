"""Opening a GUI session (camera, robot, the simulator as a service) and serving it.

Without a camera the session starts `camservo sim serve` for the deployment's room and
camera in a child process and connects to it exactly as to a real camera and robot:
OpenCvCamera on its MJPEG URL, ZenohRobotLink to its Zenoh port. On every way out
(Ctrl-C, SIGTERM, an error) the running step is stopped, zero is sent, the link and
camera are closed and the simulator ends.
"""

from __future__ import annotations

import importlib
import ipaddress
import secrets
import signal
import socket
import subprocess
import sys
import tempfile
import threading
import time
from collections import deque
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import yaml

from camservo.deployment import Deployment, open_deployment
from camservo.errors import CamservoError
from camservo.gui.app import create_app
from camservo.gui.hub import Hub
from camservo.gui.steps import PerceptionFactory, StepRunner
from camservo.io.base import FrameSource, RobotLink
from camservo.sim.config import SimConfig

CLI = "from camservo.cli.main import main; main()"


def is_loopback(host: str) -> bool:
    if host == "localhost":
        return True
    try:
        return ipaddress.ip_address(host).is_loopback
    except ValueError:
        return False


def resolve_token(host: str, token: str | None) -> str | None:
    """The token the session asks for: the one given, a new one for any address other
    than loopback (printed once at start), or none on loopback."""
    if token:
        return token
    return None if is_loopback(host) else secrets.token_urlsafe(24)


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


class SimService:
    """`camservo sim serve` with the deployment's simulator settings, in a child process."""

    def __init__(self, sim: SimConfig, ready_timeout_s: float = 120.0) -> None:
        self.http_port, zenoh_port = _free_port(), _free_port()
        self.zenoh_endpoint = f"tcp/127.0.0.1:{zenoh_port}"
        self.camera_url = f"http://127.0.0.1:{self.http_port}/stream.mjpg"
        self._dir = tempfile.TemporaryDirectory(prefix="camservo-gui-sim-")
        cfg_file = Path(self._dir.name) / "sim.yaml"
        cfg_file.write_text(yaml.safe_dump(sim.model_dump(mode="json")))
        args = ["sim", "serve", "--config", str(cfg_file), "--port", str(self.http_port)]
        args += ["--zenoh-listen", self.zenoh_endpoint]
        self.proc = subprocess.Popen(
            [sys.executable, "-c", CLI, *args],
            stdout=subprocess.PIPE,
            stderr=subprocess.STDOUT,
            text=True,
            start_new_session=True,  # Ctrl-C at the terminal reaches us; we end it
        )
        self.lines: deque[str] = deque(maxlen=50)
        self._ready = threading.Event()
        threading.Thread(target=self._read, name="gui-sim-output", daemon=True).start()
        deadline = time.monotonic() + ready_timeout_s
        while not self._ready.wait(0.1):
            if self.proc.poll() is not None or time.monotonic() > deadline:
                last = self.lines[-1] if self.lines else "no output"
                self.close()
                raise CamservoError(f"the simulator did not start serving: {last}")

    def _read(self) -> None:
        assert self.proc.stdout is not None
        for line in self.proc.stdout:
            self.lines.append(line.rstrip())
            if line.startswith("camera http"):
                self._ready.set()

    def close(self) -> None:
        if self.proc.poll() is None:
            self.proc.send_signal(signal.SIGINT)
            try:
                self.proc.wait(timeout=15)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait()
        self._dir.cleanup()


@dataclass
class GuiSession:
    deploy: Deployment
    hub: Hub
    runner: StepRunner
    app: object
    token: str | None
    sim: SimService | None = None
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
                self.app.state.spins.close()  # type: ignore[attr-defined]
                if self.sim is not None:
                    self.sim.close()


def open_session(
    deployment: Path,
    camera: str | None = None,
    zenoh_connect: list[str] | None = None,
    key: str = "cmd_vel",
    token: str | None = None,
    perception: PerceptionFactory | None = None,
    devices: tuple[FrameSource, RobotLink] | None = None,
) -> GuiSession:
    """A session on a real camera and robot, on given devices, or (neither) the simulator."""
    from camservo.io.camera import CameraConfig
    from camservo.io.real import open_camera_and_robot
    from camservo.io.zenoh_link import ZenohConfig, ZenohLinkConfig

    deploy = open_deployment(deployment, create=True)
    cfg = deploy.load_config()
    sim = None
    if devices is None:
        if camera is None:
            sim = SimService(cfg.sim)
            camera, zenoh_connect = sim.camera_url, [sim.zenoh_endpoint]
        zenoh = ZenohConfig(connect=zenoh_connect or ["tcp/127.0.0.1:7447"], listen=[])
        try:
            devices = open_camera_and_robot(
                CameraConfig(source=camera), ZenohLinkConfig(key=key, zenoh=zenoh)
            )
        except BaseException:
            if sim is not None:
                sim.close()
            raise
    hub = Hub(devices[0], devices[1], cfg.gui)
    runner = StepRunner(hub, deploy, perception)
    app = create_app(hub, runner, deploy, token)
    return GuiSession(deploy, hub, runner, app, token, sim)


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


class ServerThread:
    """uvicorn serving an app on a thread (tests, benchmarks); port 0 picks a free one."""

    def __init__(self, app, host: str = "127.0.0.1", port: int = 0) -> None:
        import uvicorn

        config = uvicorn.Config(
            app, host=host, port=port, log_level="warning", timeout_graceful_shutdown=1
        )
        self.server = uvicorn.Server(config)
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
    key: str = "cmd_vel",
    token: str | None = None,
    perception: str | None = None,
    say: Callable[[str], None] = print,
) -> None:
    """`camservo gui`: serve the deployment's page until Ctrl-C; the robot stops on exit."""
    import uvicorn

    factory = load_perception_factory(perception) if perception else None
    token = resolve_token(host, token)
    if camera is None:
        say("starting the simulator (camservo sim serve) for the deployment's room ...")
    session = open_session(deployment, camera, zenoh_connect, key, token, factory)
    try:
        where = f"[{host}]" if ":" in host else host
        url = f"http://{where}:{port}/" + (f"?token={token}" if token else "")
        say(f"camservo gui: open {url}  (Ctrl-C stops the robot and the server)")
        config = uvicorn.Config(
            session.app, host=host, port=port, log_level="warning", timeout_graceful_shutdown=2
        )
        uvicorn.Server(config).run()
    except KeyboardInterrupt:
        pass  # uvicorn re-raises the Ctrl-C it handled; the session closes below
    finally:
        session.close()
        say("camservo gui: robot stopped, server closed")
