"""TEST ONLY: the GUI on fake devices in a process of its own, its spin boxes made heavy.

`python tests/gui/heavy_server.py DEPLOYMENT` prints the page's URL and serves until its
stdin closes. A spin-boxes request then runs until stdin closes (at most 30 s): burning
the CPU in Python when its last_frame is 21, sleeping otherwise (as a request waiting on a
device or a file does). Holding them to the end keeps the pool full however slowly the
stops come.
It prints `loaded` once FULL of them run at once (the server's thread pool is full), and
when it ends, how many ran when each stop came and whether the last command was zero.
"""

import json
import sys
import threading
import time
from pathlib import Path

from camservo.gui.server import ServerThread, open_session
from gui.kit import FakeCamera, FakeRobot, wait_for

HEAVY_S = 30.0
CPU_LAST_FRAME = 21
FULL = 40  # anyio's default thread pool, which FastAPI runs plain functions on


def main(root: Path) -> None:
    session = open_session(root, devices=(FakeCamera(), FakeRobot()))
    in_flight, busy, lock = [0], [], threading.Lock()
    loaded, released = threading.Event(), threading.Event()

    def heavy(body):
        with lock:
            in_flight[0] += 1
            if in_flight[0] == FULL and not loaded.is_set():
                loaded.set()
                print("loaded", flush=True)
        try:
            deadline = time.monotonic() + HEAVY_S
            if body.get("last_frame") == CPU_LAST_FRAME:
                while time.monotonic() < deadline and not released.is_set():
                    sum(range(10_000))
            else:
                released.wait(HEAVY_S)
            return {"linear": {}, "labelled": {}}
        finally:
            with lock:
                in_flight[0] -= 1

    stop_motion = session.runner.stop_motion

    def noted_stop():
        busy.append(in_flight[0])
        stop_motion()

    session.app.state.spins.boxes = heavy
    session.runner.stop_motion = noted_stop
    server = ServerThread(session.app)
    try:
        wait_for(lambda: session.hub.image_wh is not None, 5.0)
        print(server.url, flush=True)
        sys.stdin.read()
    finally:
        released.set()
        server.close()
        session.close()
        print(json.dumps({"busy": busy, "last": session.hub.robot.last().is_zero}), flush=True)


if __name__ == "__main__":
    main(Path(sys.argv[1]))
