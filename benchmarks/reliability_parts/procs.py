"""The soak's child processes, each in a process group of its own, ended on every way out.

`Children` owns them: closing it (a `with` block, on an error or a signal too) sends
SIGTERM to every group still running, then SIGKILL to any that has not ended 10 s later.
Each child's output goes to a log file in the work folder, read back for its ready line.
"""

from __future__ import annotations

import contextlib
import os
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

from camservo.errors import CamservoError

REPO = Path(__file__).resolve().parents[2]
CLI = "from camservo.cli.main import main; main()"
TERM_WAIT_S = 10.0


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def child_env(**extra: str) -> dict[str, str]:
    """This environment, with benchmarks/ importable (the gui's perception hook is here)."""
    env = {**os.environ, "PYTHONUNBUFFERED": "1", **extra}
    env["PYTHONPATH"] = os.pathsep.join(filter(None, [str(REPO), env.get("PYTHONPATH")]))
    return env


class Child:
    """One command in its own process group, its output in log."""

    def __init__(self, name: str, argv: list[str], log: Path, env: dict[str, str]) -> None:
        self.name, self.argv, self.log = name, argv, log
        log.parent.mkdir(parents=True, exist_ok=True)
        self._out = log.open("ab")
        self.proc = subprocess.Popen(
            argv,
            cwd=REPO,
            env=env,
            stdin=subprocess.DEVNULL,
            stdout=self._out,
            stderr=subprocess.STDOUT,
            start_new_session=True,
        )
        self.started_s = time.monotonic()

    @property
    def running(self) -> bool:
        return self.proc.poll() is None

    def text(self) -> str:
        return self.log.read_text(errors="replace") if self.log.exists() else ""

    def wait_for_line(self, prefix: str, timeout_s: float) -> str:
        """The first line of the output that starts with prefix; CamservoError if the
        child ends or timeout_s passes first."""
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            for line in self.text().splitlines():
                if line.strip().startswith(prefix):
                    return line.strip()
            if not self.running:
                break
            time.sleep(0.1)
        tail = " | ".join(self.text().strip().splitlines()[-3:]) or "no output"
        raise CamservoError(f"{self.name} did not say {prefix!r}: {tail}")

    def send_signal(self, sig: int) -> None:
        if self.running:
            with contextlib.suppress(ProcessLookupError):
                os.killpg(self.proc.pid, sig)

    def end(self, sig: int = signal.SIGTERM, wait_s: float = TERM_WAIT_S) -> str:
        """Send sig to the group and wait; SIGKILL after wait_s. How it ended: 'exited
        N', 'killed' (it had to be) or 'gone' (it had ended before)."""
        if not self.running:
            how = "gone"
        else:
            self.send_signal(sig)
            try:
                how = f"exited {self.proc.wait(timeout=wait_s)}"
            except subprocess.TimeoutExpired:
                self.send_signal(signal.SIGKILL)
                self.proc.wait(timeout=10)
                how = "killed"
        self._out.close()
        return how


class Children:
    """Every child the soak started; `with` ends them all on the way out."""

    def __init__(self, work: Path) -> None:
        self.work = work
        self.all: list[Child] = []

    def start(self, name: str, argv: list[str], **env: str) -> Child:
        child = Child(name, argv, self.work / "logs" / f"{name}.log", child_env(**env))
        self.all.append(child)
        return child

    def cli(self, name: str, args: list[str], **env: str) -> Child:
        """`camservo ARGS` as the user runs it."""
        return self.start(name, [sys.executable, "-c", CLI, *args], **env)

    def close(self) -> None:
        running = [c for c in self.all if c.running]
        for c in running:
            c.send_signal(signal.SIGTERM)
        deadline = time.monotonic() + TERM_WAIT_S
        for c in running:
            try:
                c.proc.wait(timeout=max(0.1, deadline - time.monotonic()))
            except subprocess.TimeoutExpired:
                c.send_signal(signal.SIGKILL)
                c.proc.wait(timeout=10)
        for c in self.all:
            if not c._out.closed:
                c._out.close()

    def __enter__(self) -> Children:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def endpoint(port: int) -> str:
    return f"tcp/127.0.0.1:{port}"


def start_sim_serve(
    children: Children, sim_yaml: Path, http_port: int, zenoh_port: int, *extra: str
) -> str:
    """`camservo sim serve` on the deployment's simulator settings; its camera URL.
    extra: more of its options (the robot's message type and wire)."""
    args = ["sim", "serve", "--config", str(sim_yaml), "--port", str(http_port)]
    child = children.cli("sim_serve", [*args, "--zenoh-listen", endpoint(zenoh_port), *extra])
    child.wait_for_line("camera http", 180.0)
    return f"http://127.0.0.1:{http_port}/stream.mjpg"


class Router:
    """The Zenoh router between the page and the robot; restart() kills it and starts
    another on the same port (the clients reconnect by themselves)."""

    def __init__(self, children: Children, port: int, connect: list[str]) -> None:
        self.children, self.port, self.connect = children, port, connect
        self.starts = 0
        self.child = self._start()

    def _start(self) -> Child:
        self.starts += 1
        argv = [sys.executable, "-m", "benchmarks.reliability_parts.router", endpoint(self.port)]
        child = self.children.start(f"router_{self.starts}", [*argv, *self.connect])
        child.wait_for_line("router on", 60.0)
        return child

    def kill(self) -> None:
        self.child.end(signal.SIGKILL)

    def start(self) -> None:
        self.child = self._start()
